"""Exact checks of the kernels and of the continuum moment identities (docs/method.md §7, §8).

For every kernel and d = 1, 2, 3:

1. The definition: the pieces join with continuous derivatives up to the claimed smoothness s
   (and vanish with them at q = R); the innermost piece has no odd power q^n with n <= s
   (|y|^n, n odd, is exactly C^{n−1} at y = 0). Printed: where smoothness s + 1 first fails.
2. ∫ K dy = 1 exactly, with σ_d from kernels.py and the integral computed independently here
   (angular monomial integrals × radial integrals).
3. For all |α|, |r| <= min(s, 4):

       ∫ y^α/α! D^r K dy = (−1)^{|r|} μ_{α−r}/(α−r)!  if α >= r componentwise, else 0,

   with μ_β = ∫ y^β K dy. D^r K comes from sympy.diff of each piece of w(sqrt(y·y)) (never
   from the radial recurrence or the generator). Every integrand Σ c y^γ q^k on a piece reduces
   exactly to  c · ∫_{S^{d−1}} u^γ dσ · ∫_lo^hi q^{|γ|+k+d−1} dq;  terms are grouped by radial
   power before integrating, so the angular averages (unique functions of q) are what is
   integrated. Piecewise-polynomial kernels: everything is rational (times the common factor
   π for d = 2, 3, divided out on both sides); a radial power q^{−1} on a piece away from 0
   would give logarithms, which are tracked symbolically and must cancel.

   The Gaussian is cut at q = R = 3, so K jumps there by σ e^{−9} and integration by parts
   leaves boundary terms. Therefore:
     (a) the identity is checked exactly for the untruncated Gaussian exp(−|y|²) over R^d;
     (b) for the truncated kernel the defect  δ = LHS − RHS  is computed exactly (closed forms in
         1, e^{−R²}, √π, √π erf R; by (a) it is a rational multiple of e^{−R²}, checked) and
         checked against the a-priori bound that follows from (a):
         K_trunc = K_∞ on the ball, so δ = −∫_{|y|>R} y^α/α! D^r K_∞ dy
                                          + (−1)^{|r|} ∫_{|y|>R} y^{α−r}/(α−r)! K_∞ dy,
         and with |y^β| <= q^{|β|} and D^r e^{−|y|²} = H_r(y) e^{−|y|²},
         |δ| <= σ S_{d−1} [ Σ_γ |h_γ| T(|γ|+|α|+d−1)/α! + T(|α−r|+d−1)/(α−r)! ],
         T(p) = ∫_R^∞ q^p e^{−q²} dq = Γ((p+1)/2, R²)/2  (each term is O(R^p e^{−R²})).
   gaussian-uncut is the same exp(−|y|²) with σ = π^{−d/2}, normalised over R^d: for it (a) IS
   the kernel, so ∫K = 1, the identities and the ±1 diagonal hold exactly; (b) with R = 6.5
   bounds what the direct path's cut costs (σ kept, so there ∫K = 1 − δ_0 as well).

Exits non-zero on any failure.
"""

from __future__ import annotations

import functools
import sys
import time
from fractions import Fraction

import mpmath
import sympy as sp

from common import (
    PI_POWER,
    Q,
    Report,
    angular,
    diff_gauss,
    diff_poly_radial,
    factorial,
    multi_indices,
    sphere_area_over_pi,
)
from kernels import KERNELS, sigma

mpmath.mp.dps = 40


# --------------------------------------------------------------------------------------------
# 1. Definitions
# --------------------------------------------------------------------------------------------


def check_definition(rep: Report, name: str) -> None:
    k = KERNELS[name]
    if k.gaussian:
        jump = k.pieces[0].expr.subs(Q, k.R)
        R, R2 = show(k.R), show(k.R**2)
        rep.check(jump == sp.exp(-k.R**2), f"{name}: w({R}−) = e^-{R2}")
        if k.uncut:
            print(f"  {name}: entire in q² on all of R^d (normalised there); the direct path's cut at q = {R}"
                  f" drops w({R}) = e^-{R2} = {mpmath.nstr(mpmath.exp(-mp_rat(k.R**2)), 5)}")
        else:
            print(f"  {name}: entire in q² inside the support; jumps by w({R}−) = e^-{R2} = {sp.N(jump, 5)} at q = {R}")
        return
    s = k.smoothness
    first_break = None
    knots = [(a, b, a.hi) for a, b in zip(k.pieces, k.pieces[1:])] + [(k.pieces[-1], None, k.R)]
    for j in range(s + 2):
        for left, right, at in knots:
            lv = sp.diff(left.expr, Q, j).subs(Q, at)
            rv = 0 if right is None else sp.diff(right.expr, Q, j).subs(Q, at)
            ok = sp.simplify(lv - rv) == 0
            if j <= s:
                rep.check(ok, f"{name}: w^({j}) continuous at q = {at}")
            elif not ok and first_break is None:
                first_break = f"w^({j}) jumps at q = {at}"
    odd = {n: c for n, c in k.pieces[0].coeffs.items() if n % 2 == 1}
    for n, c in odd.items():
        rep.check(n > s, f"{name}: odd term {c} q^{n} at the origin limits smoothness to {n - 1} < {s}")
    lowest = min(odd) if odd else None
    if lowest is not None and lowest == s + 1 and first_break is None:
        first_break = f"|y|^{lowest} at the origin"
    elif lowest is not None and lowest == s + 1:
        first_break += f"; |y|^{lowest} at the origin"
    print(f"  {name}: C^{s} verified; order {s + 1} fails: {first_break or 'NOT (smoother than claimed)'}")


# --------------------------------------------------------------------------------------------
# 2, 3. Piecewise-polynomial kernels: exact rational arithmetic
# --------------------------------------------------------------------------------------------


class Exact:
    """A rational number plus rational multiples of logarithms of rationals."""

    __slots__ = ("rat", "logs")

    def __init__(self, rat=Fraction(0), logs=None):
        self.rat = Fraction(rat)
        self.logs = dict(logs or {})

    def __add__(self, o: "Exact") -> "Exact":
        logs = dict(self.logs)
        for a, c in o.logs.items():
            logs[a] = logs.get(a, Fraction(0)) + c
        return Exact(self.rat + o.rat, {a: c for a, c in logs.items() if c != 0})

    def scale(self, s: Fraction) -> "Exact":
        return Exact(self.rat * s, {a: c * s for a, c in self.logs.items()})

    def __eq__(self, o) -> bool:
        d = self + o.scale(Fraction(-1))
        return d.rat == 0 and not d.logs

    def __repr__(self) -> str:
        parts = [str(self.rat)] + [f"{c}*log({a})" for a, c in self.logs.items()]
        return " + ".join(parts)


def radial_integral(by_power: dict[int, Fraction], lo: Fraction, hi: Fraction) -> Exact:
    """``∫_lo^hi Σ_p c_p q^p dq`` exactly. A non-integrable power at q = 0 is an error."""
    out = Exact()
    for p, c in by_power.items():
        if c == 0:
            continue
        if p == -1:
            if lo == 0:
                raise ArithmeticError("q^-1 at the origin: integrand not integrable")
            # log(hi) − log(lo); log 1 = 0.
            logs = {a: s * c for a, s in ((hi, 1), (lo, -1)) if a != 1}
            out = out + Exact(0, logs)
        else:
            if p < -1 and lo == 0:
                raise ArithmeticError(f"q^{p} at the origin: integrand not integrable")
            out = out + Exact((hi ** (p + 1) - lo ** (p + 1)) * c / (p + 1))
    return out


def frac(r) -> Fraction:
    return Fraction(int(r.p), int(r.q))


@functools.lru_cache(maxsize=None)
def poly_derivative(name: str, d: int, r: tuple, piece_index: int) -> dict:
    piece = KERNELS[name].pieces[piece_index]
    return diff_poly_radial(d, piece.coeffs, r)


def poly_moment(name: str, d: int, alpha: tuple, r: tuple) -> Exact:
    """``∫ y^α D^r w(|y|) dy / PI_POWER[d]`` (no σ, no 1/α!)."""
    total = Exact()
    for i, piece in enumerate(KERNELS[name].pieces):
        by_power: dict[int, Fraction] = {}
        for (gamma, k), c in poly_derivative(name, d, r, i).items():
            g = tuple(a + b for a, b in zip(gamma, alpha))
            ang = angular(g)
            if ang:
                p = sum(g) + k + d - 1
                by_power[p] = by_power.get(p, Fraction(0)) + c * ang
        total = total + radial_integral(by_power, frac(piece.lo), frac(piece.hi))
    return total


def check_polynomial_kernel(rep: Report, name: str, n: int | None = None, verbose: bool = True) -> None:
    k = KERNELS[name]
    n = k.max_order if n is None else n
    for d in (1, 2, 3):
        # ∫K = 1: σ_d (sympy.integrate in kernels.py) times the mass computed here.
        mass = poly_moment(name, d, (0,) * d, (0,) * d)
        ok = not mass.logs and sp.simplify(sigma(name, d) * PI_POWER[d] * sp.Rational(mass.rat.numerator, mass.rat.denominator) - 1) == 0
        rep.check(ok, f"{name} d={d}: ∫K = 1 (σ = {sigma(name, d)}, mass/π^c = {mass})")
        idx = multi_indices(d, n)
        nontrivial = 0
        for r in idx:
            for alpha in idx:
                lhs = poly_moment(name, d, alpha, r).scale(Fraction(1, factorial(alpha)))
                if all(a >= b for a, b in zip(alpha, r)):
                    beta = tuple(a - b for a, b in zip(alpha, r))
                    rhs = poly_moment(name, d, beta, (0,) * d).scale(
                        Fraction((-1) ** sum(r), factorial(beta))
                    )
                else:
                    rhs = Exact()
                nontrivial += rhs.rat != 0
                rep.check(lhs == rhs, f"{name} d={d} alpha={alpha} r={r}: {lhs} != {rhs}")
                if alpha == r:
                    # The continuum matrix has (−1)^{|r|} on its diagonal (σ included).
                    diag = sigma(name, d) * PI_POWER[d] * sp.Rational(lhs.rat.numerator, lhs.rat.denominator)
                    rep.check(not lhs.logs and sp.simplify(diag - (-1) ** sum(r)) == 0, f"{name} d={d} r={r}: diagonal {diag}")
        if verbose:
            print(f"  {name} d={d}: ∫K = 1 exactly; {len(idx)}x{len(idx)} moment identities (|alpha|,|r| <= {n}) exact, {nontrivial} non-zero, diagonal ±1")


# --------------------------------------------------------------------------------------------
# The Gaussians: exact linear combinations of 1, e^{−R²}, √π, √π·erf(R)
# --------------------------------------------------------------------------------------------

SQPI = sp.sqrt(sp.pi)
_Es, _Ps, _Fs = sp.symbols("E P F")


def basis(R) -> tuple:
    """``(1, e^{−R²}, √π, √π erf R)``: integrals to R fill slots 0, 1, 3; integrals to ∞ fill
    slots 0 and 2 only (so one basis serves both)."""
    return (sp.Integer(1), sp.exp(-R**2), SQPI, SQPI * sp.erf(R))


def lin(expr, R) -> tuple[Fraction, ...]:
    """Coordinates of ``expr`` in basis(R) (exact; fails if expr is not such a combination)."""
    _, e_r, _, sqpi_erf = basis(R)
    e = sp.expand(expr).xreplace({e_r: _Es, sp.erf(R): _Fs, SQPI: _Ps})
    poly = sp.Poly(e, _Es, _Ps, _Fs)
    coords = [Fraction(0)] * 4
    slot = {(0, 0, 0): 0, (1, 0, 0): 1, (0, 1, 0): 2, (0, 1, 1): 3}
    for m, c in zip(poly.monoms(), poly.coeffs()):
        coords[slot[m]] += frac(sp.Rational(c))
    return tuple(coords)


def lin_add(a, b, s=Fraction(1)):
    return tuple(x + s * y for x, y in zip(a, b))


ZERO = (Fraction(0),) * 4


def lin_value(v, R) -> mpmath.mpf:
    r = mp_rat(R)
    values = (mpmath.mpf(1), mpmath.exp(-r * r), mpmath.sqrt(mpmath.pi), mpmath.sqrt(mpmath.pi) * mpmath.erf(r))
    return sum(mpmath.mpf(c.numerator) / c.denominator * b for c, b in zip(v, values))


def mp_rat(R) -> mpmath.mpf:
    return mpmath.mpf(int(R.p)) / int(R.q)


def show(x) -> str:
    """A rational as printed in the report: 3, 9, 6.5, 42.25."""
    return str(x) if x.q == 1 else repr(float(x))


def _check_gauss_reduction(R) -> None:
    """The reduction formula behind gauss_radial, verified symbolically: for every p,
    d/dq [−q^{p−1} e^{−q²}/2] = q^p e^{−q²} − (p−1)/2 · q^{p−2} e^{−q²}; and the base cases
    (and p = 2, 3) against sympy.integrate, to R and to ∞."""
    p = sp.Symbol("p")
    lhs = sp.diff(-(Q ** (p - 1)) * sp.exp(-Q**2) / 2, Q)
    rhs = Q**p * sp.exp(-Q**2) - (p - 1) / 2 * Q ** (p - 2) * sp.exp(-Q**2)
    assert sp.simplify(lhs - rhs) == 0
    for n in range(4):
        for cut in (R, None):
            upper = sp.oo if cut is None else cut
            direct = lin(sp.integrate(Q**n * sp.exp(-Q**2), (Q, 0, upper)), R)
            assert direct == gauss_radial(n, cut), (n, cut)


@functools.lru_cache(maxsize=None)
def gauss_radial(p: int, cut):
    """``I_p = ∫_0^{R or ∞} q^p e^{−q²} dq`` in basis(R) (cut = R, or None for ∞), by the exact
    reduction ``I_p = (p−1)/2 · I_{p−2} − [R^{p−1} e^{−R²}/2 if cut]`` from
    ``I_0 = √π erf(R)/2 (√π/2)``, ``I_1 = (1 − e^{−R²})/2 (1/2)``.
    (sympy.integrate is exact too but takes minutes for large p; see _check_gauss_reduction.)"""
    h = Fraction(1, 2)
    if p == 0:
        return (0, 0, 0, h) if cut is not None else (0, 0, h, 0)
    if p == 1:
        return (h, -h, 0, 0) if cut is not None else (h, 0, 0, 0)
    out = tuple(Fraction(p - 1, 2) * c for c in gauss_radial(p - 2, cut))
    if cut is not None:
        out = lin_add(out, (0, 1, 0, 0), -frac(cut ** (p - 1)) / 2)
    return tuple(Fraction(c) for c in out)


@functools.lru_cache(maxsize=None)
def gauss_tail(p: int, R) -> mpmath.mpf:
    """``T(p) = ∫_R^∞ q^p e^{−q²} dq = Γ((p+1)/2, R²)/2``."""
    r = mp_rat(R)
    return mpmath.gammainc(mpmath.mpf(p + 1) / 2, r * r) / 2


def gauss_moment(d: int, alpha: tuple, r: tuple, cut):
    """``∫ y^α D^r e^{−|y|²} dy / PI_POWER[d]`` over the ball |y| < cut, or over R^d (None)."""
    out = ZERO
    for gamma, c in diff_gauss(d, r).items():
        g = tuple(a + b for a, b in zip(gamma, alpha))
        ang = angular(g)
        if ang:
            out = lin_add(out, gauss_radial(sum(g) + d - 1, cut), c * ang)
    return out


def check_gaussian(rep: Report, name: str) -> None:
    k = KERNELS[name]
    n, R = k.max_order, k.R
    _check_gauss_reduction(R)
    Rs, R2s = show(R), show(R**2)
    what = "cut on the direct path" if k.uncut else "cut"
    print(f"  {name}, {what} at q = {Rs}: tolerance for the defect δ = LHS − RHS (a-priori, from the exact identity on R^d):\n"
          "    |δ| <= σ S_{d-1} [ Σ_γ |h_γ| T(|γ|+|α|+d−1)/α! + T(|α−r|+d−1)/(α−r)! ],  D^r e^{-|y|²} = Σ_γ h_γ y^γ e^{-|y|²},\n"
          f"    T(p) = ∫_{Rs}^∞ q^p e^{{-q²}} dq = Γ((p+1)/2, {R2s})/2 = O({Rs}^(p−1) e^-{R2s})")
    rep.check(True, f"{name}: radial reduction formula and its base cases against sympy.integrate (to {R} and ∞)")
    for d in (1, 2, 3):
        sig = sigma(name, d)
        # ∫K = 1 where the kernel is normalised: over the ball for the cut Gaussian, R^d uncut.
        mass = gauss_moment(d, (0,) * d, (0,) * d, None if k.uncut else R)
        mass_expr = PI_POWER[d] * sum(sp.Rational(c.numerator, c.denominator) * b for c, b in zip(mass, basis(R)))
        rep.check(sp.simplify(sig * mass_expr - 1) == 0, f"{name} d={d}: ∫K = 1")
        sig_num = mpmath.mpf(str(sp.N(sig, 40)))
        pi_c = mpmath.pi if d > 1 else mpmath.mpf(1)
        area = float(sphere_area_over_pi(d)) * pi_c
        idx = multi_indices(d, n)
        worst_defect, worst_ratio, worst_bound, nonzero_defects = mpmath.mpf(0), 0.0, mpmath.mpf(0), 0
        worst_low = mpmath.mpf(0)  # |α|, |r| <= 2
        for r in idx:
            h = diff_gauss(d, r)
            for alpha in idx:
                inv_a = Fraction(1, factorial(alpha))
                ge = all(a >= b for a, b in zip(alpha, r))
                beta = tuple(a - b for a, b in zip(alpha, r))
                sign_b = Fraction((-1) ** sum(r), factorial(beta)) if ge else Fraction(0)
                # (a) untruncated, exact.
                lhs = tuple(c * inv_a for c in gauss_moment(d, alpha, r, None))
                rhs = tuple(c * sign_b for c in gauss_moment(d, beta, (0,) * d, None)) if ge else ZERO
                rep.check(lhs == rhs, f"{name} (untruncated) d={d} alpha={alpha} r={r}: {lhs} != {rhs}")
                if k.uncut and alpha == r:
                    # The continuum matrix of the uncut kernel has (−1)^{|r|} on its diagonal.
                    diag = sig * PI_POWER[d] * sum(sp.Rational(c.numerator, c.denominator) * b for c, b in zip(lhs, basis(R)))
                    rep.check(sp.simplify(diag - (-1) ** sum(r)) == 0, f"{name} d={d} r={r}: diagonal {diag}")
                # (b) truncated: exact defect against the a-priori tail bound.
                lhs_t = tuple(c * inv_a for c in gauss_moment(d, alpha, r, R))
                rhs_t = tuple(c * sign_b for c in gauss_moment(d, beta, (0,) * d, R)) if ge else ZERO
                exact_defect = lin_add(lhs_t, rhs_t, Fraction(-1))
                # By (a), only the e^{−R²} coordinate can survive.
                rep.check(exact_defect[0] == exact_defect[2] == exact_defect[3] == 0,
                          f"{name} (cut at {R}) d={d} alpha={alpha} r={r}: defect {exact_defect} not a multiple of e^-R²")
                defect = abs(sig_num * pi_c * lin_value(exact_defect, R))
                bound = sum(abs(c) * gauss_tail(sum(g) + sum(alpha) + d - 1, R) for g, c in h.items()) * inv_a
                if ge:
                    bound += gauss_tail(sum(beta) + d - 1, R) * abs(sign_b)
                bound *= sig_num * area
                if exact_defect != ZERO:
                    nonzero_defects += 1
                rep.check(defect <= bound, f"{name} (cut at {R}) d={d} alpha={alpha} r={r}: defect {defect} > bound {bound}")
                if max(sum(alpha), sum(r)) <= 2:
                    worst_low = max(worst_low, defect)
                worst_defect = max(worst_defect, defect)
                worst_bound = max(worst_bound, bound)
                if bound > 0:
                    worst_ratio = max(worst_ratio, float(defect / bound))
        where = "on R^d" if k.uncut else "over the ball"
        diag = ", diagonal ±1" if k.uncut else ""
        lost = ""
        if k.uncut:
            # σ is not renormalised to the ball: the cut kernel's mass falls short by
            # σ S_{d−1} T(d−1), here exactly (closed forms) and by Γ(d/2, R²), which must agree.
            cut_mass = sig_num * pi_c * lin_value(gauss_moment(d, (0,) * d, (0,) * d, R), R)
            lost = sig_num * area * gauss_tail(d - 1, R)
            rep.check(abs((1 - cut_mass) - lost) <= mpmath.mpf(10) ** -35, f"{name} d={d}: 1 − ∫_cut K = {1 - cut_mass} vs {lost}")
            lost = f"; mass lost, 1 − ∫_cut K = {mpmath.nstr(lost, 3)}"
        print(
            f"  {name} d={d}: ∫K = 1 exactly {where} (σ = {sig}); {len(idx)}x{len(idx)} identities exact for exp(-|y|²) on R^d{diag};\n"
            f"    cut at q = {Rs}: {nonzero_defects} identities have a non-zero defect (each a rational multiple of e^-{R2s}),"
            f" max |defect| = {mpmath.nstr(worst_defect, 3)} ({mpmath.nstr(worst_low, 3)} for |α|, |r| <= 2)"
            f" <= its bound (max bound {mpmath.nstr(worst_bound, 3)}, max defect/bound = {worst_ratio:.3f}){lost}"
        )


def negative_control(rep: Report) -> None:
    """The identities must be sensitive to smoothness: w = 1 − 3q² + 2q³ on [0, 1) is C¹ but not
    C² at q = 1 (w''(1−) = 6), so every |r| <= 2 identity must hold and some |r| = 3 one fail
    (integration by parts leaves a surface term)."""
    from kernels import KernelDef, _plain

    name = "negative-control-C1"
    KERNELS[name] = KernelDef(name, sp.Integer(1), 1, (_plain(0, 1, 1 - 3 * Q**2 + 2 * Q**3),))
    try:
        for n, expect_fail in ((2, False), (3, True)):
            sub = Report(name, quiet=True)
            check_polynomial_kernel(sub, name, n, verbose=False)
            ok = bool(sub.failures) == expect_fail
            rep.check(ok, f"negative control up to order {n}: {len(sub.failures)} failures")
        print("  negative control (a C^1 kernel): identities hold up to |r| = 2 and fail at |r| = 3, as they must")
    finally:
        del KERNELS[name]
        sigma.cache_clear()


def main() -> int:
    t0 = time.time()
    rep = Report("check_moments: kernel definitions, ∫K = 1, continuum moment identities (docs/method.md §7, §8)")
    print("kernel definitions:")
    for name in KERNELS:
        check_definition(rep, name)
    print("normalisation and moment identities:")
    for name, k in KERNELS.items():
        if k.gaussian:
            check_gaussian(rep, name)
    for name, k in KERNELS.items():
        if not k.gaussian:
            check_polynomial_kernel(rep, name)
    negative_control(rep)
    print(f"  ({time.time() - t0:.1f} s)")
    return rep.finish()


if __name__ == "__main__":
    sys.exit(main())
