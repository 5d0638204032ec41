"""Polynomial reproduction through the Python API (docs/method.md §3).

For a polynomial p of degree ≤ k the corrected method is exact in exact arithmetic; in floating
point §3 bounds every derivative by

    |c_α − D^α p(x_t)| · H^|α|  ≤  C ε κ₁(Â) max_{j ∈ N(t)} |f_j|,    C = n + 4M,

with n the target's neighbours, M the unknowns, H its scaling length (h here) and κ₁(Â) the
condition number of its scaled system (here 1/rcond as the library reports it). The data are the
exactly rounded values of p at the particles (computed in rational arithmetic, then rounded once:
the rounding of the data is within the M roundings C allows for evaluating p), and the exact
derivatives are computed in rational arithmetic too; rounding them to float64 adds
u·|D^α p|·H^|α| to the bound. The neighbours N(t) are found here by brute force (|x_j − x_t| < R h)
and must be as many as the library says it saw."""

from __future__ import annotations

import math
from fractions import Fraction
from itertools import product

import numpy as np
import pytest

import ksph
from conftest import EPS, halton

SUPPORT = {"gaussian": 3.0, "cubic-spline": 2.0, "quintic-spline": 3.0, "wendland-c2": 2.0, "wendland-c4": 2.0, "wendland-c6": 2.0}


def multi_indices(dim: int, k: int) -> list[tuple[int, ...]]:
    return [a for a in product(range(k + 1), repeat=dim) if sum(a) <= k]


def letters(alpha: tuple[int, ...]) -> str:
    return "".join(c * a for c, a in zip("xyz", alpha)) or "value"


class Polynomial:
    """p(x) = Σ_β c_β (x − 1/2)^β with small integer coefficients, evaluated exactly."""

    def __init__(self, dim: int, k: int, seed: int):
        rng = np.random.default_rng(seed)
        self.terms = [(b, int(rng.integers(-3, 4))) for b in multi_indices(dim, k)]

    def derivative(self, x: np.ndarray, alpha: tuple[int, ...]) -> float:
        """D^α p at the point x, exactly, then rounded once."""
        total = Fraction(0)
        y = [Fraction(float(v)) - Fraction(1, 2) for v in x]
        for beta, c in self.terms:
            if c == 0 or any(a > b for a, b in zip(alpha, beta)):
                continue
            term = Fraction(c)
            for yi, a, b in zip(y, alpha, beta):
                term *= math.factorial(b) // math.factorial(b - a) * yi ** (b - a)
            total += term
        return float(total)


CASES = [
    (1, 3, "quintic-spline", 2.5),
    (2, 2, "gaussian", 1.3),
    (2, 3, "wendland-c4", 1.7),
    (2, 4, "quintic-spline", 1.6),
    (3, 2, "wendland-c4", 1.6),
    (3, 3, "gaussian", 1.3),
]


@pytest.mark.parametrize("dim,k,kernel,h_over_dx", CASES, ids=[f"d{c[0]}k{c[1]}-{c[2]}" for c in CASES])
@pytest.mark.parametrize("path", ["evaluate", "stencils"])
def test_polynomials_of_degree_k_are_reproduced_to_the_method_bound(dim, k, kernel, h_over_dx, path):
    n = {1: 200, 2: 900, 3: 1000}[dim]
    x = halton(n, dim)
    dx = n ** (-1.0 / dim)
    h = h_over_dx * dx
    p = Polynomial(dim, k, seed=dim * 10 + k)
    zero = (0,) * dim
    f = np.array([p.derivative(xj, zero) for xj in x])
    rng = np.random.default_rng(k)
    targets = np.vstack([x[::23], rng.random((40, dim))])
    approx = ksph.Approximator(x, np.full(n, 1.0 / n), kernel=kernel, order=k, h=h)
    r = approx.evaluate(f, targets=targets) if path == "evaluate" else approx.stencils(targets).apply(f)
    assert r.ok.all(), r.status_counts()
    m = len(multi_indices(dim, k))
    worst = 0.0
    for t, xt in enumerate(targets):
        near = np.linalg.norm(x - xt, axis=1) < SUPPORT[kernel] * h
        assert near.sum() == r.neighbors[t]
        bound_data = (near.sum() + 4 * m) * EPS / r.rcond[t] * np.abs(f[near]).max()
        for alpha in multi_indices(dim, k):
            exact = p.derivative(xt, alpha)
            got = r[letters(alpha)][t]
            scale = h ** sum(alpha)
            err = abs(got - exact) * scale
            bound = bound_data + EPS / 2 * abs(exact) * scale
            assert err <= bound, f"target {t} {letters(alpha)}: got {got}, exact {exact}, error {err:e} > {bound:e}"
            worst = max(worst, err / bound)
    # The bound is a worst case; a test whose errors were all zero would prove little.
    print(f"worst error / bound: {worst:.3g}")
    assert worst > 0


def test_degree_k_plus_one_is_not_reproduced():
    """The same check fails one degree up: the test can tell reproduction from its absence."""
    x = halton(900, 2)
    dx = 900 ** -0.5
    p = Polynomial(2, 3, seed=5)
    f = np.array([p.derivative(xj, (0, 0)) for xj in x])
    r = ksph.Approximator(x, kernel="wendland-c4", order=2, h=1.7 * dx).evaluate(f, targets=x[::50])
    errors = [abs(r["xx"][t] - p.derivative(xt, (2, 0))) for t, xt in enumerate(x[::50])]
    assert max(errors) > 1e-3


@pytest.mark.parametrize(
    "options",
    [dict(kernel="wendland-c4", order=2, h=0.05), dict(kernel="gaussian", order=3, neighbors=30),
     dict(kernel="quintic-spline", order=2, smoothing_lengths=np.full(900, 0.035))],
    ids=["fixed-h", "neighbors", "per-particle-h"],
)
def test_the_audit_passes_and_fails_with_no_tolerance(options):
    """`ksph.audit` runs the same check (both paths, every monomial in each target's scaled
    coordinates) inside the library; with C = 0 any rounding error is a failure."""
    x = halton(900, 2)
    a = ksph.audit(x, np.full(900, 1 / 900), **options)
    assert a["passed"] and a["verdict"] in ("passed", "passed_partly")
    assert a["checked_targets"] > 800
    assert 0 < a["max_observed_constant"] < 100
    t = a["targets"]
    assert (t["max_scaled_error"][t["status"] == 0] <= t["tolerance"][t["status"] == 0]).all()
    strict = ksph.audit(x, np.full(900, 1 / 900), constant=0.0, **options)
    assert not strict["passed"] and strict["verdict"] == "failed"
