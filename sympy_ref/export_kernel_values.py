"""Exact reference values of the kernels and their derivatives, for tests/sympy_values.rs.

Writes ``data/kernel_values.json`` (deterministic; ``--out PATH`` to write elsewhere): for each
kernel of docs/method.md §7 and d = 1, 2, 3,

* ``sigma``: σ_d to 25 significant digits;
* at 14 sample points y (binary64 numbers, so the Rust test evaluates at exactly the same
  point): y = 0, |y| = 2^-10, inside every piece, just below/above the knots q = 1, 2, 3
  (± 2^-10), exactly on q = 1 and q = 2 (axis points), and q = 3.5 (outside every cut support
  but gaussian-uncut's); a kernel whose support reaches beyond 3.5 (gaussian-uncut, R = 6.5)
  gets three more: q = 5 and R ± 2^-10 (just inside and just outside its cut), 17 in all:
  ``values[i]`` = (D^r K)(y; h = 1) with σ included for every r = ``multi_indices[i]``,
  |r| <= min(smoothness, 4), rounded to 25 significant digits from its exact value;
* ``scales[i]``: the rounding-error scale S(y) of that value (below), 3 digits.

Exact values. D^r of each polynomial piece comes from sympy.diff of w(sqrt(y·y)) (common.py,
independent of the radial recurrence and of the generator), as Σ c y^γ q^k with rational c.
With y rational and q = sqrt(s), s = y·y rational, this is exactly A + B·sqrt(s) with rational
A, B; it is evaluated without cancellation ((A² − B²s)/(A − B sqrt(s)) when A, B differ in sign)
at 60 digits. The Gaussian (either one) is σ H_r(y) e^{−s} with H_r an exact rational
polynomial and σ exact (π^{−d/2} for gaussian-uncut). At y = 0 the
value is the limit: odd powers q^n (n odd) contribute |y|^n terms with n > |r| (checked), whose
derivatives of order |r| vanish at 0, and even powers are polynomials, evaluated at 0.

Error scale. Writing the value as σ Σ_m P_{r,m}(y) F_m(q), a floating-point evaluation of the
kernel's formula in either of its two standard forms — expanded Laurent polynomials F_m = Σ c_n q^n
(Horner), or factored F_m = (a − q)^{p−m} L_m(q) — with q = |y| rounded, errs by at most
γ_N · S(y) with N the length of the longest chain of roundings (< 100, see the Rust test) and

    S(y) = σ Σ_m (Σ_β |c_{r,m,β} y^β|) · ( min over the form of  Ã_m(q)  +  q |F_m'(q)| ),
    Ã_m(q) = Σ |c_n| q^n  (expanded)   or   |a − q|^{p−m} Σ |l_n| q^n  (factored),

the standard a-priori bounds for Horner's rule and sums (Higham, ASNA, ch. 3-4, §5.1) plus the
first-order effect of the relative error of q (q |F_m'| per unit). The form giving the smaller
S is used per sample (per piece for all m at once): a code that is less accurate than the better
standard form fails. For the Gaussian Ã_m = |F_m| = 2^m e^{−q²}. Outside the support S = 0 (the
value must be exactly 0), and at y = 0 only the constant terms count.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
from decimal import Decimal
from fractions import Fraction

import mpmath
import sympy as sp

from common import Q, diff_gauss, diff_power, diff_poly_radial, multi_indices, recurrence_table
from kernels import KERNELS, sigma

mpmath.mp.dps = 60
DIGITS = 25
HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_OUT = os.path.join(HERE, "data", "kernel_values.json")

# Unnormalised integer directions with integer norms, cycled through the samples so that
# signs and mixed derivatives vary.
DIRECTIONS = {
    1: [(1, 1), (-1, 1)],
    2: [((3, -4), 5), ((-12, 5), 13), ((8, 15), 17)],
    3: [((2, -3, 6), 7), ((-1, 2, 2), 3), ((4, 4, -7), 9), ((-6, -2, 9), 11)],
}
EPS_Q = Fraction(1, 2**10)
# (target q, None) → along a direction; (q, "axis") → exactly on a coordinate axis.
TARGETS = [
    (Fraction(0), "axis"),
    (EPS_Q, None),
    (Fraction(3, 10), None),
    (Fraction(7, 10), None),
    (1 - EPS_Q, None),
    (Fraction(1), "axis"),
    (1 + EPS_Q, None),
    (Fraction(3, 2), None),
    (2 - EPS_Q, None),
    (Fraction(2), "axis"),
    (2 + EPS_Q, None),
    (Fraction(5, 2), None),
    (3 - EPS_Q, None),
    (Fraction(7, 2), None),
]
GRID = 2**24  # coordinates are multiples of 2^-24: exact in binary64


def targets(R: Fraction) -> list:
    """TARGETS, plus q = 5 and R ± 2^-10 for a support reaching beyond the last target."""
    if R <= TARGETS[-1][0]:
        return TARGETS
    return TARGETS + [(Fraction(5), None), (R - EPS_Q, None), (R + EPS_Q, None)]


def sample_points(d: int, R: Fraction = Fraction(3)) -> list[tuple[Fraction, ...]]:
    pts = []
    dirs = DIRECTIONS[d] if d > 1 else [((1,), 1), ((-1,), 1)]
    for i, (q, kind) in enumerate(targets(R)):
        if kind == "axis":
            y = [Fraction(0)] * d
            y[i % d] = q * (-1 if i % 2 else 1)
        else:
            u, norm = dirs[i % len(dirs)]
            y = [Fraction(round(q * c * GRID / norm), GRID) for c in u]
        pts.append(tuple(y))
    return pts


# --------------------------------------------------------------------------------------------
# Exact values
# --------------------------------------------------------------------------------------------


def mp(x: Fraction) -> mpmath.mpf:
    return mpmath.mpf(x.numerator) / x.denominator


def a_plus_b_sqrt(a: Fraction, b: Fraction, s: Fraction) -> mpmath.mpf:
    """``a + b sqrt(s)`` to full working precision, free of cancellation."""
    if a == 0 or b == 0 or (a > 0) == (b > 0):
        return mp(a) + mp(b) * mpmath.sqrt(mp(s))
    return mp(a * a - b * b * s) / (mp(a) - mp(b) * mpmath.sqrt(mp(s)))


def split_sqrt(terms: dict, y: tuple, s: Fraction) -> tuple[Fraction, Fraction]:
    """``Σ c y^γ q^k`` at y (q = sqrt(s)) as exact ``(A, B)`` with value ``A + B sqrt(s)``."""
    a = b = Fraction(0)
    for (gamma, k), c in terms.items():
        mono = c
        for yi, g in zip(y, gamma):
            mono *= yi**g
        if k % 2 == 0:
            a += mono * s ** (k // 2)
        else:
            b += mono * s ** ((k - 1) // 2)
    return a, b


@functools.lru_cache(maxsize=None)
def sigma_mp(name: str, d: int) -> mpmath.mpf:
    return mpmath.mpf(str(sp.N(sigma(name, d), 70)))


def exact_value(name: str, d: int, r: tuple, y: tuple) -> mpmath.mpf:
    k = KERNELS[name]
    s = sum(v * v for v in y)
    piece = k.piece_at(s)
    if piece is None:
        return mpmath.mpf(0)
    if k.gaussian:
        h = sum(c * _mono(y, g) for g, c in diff_gauss(d, r).items())
        return sigma_mp(name, d) * mp(h) * mpmath.exp(-mp(s))
    if s == 0:
        # The limit at y = 0: odd powers give |y|^n with n > |r| (C^{n−1}, zero derivatives of
        # order |r| at 0); even powers give polynomials.
        total = Fraction(0)
        for n, c in piece.coeffs.items():
            if n % 2:
                assert n > sum(r), f"{name}: q^{n} term is not {sum(r)} times differentiable at 0"
                continue
            for (gamma, kk), v in diff_power(d, n, r).items():
                if sum(gamma) == 0 and kk == 0:
                    total += c * v
        return sigma_mp(name, d) * mp(total)
    a, b = split_sqrt(diff_poly_radial(d, piece.coeffs, r), y, s)
    return sigma_mp(name, d) * a_plus_b_sqrt(a, b, s)


def _mono(y, g) -> Fraction:
    out = Fraction(1)
    for yi, e in zip(y, g):
        out *= yi**e
    return out


# --------------------------------------------------------------------------------------------
# Error scales
# --------------------------------------------------------------------------------------------


def _laurent(expr) -> dict[int, Fraction]:
    out = {}
    for mono, c in sp.expand(expr).as_coefficients_dict().items():
        p = mono.as_powers_dict()
        assert set(p) <= {Q, sp.Integer(1)}, expr
        out[int(p.get(Q, 0))] = Fraction(int(sp.Rational(c).p), int(sp.Rational(c).q))
    return out


@functools.lru_cache(maxsize=None)
def piece_forms(name: str, piece_index: int, m: int):
    """Forms of F_m on one piece: (expanded Laurent, factored (a, p − m, L_m) or None,
    derivative dF_m/dq as expanded Laurent)."""
    piece = KERNELS[name].pieces[piece_index]
    f = piece.expr
    for _ in range(m):
        f = sp.expand(sp.diff(f, Q) / Q)
    expanded = _laurent(f)
    derivative = _laurent(sp.diff(f, Q))
    factored = None
    if piece.power:
        p = piece.power - m
        assert p >= 0
        cof = sp.expand(sp.cancel(f / (piece.edge - Q) ** p))
        assert sp.expand((piece.edge - Q) ** p * cof - f) == 0
        factored = (piece.edge, p, _laurent(cof))
    return expanded, factored, derivative


def _abs_eval(coeffs: dict[int, Fraction], q: mpmath.mpf) -> mpmath.mpf:
    """``Σ |c_n| q^n``; at q = 0 only the constant term (the Rust limit drops negative powers,
    which only ever multiply polynomials vanishing at 0)."""
    if q == 0:
        return abs(mp(coeffs.get(0, Fraction(0))))
    return sum(abs(mp(c)) * q**n for n, c in coeffs.items())


def scale(name: str, d: int, r: tuple, y: tuple, table: dict) -> mpmath.mpf:
    """S(y) (module docstring), in mpmath throughout so that the file is the same everywhere."""
    k = KERNELS[name]
    s = sum(v * v for v in y)
    piece = k.piece_at(s)
    if piece is None:
        return mpmath.mpf(0)
    q = mpmath.sqrt(mp(s))
    # Σ_β |c y^β| per m (exact).
    pm: dict[int, Fraction] = {}
    for m, beta, c in table[r]:
        pm[m] = pm.get(m, Fraction(0)) + abs(c * _mono(y, beta))
    sig = sigma_mp(name, d)
    if k.gaussian:
        g = mpmath.exp(-mp(s))
        return sig * sum(mp(v) * 2**m * g * (1 + 2 * q * q) for m, v in pm.items())
    i = k.pieces.index(piece)
    expanded_total = factored_total = cond = mpmath.mpf(0)
    for m, v in pm.items():
        expanded, factored, derivative = piece_forms(name, i, m)
        expanded_total += mp(v) * _abs_eval(expanded, q)
        if factored is not None:
            a, p, cof = factored
            factored_total += mp(v) * abs(mp(Fraction(int(a.p), int(a.q))) - q) ** p * _abs_eval(cof, q)
        if q > 0:
            # q |F_m'(q)| from exact coefficients at 60 digits (in double precision the
            # expanded form cancels catastrophically near the edge).
            cond += mp(v) * q * abs(sum(mp(c) * q**n for n, c in derivative.items()))
    best = expanded_total if piece.power == 0 else min(expanded_total, factored_total)
    return sig * (best + cond)


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------


def fmt(v: mpmath.mpf) -> str:
    if v == 0:
        return "0"
    return format(Decimal(mpmath.nstr(v, DIGITS + 15, min_fixed=1, max_fixed=0)), f".{DIGITS - 1}e")


def fmt_scale(v: mpmath.mpf) -> str:
    return "0" if v == 0 else format(Decimal(mpmath.nstr(v, 20, min_fixed=1, max_fixed=0)), ".2e")


def build() -> str:
    tables = {d: recurrence_table(d, 4) for d in (1, 2, 3)}
    lines = [
        "{",
        '  "generated_by": "sympy_ref/export_kernel_values.py (do not edit; rerun it)",',
        '  "convention": "values[i] = (D^r K)(y; h = 1), sigma included, r = multi_indices[i] (docs/method.md §6 order); '
        'y are exact binary64 numbers; limits at y = 0; scales[i] = S(y) of the tolerance |rust - exact| <= C eps S(y)",',
        f'  "digits": {DIGITS},',
        '  "kernels": [',
    ]
    kernel_blocks = []
    for name, k in KERNELS.items():
        dims = []
        for d in (1, 2, 3):
            idx = multi_indices(d, k.max_order)
            pts = []
            for y in sample_points(d, Fraction(int(k.R.p), int(k.R.q))):
                vals = [fmt(exact_value(name, d, r, y)) for r in idx]
                scs = [fmt_scale(scale(name, d, r, y, tables[d])) for r in idx]
                q = mpmath.sqrt(mp(sum(v * v for v in y)))
                # Strings, parsed exactly by Rust's str::parse (a JSON number may be rounded).
                yj = ", ".join(f'"{float(v)!r}"' for v in y)
                assert all(Fraction(float(v)) == v for v in y), "sample not exact in binary64"
                pts.append(
                    f'          {{"y": [{yj}], "q": "{fmt(q)}", "values": {json.dumps(vals)}, "scales": {json.dumps(scs)}}}'
                )
            dims.append(
                f'      {{"d": {d}, "sigma": "{fmt(sigma_mp(name, d))}", "multi_indices": {json.dumps([list(r) for r in idx])},\n'
                '        "points": [\n' + ",\n".join(pts) + "\n        ]}"
            )
        sm = "null" if k.smoothness is None else str(k.smoothness)
        assert Fraction(float(k.R)) == k.R, "support radius not exact in binary64"
        rad = str(k.R) if k.R.q == 1 else repr(float(k.R))  # a JSON number: 3, 6.5
        kernel_blocks.append(
            f'    {{"name": "{name}", "support_radius": {rad}, "smoothness": {sm}, "max_order": {k.max_order}, "dims": [\n'
            + ",\n".join(dims)
            + "\n    ]}"
        )
    lines.append(",\n".join(kernel_blocks))
    lines += ["  ]", "}", ""]
    text = "\n".join(lines)
    json.loads(text)  # well-formed
    return text


def main() -> int:
    ap = argparse.ArgumentParser(description="Write the exact kernel values for tests/sympy_values.rs.")
    ap.add_argument("--out", default=DEFAULT_OUT, help=f"output path (default {os.path.relpath(DEFAULT_OUT)})")
    args = ap.parse_args()
    text = build()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        f.write(text)
    data = json.loads(text)
    n = sum(len(p["values"]) for k in data["kernels"] for dd in k["dims"] for p in dd["points"])
    npts = sorted({len(dd["points"]) for k in data["kernels"] for dd in k["dims"]})
    print(f"export_kernel_values: wrote {args.out}: {len(data['kernels'])} kernels x 3 dimensions, "
          f"{n} values at {' or '.join(map(str, npts))} points per dimension ({len(text) // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())


# --------------------------------------------------------------------------------------------
# Independent spot check (run_all.py): a sample of the written values recomputed by plain
# substitution into sympy.diff of the explicit piece w(sqrt(y·y)) (no term bookkeeping, no
# A + B sqrt(s) splitting), and at y = 0 by sympy.limit along a ray.
# --------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def _direct_expr(name: str, d: int, r: tuple, piece_index: int):
    from common import coords, sq_norm

    piece = KERNELS[name].pieces[piece_index]
    e = sigma(name, d) * piece.expr.subs(Q, sp.sqrt(sq_norm(d)))
    for v, n in zip(coords(d), r):
        e = sp.diff(e, v, n)
    return e


def spot_check(text: str, stride: int = 5) -> tuple[int, list[str]]:
    from common import coords

    data = json.loads(text)
    failures, n = [], 0
    for k in data["kernels"]:
        name = k["name"]
        kd = KERNELS[name]
        for dd in k["dims"]:
            d = dd["d"]
            idx = [tuple(r) for r in dd["multi_indices"]]
            for pi, p in enumerate(dd["points"]):
                y = tuple(Fraction(float(v)) for v in p["y"])  # the binary64 value
                s = sum(v * v for v in y)
                piece = kd.piece_at(s)
                for ri in range(pi % stride, len(idx), stride):
                    r = idx[ri]
                    stored = mpmath.mpf(p["values"][ri])
                    if piece is None:
                        direct = mpmath.mpf(0)
                    else:
                        e = _direct_expr(name, d, r, kd.pieces.index(piece))
                        if s == 0:
                            t = sp.Symbol("t", positive=True)
                            ray = dict(zip(coords(d), [t, 2 * t, 3 * t][:d]))
                            direct = mpmath.mpf(str(sp.N(sp.limit(e.subs(ray), t, 0, "+"), 40)))
                        else:
                            point = {v: sp.Rational(c.numerator, c.denominator) for v, c in zip(coords(d), y)}
                            direct = mpmath.mpf(str(sp.N(e.subs(point), 40)))
                    n += 1
                    # Stored values carry 25 significant digits.
                    if abs(stored - direct) > mpmath.mpf(10) ** (1 - DIGITS) * abs(direct) + mpmath.mpf(10) ** -35:
                        failures.append(f"{name} d={d} r={r} y={p['y']}: stored {p['values'][ri]}, direct {mpmath.nstr(direct, 30)}")
    return n, failures
