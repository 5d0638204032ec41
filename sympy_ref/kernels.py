"""The kernels of Rust's ``KernelKind::ALL`` (the six of docs/method.md §7 and gaussian-uncut),
exactly, in SymPy.

``K(y; h) = σ_d h^{-d} w(|y|/h)``, ``q = |y|/h``, ``w = 0`` for ``q >= R``. Each kernel is a list
of pieces ``w(q)`` on ``[lo, hi)`` with exact rational coefficients; polynomial pieces are also
kept in the factored form of their definition, ``(a − q)^p · L(q)`` (used only to size the
rounding-error scale in ``export_kernel_values.py``, never for values).

``σ_d = 1 / (S_{d−1} ∫_0^R w(q) q^{d−1} dq)`` with ``S_0 = 2, S_1 = 2π, S_2 = 4π``: ``∫ K = 1``.
For the Gaussian (cut at ``q = 3``) this gives the closed forms ``1/(√π erf 3)``,
``1/(π(1 − e^{−9}))``, ``1/(π^{3/2} erf 3 − 6π e^{−9})``.

gaussian-uncut is the same ``exp(−q²)`` normalised over all of R^d: the integral runs to
``q = ∞``, ``σ_d = π^{−d/2}`` exactly. Its ``R = 13/2`` is only where the direct path cuts it
(``w(R) = e^{−169/4} ≈ 4.5e-19``): values are zero for ``q >= R``, as in Rust, but σ is not
renormalised to that ball (check_moments.py bounds what the cut costs).

Run ``python3 kernels.py`` to print every definition and σ_d.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

from common import Q, to_fraction

R_ = sp.Rational


@dataclass(frozen=True)
class Piece:
    lo: sp.Rational
    hi: sp.Rational
    expr: sp.Expr  # w(q) on [lo, hi)
    # Factored form (a − q)^p · cofactor(q) of the definition; p = 0 for a plain piece.
    edge: sp.Rational = R_(0)
    power: int = 0
    cofactor: sp.Expr | None = None

    @property
    def coeffs(self) -> dict[int, Fraction]:
        """``{n: c_n}`` with ``w = Σ c_n q^n`` on this piece (polynomial pieces only)."""
        return _coeffs(self.expr)


@functools.lru_cache(maxsize=None)
def _coeffs(expr) -> dict[int, Fraction]:
    poly = sp.Poly(sp.expand(expr), Q)
    return {int(m[0]): to_fraction(c) for m, c in zip(poly.monoms(), poly.coeffs()) if c != 0}


@dataclass(frozen=True)
class KernelDef:
    name: str
    R: sp.Rational
    smoothness: int | None  # None: any order (the Gaussian inside its support)
    pieces: tuple[Piece, ...] = field(default_factory=tuple)
    gaussian: bool = False
    # Normalised over all of R^d (σ from ∫_0^∞); R is then only where the direct path cuts.
    uncut: bool = False

    @property
    def max_order(self) -> int:
        """The highest derivative order the scripts check: min(smoothness, 4)."""
        return 4 if self.smoothness is None else min(self.smoothness, 4)

    def piece_at(self, q2: Fraction) -> Piece | None:
        """The piece containing ``q = sqrt(q2)`` (``lo <= q < hi``), ``None`` outside the support.

        Decided exactly on ``q²`` so that points exactly on a knot are classified exactly."""
        for p in self.pieces:
            if Fraction(int(p.lo.p), int(p.lo.q)) ** 2 <= q2 < Fraction(int(p.hi.p), int(p.hi.q)) ** 2:
                return p
        return None


def _factored(lo, hi, a, p, cofactor) -> Piece:
    expr = sp.expand((a - Q) ** p * cofactor)
    return Piece(R_(lo), R_(hi), expr, R_(a), p, sp.expand(cofactor))


def _plain(lo, hi, expr) -> Piece:
    return Piece(R_(lo), R_(hi), sp.expand(expr), R_(0), 0, sp.expand(expr))


def _build() -> dict[str, KernelDef]:
    ks = [
        KernelDef("gaussian", R_(3), None, (Piece(R_(0), R_(3), sp.exp(-Q**2)),), gaussian=True),
        # The same exp(−q²), normalised over R^d; cut at 13/2 on the direct path only.
        KernelDef(
            "gaussian-uncut",
            R_(13, 2),
            None,
            (Piece(R_(0), R_(13, 2), sp.exp(-Q**2)),),
            gaussian=True,
            uncut=True,
        ),
        # M4: (2−q)³/4 − (1−q)³ on [0, 1), (2−q)³/4 on [1, 2).
        KernelDef(
            "cubic-spline",
            R_(2),
            2,
            (
                _plain(0, 1, (2 - Q) ** 3 / 4 - (1 - Q) ** 3),
                _factored(1, 2, 2, 3, R_(1, 4)),
            ),
        ),
        # M6: (3−q)⁵₊ − 6(2−q)⁵₊ + 15(1−q)⁵₊.
        KernelDef(
            "quintic-spline",
            R_(3),
            4,
            (
                _plain(0, 1, (3 - Q) ** 5 - 6 * (2 - Q) ** 5 + 15 * (1 - Q) ** 5),
                _plain(1, 2, (3 - Q) ** 5 - 6 * (2 - Q) ** 5),
                _factored(2, 3, 3, 5, sp.Integer(1)),
            ),
        ),
        # Wendland: (1 − q/2)^p L(q) = (2 − q)^p · 2^{−p} L(q).
        KernelDef("wendland-c2", R_(2), 2, (_factored(0, 2, 2, 4, (2 * Q + 1) / 2**4),)),
        KernelDef(
            "wendland-c4", R_(2), 4, (_factored(0, 2, 2, 6, (R_(35, 12) * Q**2 + 3 * Q + 1) / 2**6),)
        ),
        KernelDef(
            "wendland-c6",
            R_(2),
            6,
            (_factored(0, 2, 2, 8, (4 * Q**3 + R_(25, 4) * Q**2 + 4 * Q + 1) / 2**8),),
        ),
    ]
    # The defining formulas of the brief, restated independently of the piece construction.
    definitions = {
        "wendland-c2": (1 - Q / 2) ** 4 * (2 * Q + 1),
        "wendland-c4": (1 - Q / 2) ** 6 * (R_(35, 12) * Q**2 + 3 * Q + 1),
        "wendland-c6": (1 - Q / 2) ** 8 * (4 * Q**3 + R_(25, 4) * Q**2 + 4 * Q + 1),
    }
    for k in ks:
        if k.name in definitions:
            assert sp.expand(k.pieces[0].expr - definitions[k.name]) == 0, k.name
        # Pieces tile [0, R) without gaps.
        assert k.pieces[0].lo == 0 and k.pieces[-1].hi == k.R
        for a, b in zip(k.pieces, k.pieces[1:]):
            assert a.hi == b.lo
    return {k.name: k for k in ks}


KERNELS: dict[str, KernelDef] = _build()
NAMES = list(KERNELS)  # docs/method.md §7 order, as KernelKind::ALL


def sphere_area(d: int):
    return {1: sp.Integer(2), 2: 2 * sp.pi, 3: 4 * sp.pi}[d]


@functools.lru_cache(maxsize=None)
def mass(name: str, d: int):
    """``S_{d−1} ∫_0^R w(q) q^{d−1} dq`` exactly (``sympy.integrate`` per piece); for an uncut
    kernel ``∫_0^∞`` (its one piece continued to infinity), which must be ``π^{d/2}``."""
    k = KERNELS[name]
    if k.uncut:
        (p,) = k.pieces
        total = sp.integrate(p.expr * Q ** (d - 1), (Q, 0, sp.oo))
        out = sp.expand(sphere_area(d) * total)
        assert sp.simplify(out - sp.pi ** sp.Rational(d, 2)) == 0, (name, d, out)
        return out
    total = sum(sp.integrate(p.expr * Q ** (d - 1), (Q, p.lo, p.hi)) for p in k.pieces)
    return sp.expand(sphere_area(d) * total)


@functools.lru_cache(maxsize=None)
def sigma(name: str, d: int):
    """``σ_d`` exactly."""
    return 1 / mass(name, d)


def main() -> None:
    for name, k in KERNELS.items():
        sm = "any" if k.smoothness is None else k.smoothness
        cut = " (direct path's cut only; normalised over R^d)" if k.uncut else ""
        print(f"{name}: R = {k.R}{cut}, smooth to order {sm}, checked up to order {k.max_order}")
        for p in k.pieces:
            form = f"(({p.edge}) - q)^{p.power} * ({p.cofactor})" if p.power else "plain"
            print(f"   [{p.lo}, {p.hi}): w = {p.expr}   [{form}]")
        for d in (1, 2, 3):
            s = sigma(name, d)
            print(f"   sigma_{d} = {s} = {sp.N(s, 25)}")


if __name__ == "__main__":
    main()
