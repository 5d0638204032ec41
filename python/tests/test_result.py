"""The result object: shapes for one field, an (n, m) array and a dict of fields; derivative
access by name; NaN and ok == False at failed targets; the per-target arrays; arrays read in
place when they are C-contiguous float64 (and converted once otherwise); help() texts."""

from __future__ import annotations

import pydoc
import tracemalloc

import numpy as np
import pytest

import ksph
from conftest import halton, same_bits

N = 1500
X = halton(N, 2)
VOL = np.full(N, 1 / N)
F = np.sin(3 * X[:, 0]) * np.cos(2 * X[:, 1])
G = X[:, 0] ** 2 - X[:, 1]
TARGETS = np.vstack([X[:300], [[5.0, 5.0], [-1.0, 0.5]]])  # the last two see no particle


@pytest.fixture(scope="module")
def approx():
    return ksph.Approximator(X, VOL, kernel="wendland-c4", order=2, h=1.6 / np.sqrt(N))


def test_shapes_of_one_field_many_fields_and_named_fields(approx):
    t = len(TARGETS)
    one = approx.evaluate(F, targets=TARGETS)
    assert one.derivatives == ("value", "x", "y", "xx", "xy", "yy")
    assert one.value.shape == (t,) and one.gradient.shape == (t, 2) and one.hessian.shape == (t, 2, 2)
    assert one.laplacian.shape == (t,) and one["xy"].shape == (t,)
    many = approx.evaluate(np.column_stack([F, G]), targets=TARGETS)
    assert many.value.shape == (t, 2) and many.gradient.shape == (t, 2, 2) and many.hessian.shape == (t, 2, 2, 2)
    named = approx.evaluate({"f": F, "g": G}, targets=TARGETS)
    assert named.fields == ("f", "g") and named.value.shape == (t, 2)
    assert named["g"].gradient.shape == (t, 2)
    # The same numbers every way (a field's result does not depend on its neighbours in the call).
    for j, field in enumerate((F, G)):
        alone = approx.evaluate(field, targets=TARGETS)
        for got in (many.field(j), named.field(j), named["fg"[j]]):
            assert same_bits(got.value, alone.value)
            assert same_bits(got.hessian, alone.hessian)
            assert same_bits(got["f_xy"], alone["yx"])
    assert same_bits(one.hessian[:, 0, 1], one.hessian[:, 1, 0])
    assert same_bits(one.hessian[:, 0, 1], one["xy"])
    assert same_bits(one.laplacian, one["xx"] + one["yy"])
    assert same_bits(one.gradient[:, 1], one["y"])
    assert same_bits(one["value"], one["f"])


def test_failed_targets_are_nan_and_not_ok(approx):
    r = approx.evaluate({"f": F, "g": G}, targets=TARGETS)
    assert r.ok.tolist() == [True] * 300 + [False, False]
    assert list(r.status_names[-2:]) == ["too_few_neighbors"] * 2
    assert r.status.dtype == np.uint8 and ksph.STATUS_NAMES[r.status[-1]] == "too_few_neighbors"
    assert r.status_counts()["too_few_neighbors"] == 2 and r.status_counts()["ok"] == 300
    for field in ("f", "g"):
        for arr in (r[field].value, r[field].gradient, r[field].hessian, r[field].laplacian):
            assert np.isnan(arr[-2:]).all() and np.isfinite(arr[:300]).all()
    assert (r.rcond[-2:] == 0).all() and (r.rcond[:300] > 0).all()
    assert (r.neighbors[-2:] == 0).all() and (r.neighbors[:300] > 6).all()
    assert "2 too_few_neighbors" in repr(r) and "300 ok" in repr(r)


def test_targets_default_to_the_particles(approx):
    assert same_bits(approx.evaluate(F).value, approx.evaluate(F, targets=X).value)


def test_plain_sph_has_no_rcond():
    r = ksph.Approximator(X, VOL, kernel="cubic-spline", order=2, h=0.05, method="plain").evaluate(F, targets=TARGETS)
    assert r.ok[:300].all() and np.isnan(r.rcond[:300]).all()
    # A target without neighbours failed before any sum: rcond 0, as for the corrected method.
    assert (r.rcond[300:] == 0).all() and np.isnan(r.value[300:]).all()


def test_the_fallback_reports_order_used_and_nan_above_it():
    a = ksph.Approximator(X, VOL, kernel="wendland-c2", order=2, h=0.9 / np.sqrt(N), fallback="lower-order", rcond_min=1e-3)
    r = a.evaluate(F)
    low = r.ok & (r.order_used < 2)
    assert low.any(), "some targets were rescued at a lower order"
    assert np.isnan(r.hessian[low]).all()
    assert np.isnan(r.gradient[low & (r.order_used == 0)]).all()
    assert np.isfinite(r.value[r.ok]).all()
    strict = ksph.Approximator(X, VOL, kernel="wendland-c2", order=2, h=0.9 / np.sqrt(N), rcond_min=1e-3).evaluate(F)
    assert (~strict.ok[low]).all() and (strict.order_used == 2).all()


def test_one_dimensional_positions_may_be_a_vector():
    x = np.linspace(0, 1, 101)
    r = ksph.Approximator(x, kernel="gaussian", order=3, h=0.02).evaluate(x**3, targets=[0.5, 0.25])
    assert r.gradient.shape == (2, 1) and r.hessian.shape == (2, 1, 1)
    assert abs(r["xxx"][0] - 6) < 1e-6 and abs(r.laplacian[1] - 1.5) < 1e-8


def test_three_dimensional_hessian_is_symmetric_and_complete():
    x = halton(2000, 3)
    f = x[:, 0] * x[:, 1] + 2 * x[:, 2] ** 2 + x[:, 0] * x[:, 2]
    r = ksph.Approximator(x, kernel="wendland-c4", order=2, h=0.15).evaluate(f, targets=[[0.5, 0.5, 0.5]])
    want = np.array([[0, 1, 1], [1, 0, 0], [1, 0, 4]])
    assert np.allclose(r.hessian[0], want, atol=1e-7) and np.allclose(r.laplacian, 4, atol=1e-7)


def _peak_allocation(call):
    tracemalloc.start()
    tracemalloc.reset_peak()
    before = tracemalloc.get_traced_memory()[0]
    call()
    peak = tracemalloc.get_traced_memory()[1] - before
    tracemalloc.stop()
    return peak


def test_contiguous_float64_arrays_are_read_in_place(approx):
    """NumPy reports its allocations to tracemalloc (the library's own, in Rust, are not
    traced): a C-contiguous float64 field makes no copy on the Python side, a strided one or
    another dtype is converted once (a copy of its size), and an (n, m) array is read in place
    when Fortran-ordered."""
    n = 200_000
    x = halton(n, 1)
    a = ksph.Approximator(x, kernel="gaussian", order=0, h=3.0 / n)
    targets = np.array([[0.5]])
    field = np.ascontiguousarray(np.sin(x[:, 0]))
    size = field.nbytes
    assert _peak_allocation(lambda: a.evaluate(field, targets)) < size / 10
    strided = np.column_stack([field, field])[:, 0]
    assert _peak_allocation(lambda: a.evaluate(strided, targets)) >= size
    assert _peak_allocation(lambda: a.evaluate(field.astype(np.float32), targets)) >= size
    pair = np.asfortranarray(np.column_stack([field, field]))
    assert _peak_allocation(lambda: a.evaluate(pair, targets)) < size / 10
    assert _peak_allocation(lambda: a.evaluate(np.ascontiguousarray(pair), targets)) >= 2 * size
    # And the results are the same.
    assert same_bits(a.evaluate(strided, targets).value, a.evaluate(field, targets).value)
    assert same_bits(a.evaluate(pair, targets).value[:, 1], a.evaluate(field, targets).value)


def test_the_docstring_examples_run():
    import doctest

    result = doctest.testmod(ksph)  # the public classes belong to `ksph` (their __module__)
    assert result.attempted >= 5 and result.failed == 0
    assert ksph.Approximator.__module__ == "ksph"


def test_help_texts_describe_the_api():
    text = pydoc.render_doc(ksph.Approximator, renderer=pydoc.plaintext)
    for words in ("positions", "volumes", "kernel", "order", "neighbors", "smoothing_lengths", "threads",
                  "evaluate", "NaN", "C-contiguous float64", "ValueError"):
        assert words in text, words
    ev = pydoc.render_doc(ksph.Evaluation, renderer=pydoc.plaintext)
    for words in ("gradient", "hessian", "laplacian", "ok", "NaN", "status"):
        assert words in ev, words
    assert "csr_matrix" in ksph.Stencils.to_scipy.__doc__
    assert ksph.kernel_smoothness("cubic_spline") == 2 and ksph.kernel_smoothness("gaussian") is None
    assert set(ksph.KERNELS) == {"gaussian", "gaussian-uncut", "cubic-spline", "quintic-spline", "wendland-c2", "wendland-c4", "wendland-c6"}
