"""Stencils and their CSR export: rows are targets and columns particles, M @ f equals
Stencils.apply within the rounding of two summation orders, the entries are the stencil weights,
failed targets give NaN (or empty rows, on request), and Stencils.apply equals the direct
evaluation within the agreement bound of docs/method.md §3."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse

import ksph
from conftest import EPS, halton

N = 1200
X = halton(N, 2)
VOL = np.full(N, 1 / N)
F = np.sin(3 * X[:, 0]) * np.cos(2 * X[:, 1]) + 2
TARGETS = np.vstack([X[::3], [[5.0, 5.0]]])


def gamma(n):
    nu = n * EPS / 2
    return nu / (1 - nu)


@pytest.fixture(scope="module")
def stencils():
    return ksph.stencils(X, VOL, targets=TARGETS, kernel="wendland-c4", order=3, h=1.7 / np.sqrt(N))


@pytest.mark.parametrize("derivative", ["value", "x", "y", "xy", "yy", "xxy", "laplacian"])
def test_the_matrix_times_a_field_equals_apply(stencils, derivative):
    """Both are recursive sums of the same n products (the Laplacian's entries are rounded sums
    w_xx + w_yy, apply adds two sums): each within γ_{n+1} Σ_j |w_j f_j| of the exact sum
    (Higham, §3.1), so the two within twice that, with Σ|w_j f_j| from the parts' weights."""
    m = stencils.to_scipy(derivative)
    assert isinstance(m, scipy.sparse.csr_matrix) and m.shape == (len(TARGETS), N)
    assert m.has_sorted_indices
    want = stencils.apply(F)[derivative]
    got = m @ F
    parts = ["xx", "yy"] if derivative == "laplacian" else [derivative]
    scale = sum(abs(stencils.to_scipy(p)) @ np.abs(F) for p in parts)
    ok = stencils.ok
    nnz = np.diff(m.indptr)
    bound = 2 * gamma(nnz + 1) * scale
    assert (np.abs(got - want)[ok] <= bound[ok]).all()
    assert np.isnan(got[~ok]).all() and np.isnan(want[~ok]).all()
    assert not ok[-1] and ok[:-1].all()


def test_entries_are_the_weights_and_failed_rows_can_be_empty(stencils):
    dense_rows = stencils.to_scipy("xy", failed="empty")
    assert dense_rows[len(TARGETS) - 1].nnz == 0
    assert stencils.to_scipy("xy")[len(TARGETS) - 1].nnz == 1
    i = stencils.derivatives.index("xy")
    for t in (0, 17, 250):
        idx, w = stencils.weights(t)
        assert w.shape == (len(stencils.derivatives), len(idx))
        row = dense_rows[t]
        assert sorted(idx.tolist()) == row.indices.tolist()
        lookup = dict(zip(row.indices.tolist(), row.data.tolist()))
        assert [lookup[j] for j in idx.tolist()] == w[i].tolist()
    assert stencils.weights(len(TARGETS) - 1) is None
    assert stencils.neighbors[-1] == 0 and stencils.status_names[-1] == "too_few_neighbors"


def test_apply_agrees_with_evaluate(stencils):
    """Two ways of rounding the same linear map: docs/method.md §3 (tests/agreement.rs) bounds
    the difference by 2 (n + 4M) ε κ₁ (max|f| + ‖ĉ‖∞) in scaled units (plus the kernel-argument
    term, negligible away from the support's edge); ĉ_α = H^|α| D^α f."""
    approx = ksph.Approximator(X, VOL, kernel="wendland-c4", order=3, h=1.7 / np.sqrt(N))
    a = stencils.apply(F)
    e = approx.evaluate(F, targets=TARGETS)
    h = 1.7 / np.sqrt(N)
    m = 10
    ok = e.ok
    assert np.array_equal(ok, a.ok) and not ok[-1]
    e_rcond = np.where(ok, e.rcond, 1.0)
    chat = np.stack([e[d] * h ** (0 if d == "value" else len(d)) for d in e.derivatives], axis=1)
    fmax = np.abs(F).max()
    bound = 2 * (e.neighbors + 4 * m) * EPS / e_rcond * (fmax + np.abs(chat).max(axis=1))
    for d in e.derivatives:
        s = h ** (0 if d == "value" else len(d))
        diff = np.abs(a[d] - e[d]) * s
        assert (diff[ok] <= bound[ok]).all(), d
