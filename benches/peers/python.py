#!/usr/bin/env python3
"""ksph from Python beside pycompadre from Python: same scene, same process, same run, one thread.

The scene is compadre.py's (imported from it): Halton points in the unit square (256²) or cube
(32³), Franke's function, targets at the particles; ksph: corrected SPH, Gaussian kernel,
h = 1.3 Δx; Compadre: GMLS by QR, kNN-then-radius search (epsilon multiplier 2.56). Both sides
produce f, ∂f/∂x and Δf at every target from NumPy arrays, timed from the call with the arrays to
NumPy arrays of the results:

- ksph: `ksph.Approximator(x, vol, kernel="gaussian", order=k, h=1.3 Δx, threads=1)`, then
  `.evaluate(f)` and `.value`, `.gradient[:, 0]`, `.laplacian` (the package `pip install ./python`).
- Compadre: compadre.py's `compadre_run` (GMLS + ParticleHelper, kd-tree, neighbour search,
  weights for the three operators, three `applyStencil` calls).

It also measures the Python layer's overhead at the largest scene: the wall time of
`Approximator(...)` + `evaluate` + reading the three results, minus the seconds the library
spent in the calls a Rust program makes for the same work (`ParticleSet::new` + `with_volumes`,
`Approximator::new`, `Approximator::evaluate`; timed inside the native module), relative to
those seconds; and, for reference, the same evaluation by the Rust study `studies/pipeline.rs` in a
child process of the same run.

    python3 benches/peers/python.py                 # 2-D 256² k=2, 3-D 32³ k=2; 5 repetitions
    python3 benches/peers/python.py --quick         # small scenes: checks the plumbing
    python3 benches/peers/python.py --no-compadre   # ksph only (no pycompadre build)

The first run builds pycompadre (setup.sh, as compadre.py does) and installs the ksph package into
benches/peers/.venv (`pip install ./python`, a release build). Prints a Markdown table and writes
it to benches/peers/python-results.md (not with --quick).
"""
import argparse
import datetime
import os
import pathlib
import statistics
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE))

import compadre as peer  # noqa: E402  (sets the one-thread environment on import)

H_OVER_DX = peer.H_OVER_DX


def enter_venv(with_compadre):
    """pycompadre (setup.sh, which does nothing when it is there) and this checkout's ksph
    package in benches/peers/.venv, then this script again inside it."""
    if with_compadre:
        subprocess.run(["bash", str(HERE / "setup.sh")], check=True)
    elif not (peer.VENV / "bin" / "python").exists():
        subprocess.run([os.environ.get("PYTHON", "python3.11"), "-m", "venv", str(peer.VENV)], check=True)
        subprocess.run([str(peer.VENV / "bin" / "python"), "-m", "pip", "install", "--quiet", "numpy"], check=True)
    python = str(peer.VENV / "bin" / "python")
    print("installing ksph from python/ (release build) ...", file=sys.stderr, flush=True)
    subprocess.run([python, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(REPO / "python")],
                   check=True)
    os.execv(python, [python, str(pathlib.Path(__file__).resolve()), *sys.argv[1:], "--in-venv"])


def ksph_run(x, vol, f, order):
    """One pass through the Python API: seconds in all, seconds inside the library's calls
    (particle set, Approximator::new, evaluate), and the results."""
    import ksph

    h = H_OVER_DX * len(x) ** (-1.0 / x.shape[1])
    t0 = time.perf_counter()
    approx = ksph.Approximator(x, vol, kernel="gaussian", order=order, h=h, threads=1)
    r = approx.evaluate(f)
    value, fx, lap = r.value, r.gradient[:, 0], r.laplacian
    total = time.perf_counter() - t0
    inside = approx._native.set_seconds + r._raw["seconds"]
    return total, inside, (value, fx, lap), int(r.ok.sum()), r._raw["copy_seconds"]


def rust_study(dim, n, order, reps):
    """studies/pipeline.rs on the same scene: its median `total_s` (particle set +
    Approximator::new + evaluate)."""
    subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "ksph-studies", "--example", "pipeline"], cwd=REPO,
                   check=True)
    runs = peer.ksph_in_memory(dim, n, order, reps, pathlib.Path(os.devnull))
    return statistics.median(r["total_s"] for r in runs), runs[-1]


def run_case(dim, side, order, reps, with_compadre):
    import numpy as np

    n = side**dim
    name = f"{dim}-D {side}^{dim} k={order}"
    print(f"== {name}", file=sys.stderr, flush=True)
    x = np.ascontiguousarray(peer.halton(n, dim))
    vol = np.full(n, 1.0 / n)
    f_exact, fx_exact, lap_exact = peer.exact(x)
    f = np.ascontiguousarray(f_exact)
    ks, cp = [], []
    # One untimed pass each first: imports, ksph's one-thread pool (started once per process),
    # Kokkos' first allocations.
    ksph_run(x, vol, f, order)
    if with_compadre:
        peer.compadre_run(x, f, order)
    for _ in range(reps):
        # Alternated, so that a slow spell of the machine falls on both.
        ks.append(ksph_run(x, vol, f, order))
        if with_compadre:
            cp.append(peer.compadre_run(x, f, order))
    med = statistics.median
    k_total, k_inside = med(k[0] for k in ks), med(k[1] for k in ks)
    overhead = med((k[0] - k[1]) / k[1] for k in ks)
    out = {
        "name": name, "n": n, "dim": dim, "order": order,
        "ksph": k_total, "ksph_inside": k_inside, "overhead": overhead, "ok": ks[-1][3],
        "copy": med(k[4] for k in ks),
        "ksph_err": [peer.rms(a, b) for a, b in zip(ks[-1][2], (f_exact, fx_exact, lap_exact))],
    }
    if with_compadre:
        out["compadre"] = med(t["total"] for t, _, _ in cp)
        out["compadre_err"] = [peer.rms(a, b) for a, b in zip(cp[-1][1], (f_exact, fx_exact, lap_exact))]
    return out


def table(cases, reps, rust):
    us = lambda s, n: f"{s / n * 1e6:.2f}"
    commit = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=REPO, capture_output=True,
                            text=True).stdout.strip()
    versions = ""
    try:
        import pycompadre

        versions = f"; pycompadre {pycompadre.__version__} built by setup.sh (-Ofast -march=native, NOMINSIZE)"
    except ImportError:
        pass
    lines = [
        "# ksph from Python beside pycompadre from Python",
        "",
        f"Machine: {peer.machine()}. Date: {datetime.datetime.now().astimezone():%Y-%m-%d %H:%M %Z}. ksph {commit} "
        f"(Python package from python/, release build){versions}. One thread (threads=1; OMP_NUM_THREADS=1); "
        f"medians of {reps} repetitions after one untimed pass each, alternated in one process. Halton points, Franke's function, targets = "
        f"particles; ksph Gaussian h = {H_OVER_DX} Δx; Compadre QR, epsilon multiplier {peer.EPSILON_MULTIPLIER}.",
        "",
        "| case | ksph from Python, µs/target | Compadre from Python, µs/target | Compadre / ksph | RMS error f, ∂f/∂x, Δf: ksph | Compadre |",
        "|---|---|---|---|---|---|",
    ]
    e = lambda v: ", ".join(f"{a:.2e}" for a in v)
    for c in cases:
        n = c["n"]
        cp = c.get("compadre")
        ratio = f"{cp / c['ksph']:.1f}×" if cp else "—"
        lines.append(
            f"| {c['name']} | **{us(c['ksph'], n)}** | {us(cp, n) if cp else '—'} | "
            f"{ratio} | {e(c['ksph_err'])} | {e(c['compadre_err']) if cp else '—'} |")
    big = max(cases, key=lambda c: c["n"] if c["dim"] == 2 else 0)
    lines += [
        "",
        f"Python layer at {big['n']} targets ({big['name']}): the whole call from Python "
        f"{us(big['ksph'], big['n'])} µs/target, inside the library's calls (particle set, Approximator::new, evaluate) {us(big['ksph_inside'], big['n'])} "
        f"µs/target: overhead **{100 * big['overhead']:.1f} %** (median of the per-repetition ratios; of it, "
        f"copying the results into NumPy arrays {us(big['copy'], big['n'])} µs/target). "
        + (f"The Rust study on the same scene in this run (`studies/pipeline.rs`, particle set + Approximator::new + evaluate): "
           f"{us(rust[0], big['n'])} µs/target." if rust else ""),
        "",
        "Timed on the ksph side: `ksph.Approximator(...)` (validation of the arrays, the particle set) + "
        "`evaluate(f)` (search, assembly, solve, every derivative ≤ k, results copied out with NaN at failed "
        "targets) + reading `.value`, `.gradient[:, 0]`, `.laplacian`. On the Compadre side: compadre.py's "
        "`compadre_run` (kd-tree, neighbour search, weights for value, gradient and Laplacian, three applications).",
        "",
    ]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=5, help="repetitions (median)")
    ap.add_argument("--quick", action="store_true", help="small scenes, to check the plumbing")
    ap.add_argument("--cases", default="2:2,3:2", help="DIM:ORDER list (default 2:2,3:2)")
    ap.add_argument("--no-compadre", action="store_true", help="ksph only")
    ap.add_argument("--in-venv", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    with_compadre = not args.no_compadre
    if not args.in_venv:
        enter_venv(with_compadre)
    sides = {2: 48, 3: 12} if args.quick else {2: 256, 3: 32}
    reps = max(args.reps, 1)
    cases = []
    for spec in args.cases.split(","):
        dim, order = map(int, spec.split(":"))
        cases.append(run_case(dim, sides[dim], order, reps, with_compadre))
    big = max(cases, key=lambda c: c["n"] if c["dim"] == 2 else 0)
    rust = rust_study(big["dim"], big["n"], big["order"], reps)
    # The study runs the same scene: its errors must be ksph's from Python.
    assert abs(rust[1]["rms_f"] - big["ksph_err"][0]) <= 1e-9 * big["ksph_err"][0], (rust[1], big["ksph_err"])
    text = table(cases, reps, rust)
    print(text)
    if not args.quick:
        (HERE / "python-results.md").write_text(text)
        print(f"written to {HERE / 'python-results.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
