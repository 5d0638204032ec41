"""threads=: the calls run on a pool of exactly that many threads, with bit-identical results
whatever the count; and the GIL is released while the library works, so other Python threads
run meanwhile."""

from __future__ import annotations

import os
import threading
import time

import numpy as np

import ksph
from conftest import halton, same_bits

N = 20_000
X = halton(N, 2)
F = np.sin(5 * X[:, 0]) + X[:, 1] ** 3


def options(**kw):
    return dict(kernel="gaussian", order=2, h=1.3 / np.sqrt(N)) | kw


def test_results_do_not_depend_on_the_thread_count():
    results = []
    for threads in (1, 2, 3, None):
        a = ksph.Approximator(X, **options(threads=threads))
        assert a.threads == threads
        r = a.evaluate({"f": F, "g": F**2}, derivs=None)
        s = a.stencils(X[::7], derivs="laplacian").apply(F)
        results.append((r, s))
    for r, s in results[1:]:
        assert same_bits(r["f"].hessian, results[0][0]["f"].hessian)
        assert same_bits(r["g"].value, results[0][0]["g"].value)
        assert same_bits(s.laplacian, results[0][1].laplacian)


def test_each_call_runs_on_the_pinned_pool():
    for threads in (1, 2, 3):
        a = ksph.Approximator(X, **options(threads=threads))
        assert a._native.evaluate([F], ["fields"], None, None)["threads"] == threads
        assert a.stencils(X[:10]).apply(F)._raw["threads"] == threads
    default = ksph.Approximator(X, **options())
    # Rayon's default is the cores this process may run on (its affinity, e.g. under taskset).
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    want = int(os.environ.get("RAYON_NUM_THREADS", 0)) or cores
    assert default.evaluate(F)._raw["threads"] == want


def test_the_gil_is_released_during_evaluation():
    """A Python thread counts while another evaluates: with the GIL held for the whole native
    call, no count could happen between its start and its end."""
    a = ksph.Approximator(X, **options(threads=1, order=3))
    targets = np.repeat(X, 5, axis=0)
    window = {}

    def work():
        window["start"] = time.perf_counter()
        r = a.evaluate(F, targets=targets)
        window["end"] = time.perf_counter()
        window["seconds"] = r._raw["seconds"]

    ticks = []
    worker = threading.Thread(target=work)
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    assert window["seconds"] > 0.05, "the evaluation is long enough to see"
    # Ticks well inside the native call (a margin for the argument checks and the result arrays).
    start = window["start"] + 0.02
    end = window["end"] - 0.02
    inside = [t for t in ticks if start < t < end]
    assert len(inside) > 1000, f"{len(inside)} ticks while the library worked for {window['seconds']:.3f} s"
