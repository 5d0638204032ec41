"""Shared machinery for the SymPy reference scripts.

* Multi-indices in the project's order (docs/method.md §6): graded, then lexicographic with x before
  y before z, i.e. x-heaviest first within a degree.
* Mixed partial derivatives of radial functions computed with ``sympy.diff`` *directly*
  (chain rule through ``sqrt(y·y)``), i.e. without the radial recurrence of docs/method.md §7, so
  that everything checked against them is checked independently of the code generator.
* Exact angular integrals of monomials over the unit sphere.

Representation of a derivative of a polynomial radial function: a dict
``{(gamma, k): c}`` meaning ``Σ c · y^gamma · q^k`` with ``q = |y|`` (``k`` may be negative and
odd), coefficients ``fractions.Fraction``. This representation is not unique (``q² = y·y``), but
every use below is insensitive to that: values are evaluated, and integrals are reduced to
angular averages, both of which only see the function.
"""

from __future__ import annotations

import functools
import sys
from fractions import Fraction
from itertools import product

import sympy as sp

# Symbols without assumptions on purpose: ``sqrt(x**2)`` must stay ``Pow(x**2, 1/2)`` (not
# ``Abs(x)``), so that every power of ``|y|`` is recognisable as a power of ``y·y``.
X, Y, Z = sp.symbols("x y z")
COORDS = (X, Y, Z)
Q = sp.Symbol("q", positive=True)  # q = |y| (scaled coordinates, h = 1)
AXES = "xyz"


def coords(d: int) -> tuple:
    return COORDS[:d]


def sq_norm(d: int):
    """``y·y`` in dimension ``d`` as a SymPy expression."""
    return sp.Add(*[c**2 for c in coords(d)])


def of_degree(d: int, n: int) -> list[tuple[int, ...]]:
    """Multi-indices of dimension d and degree n, x-heaviest first (docs/method.md §6)."""
    out = [a for a in product(range(n + 1), repeat=d) if sum(a) == n]
    return sorted(out, reverse=True)


def multi_indices(d: int, k: int) -> list[tuple[int, ...]]:
    """All multi-indices of dimension d with degree <= k, graded then x before y before z."""
    return [a for n in range(k + 1) for a in of_degree(d, n)]


def letters(r) -> str:
    return "".join(AXES[i] * a for i, a in enumerate(r))


def factorial(alpha) -> int:
    out = 1
    for a in alpha:
        out *= sp.factorial(a)
    return int(out)


def to_fraction(c) -> Fraction:
    c = sp.Rational(c)
    return Fraction(int(c.p), int(c.q))


# --------------------------------------------------------------------------------------------
# Derivatives through sympy.diff
# --------------------------------------------------------------------------------------------


def _parent(r: tuple[int, ...]) -> tuple[tuple[int, ...], int]:
    """The index one derivative below r (along its last non-zero axis) and that axis."""
    i = max(j for j, a in enumerate(r) if a > 0)
    p = list(r)
    p[i] -= 1
    return tuple(p), i


def laurent_terms(expr, d: int) -> dict:
    """Rewrite ``expr`` (rational in y and in powers of ``y·y``) as ``{(gamma, k): c}``.

    Every power ``(y·y)^e`` that SymPy leaves unexpanded (``e`` negative or not an integer) is
    replaced by ``q^(2e)``; everything else is expanded into monomials."""
    s = sq_norm(d)
    expr = expr.replace(
        lambda a: a.is_Pow and a.base == s and not (a.exp.is_Integer and a.exp >= 0),
        lambda a: Q ** (2 * a.exp),
    )
    expr = sp.expand(expr)
    out: dict = {}
    for mono, c in expr.as_coefficients_dict().items():
        powers = mono.as_powers_dict()
        extra = set(powers) - set(coords(d)) - {Q, sp.Integer(1)}
        if extra:
            raise ValueError(f"unexpected factor {extra} in {mono}")
        gamma = tuple(int(powers.get(v, 0)) for v in coords(d))
        k = int(powers.get(Q, 0))
        if d == 1 and gamma[0] < 0:
            # SymPy may write x·(x²)^(−1/2) with x^(−1); in d = 1, x^(−2j) = q^(−2j).
            j = (1 - gamma[0]) // 2
            gamma, k = (gamma[0] + 2 * j,), k - 2 * j
        assert min(gamma) >= 0, f"negative exponent in {mono}"
        key = (gamma, k)
        out[key] = out.get(key, Fraction(0)) + to_fraction(c)
    return {k: v for k, v in out.items() if v != 0}


@functools.lru_cache(maxsize=None)
def _diff_power_expr(d: int, n: int, r: tuple[int, ...]):
    """``D^r (y·y)^(n/2)`` as a SymPy expression, by sympy.diff (built from its parent)."""
    if sum(r) == 0:
        s = sq_norm(d)
        return s ** (n // 2) if n % 2 == 0 else s ** sp.Rational(n, 2)
    parent, i = _parent(r)
    return sp.diff(_diff_power_expr(d, n, parent), coords(d)[i])


@functools.lru_cache(maxsize=None)
def diff_power(d: int, n: int, r: tuple[int, ...]) -> dict:
    """``D^r |y|^n`` as ``{(gamma, k): c}`` (n >= 0). For even n this is a polynomial (k = 0)."""
    terms = laurent_terms(_diff_power_expr(d, n, r), d)
    if n % 2 == 0:
        assert all(k == 0 for (_, k) in terms), "even powers must give polynomials"
    return terms


def diff_poly_radial(d: int, coeffs: dict[int, Fraction], r: tuple[int, ...]) -> dict:
    """``D^r w(|y|)`` for ``w(q) = Σ coeffs[n] q^n`` (one polynomial piece), by sympy.diff."""
    out: dict = {}
    for n, c in coeffs.items():
        for key, v in diff_power(d, n, r).items():
            out[key] = out.get(key, Fraction(0)) + c * v
    return {k: v for k, v in out.items() if v != 0}


@functools.lru_cache(maxsize=None)
def _diff_gauss_expr(d: int, r: tuple[int, ...]):
    if sum(r) == 0:
        return sp.exp(-sq_norm(d))
    parent, i = _parent(r)
    return sp.diff(_diff_gauss_expr(d, parent), coords(d)[i])


@functools.lru_cache(maxsize=None)
def diff_gauss(d: int, r: tuple[int, ...]) -> dict:
    """``D^r exp(−|y|²) = H_r(y) exp(−|y|²)``: the polynomial ``H_r`` as ``{gamma: c}``."""
    e = _diff_gauss_expr(d, r)
    g = sp.exp(-sq_norm(d))

    def strip(a):
        assert a == g, f"unexpected exponential {a}"
        return sp.Integer(1)

    poly = e.replace(lambda a: isinstance(a, sp.exp), strip)
    terms = laurent_terms(poly, d)
    assert all(k == 0 for (_, k) in terms)
    return {gamma: c for (gamma, _), c in terms.items()}


def recurrence_table(d: int, k: int) -> dict:
    """``P_{r,m}`` for every |r| <= k by the product rule of docs/method.md §7,
    ``∂_i (P F_m) = (∂_i P) F_m + (y_i P) F_{m+1}``, as ``{r: [(m, beta, c), …]}``.

    Used only to size rounding-error scales (export_kernel_values.py); it is itself checked
    against sympy.diff in check_derivative_tables.py."""
    out = {}
    for r in multi_indices(d, k):
        if sum(r) == 0:
            cur = {(0, (0,) * d): Fraction(1)}
        else:
            parent, i = _parent(r)
            cur = {}
            for (m, beta), c in out[parent].items():
                if beta[i] > 0:
                    lower = list(beta)
                    lower[i] -= 1
                    key = (m, tuple(lower))
                    cur[key] = cur.get(key, Fraction(0)) + c * beta[i]
                higher = list(beta)
                higher[i] += 1
                key = (m + 1, tuple(higher))
                cur[key] = cur.get(key, Fraction(0)) + c
            cur = {key: c for key, c in cur.items() if c != 0}
        out[r] = cur
    return {r: sorted((m, beta, c) for (m, beta), c in v.items()) for r, v in out.items()}


# --------------------------------------------------------------------------------------------
# Angular integrals
# --------------------------------------------------------------------------------------------

# ∫_{S^{d-1}} y^γ dσ = 2 Π Γ((γ_i+1)/2) / Γ((|γ|+d)/2) if every γ_i is even, else 0.
# For even γ this is a rational multiple of PI_POWER[d] (1 in d = 1, π in d = 2 and 3).
PI_POWER = {1: sp.Integer(1), 2: sp.pi, 3: sp.pi}


@functools.lru_cache(maxsize=None)
def angular(gamma: tuple[int, ...]) -> Fraction:
    """``∫_{S^{d−1}} u^γ dσ(u) / PI_POWER[d]`` exactly, d = len(gamma)."""
    d = len(gamma)
    if any(g % 2 for g in gamma):
        return Fraction(0)
    num = 2 * sp.Mul(*[sp.gamma(sp.Rational(g + 1, 2)) for g in gamma])
    val = sp.nsimplify(num / sp.gamma(sp.Rational(sum(gamma) + d, 2)) / PI_POWER[d])
    assert val.is_Rational, (gamma, val)
    return to_fraction(val)


def sphere_area_over_pi(d: int) -> Fraction:
    """``S_{d−1} / PI_POWER[d]``: 2, 2, 4."""
    return angular((0,) * d)


# --------------------------------------------------------------------------------------------
# Reporting
# --------------------------------------------------------------------------------------------


class Report:
    """Counts checks, remembers failures, exits non-zero at the end if any failed."""

    def __init__(self, title: str, quiet: bool = False):
        self.title = title
        self.quiet = quiet
        self.passed = 0
        self.failures: list[str] = []
        if not quiet:
            print(f"== {title}")

    def check(self, ok: bool, what: str) -> bool:
        if ok:
            self.passed += 1
        else:
            self.failures.append(what)
            if len(self.failures) <= 20 and not self.quiet:
                print(f"FAIL: {what}")
        return ok

    def finish(self) -> int:
        n = self.passed + len(self.failures)
        if self.failures:
            print(f"== {self.title}: {len(self.failures)} of {n} checks FAILED")
            return 1
        print(f"== {self.title}: all {n} checks passed")
        return 0


def exit_with(code: int) -> None:
    sys.stdout.flush()
    sys.exit(code)
