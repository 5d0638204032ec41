"""Exact check of the code generator's derivative tables P_{r,m} (docs/method.md §7).

The generator claims  D^r w(|y|) = Σ_m P_{r,m}(y) F_m(q),  F_0 = w,  F_{m+1}(q) = F_m'(q)/q.
For every (d, k) pair it exports and every r in it, this script checks that claim for a
*generic* (undefined) function w, exactly:

* left side:  sympy.diff of w(sqrt(y·y)) (chain rule, no recurrence), written as
  Σ_j w^{(j)}(q) · c_j(y, q);
* right side: the exported integer polynomials times F_m, with F_m expanded by SymPy from its
  definition into Σ_j w^{(j)}(q) · f_{m,j} q^{e};
* both are reduced to the unique normal form modulo q² = y·y (rewrite x² → q² − y² − z² until
  every monomial has x-degree <= 1: division by a monic polynomial in x, so the remainder is
  unique) and compared coefficient by coefficient. The difference is zero iff the identity holds
  for every w, so any wrong, missing or extra coefficient, exponent or m fails.

It also checks the export's structure (multi-index order and names of docs/method.md §6, one entry
per |r| <= k, m <= |r|, integer non-zero coefficients) and, with the same machinery, the
recurrence-built tables this folder uses itself (export_kernel_values.py).

    python3 check_derivative_tables.py                 # runs the generator (default pairs and
                                                       # --max-order 6) into temporary files
    python3 check_derivative_tables.py --json FILE     # checks an existing export
    python3 check_derivative_tables.py --mutation-test # also proves that corrupted copies fail
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
import os
import subprocess
import sys
import tempfile
import time
from fractions import Fraction

import sympy as sp

from common import Q, Report, coords, letters, multi_indices, recurrence_table, sq_norm, to_fraction

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MAX_J = 16
W = sp.symbols(f"W0:{MAX_J}")  # W[j] stands for w^{(j)}(q)
w = sp.Function("w")

# A term key: (j, gamma, k) for  w^{(j)}(q) · y^gamma · q^k.


def normal_form(terms: dict, d: int) -> dict:
    """Reduce ``{(j, gamma, k): c}`` modulo ``x² = q² − y² − z²`` (x the first coordinate) to
    the unique representative whose monomials have x-degree <= 1."""
    out: dict = {}
    stack = list(terms.items())
    while stack:
        (j, gamma, k), c = stack.pop()
        if c == 0:
            continue
        if gamma[0] < 0:
            # Only in d = 1, where SymPy may turn x·(x²)^(−1/2) into x^(−1)·...: x^(−2) = q^(−2).
            assert d == 1, f"negative exponent {gamma} in d = {d}"
            stack.append(((j, (gamma[0] + 2,), k - 2), c))
            continue
        if gamma[0] >= 2:
            rest = list(gamma)
            rest[0] -= 2
            stack.append(((j, tuple(rest), k + 2), c))  # x^(a−2) · q²
            for i in range(1, d):  # − x^(a−2) · y_i²
                g = list(rest)
                g[i] += 2
                stack.append(((j, tuple(g), k), -c))
            continue
        key = (j, gamma, k)
        out[key] = out.get(key, Fraction(0)) + c
    return {key: c for key, c in out.items() if c != 0}


def _to_terms(expr, d: int) -> dict:
    """``Σ W_j · (rational in y and q)`` → ``{(j, gamma, k): c}``."""
    expr = sp.expand(expr)
    out: dict = {}
    for mono, c in expr.as_coefficients_dict().items():
        powers = mono.as_powers_dict()
        js = [j for j in range(MAX_J) if W[j] in powers]
        assert len(js) == 1 and powers[W[js[0]]] == 1, f"not linear in w: {mono}"
        extra = set(powers) - set(coords(d)) - {Q, W[js[0]]}
        assert not extra, f"unexpected factor {extra}"
        gamma = tuple(int(powers.get(v, 0)) for v in coords(d))
        key = (js[0], gamma, int(powers.get(Q, 0)))
        out[key] = out.get(key, Fraction(0)) + to_fraction(c)
    return out


@functools.lru_cache(maxsize=None)
def _lhs_expr(d: int, r: tuple):
    """``D^r w(sqrt(y·y))`` by sympy.diff, from its parent index (x first, then y, then z)."""
    if sum(r) == 0:
        return w(sp.sqrt(sq_norm(d)))
    i = max(a for a, e in enumerate(r) if e > 0)
    parent = list(r)
    parent[i] -= 1
    return sp.diff(_lhs_expr(d, tuple(parent)), coords(d)[i])


@functools.lru_cache(maxsize=None)
def lhs(d: int, r: tuple) -> dict:
    """Normal form of ``D^r w(|y|)`` computed by sympy.diff."""
    s = sq_norm(d)
    root = sp.sqrt(s)

    def subs_to_w(a):
        assert a.point == (root,), f"derivative not at |y|: {a}"
        (var, n), = a.expr.variable_count
        return W[n]

    e = _lhs_expr(d, r)
    e = e.replace(lambda a: isinstance(a, sp.Subs), subs_to_w)
    e = e.replace(lambda a: a == w(root), lambda a: W[0])
    e = e.replace(lambda a: a.is_Pow and a.base == s and not (a.exp.is_Integer and a.exp >= 0), lambda a: Q ** (2 * a.exp))
    return normal_form(_to_terms(e, d), d)


@functools.lru_cache(maxsize=None)
def radial_f(m: int) -> dict:
    """``F_m`` from its definition (F_0 = w, F_{m+1} = F_m'/q) as ``{(j, k): c}``:
    ``F_m = Σ c · w^{(j)}(q) q^k``."""
    f = w(Q)
    for _ in range(m):
        f = sp.expand(sp.diff(f, Q) / Q)
    f = f.replace(lambda a: isinstance(a, sp.Derivative), lambda a: W[a.derivative_count])
    f = f.subs(w(Q), W[0])
    out = {}
    for (j, _, k), c in _to_terms(f, 1).items():
        out[(j, k)] = c
    return out


def rhs(d: int, table_terms: list[tuple[int, tuple, int]]) -> dict:
    """Normal form of ``Σ_m P_{r,m}(y) F_m`` from ``[(m, exponent, coefficient), …]``."""
    out: dict = {}
    for m, beta, c in table_terms:
        for (j, k), f in radial_f(m).items():
            key = (j, beta, k)
            out[key] = out.get(key, Fraction(0)) + c * f
    return normal_form(out, d)


def describe(diff: dict, limit: int = 4) -> str:
    items = sorted(diff.items())[:limit]
    return ", ".join(f"{c}·w^({j})·y^{g}·q^{k}" for (j, g, k), c in items)


def check_export(rep: Report, data: dict, label: str) -> int:
    """Checks one exported document; returns the number of (pair, r) entries checked."""
    rep.check(isinstance(data.get("generator"), str) and data["generator"].startswith("ksph-codegen"),
              f"{label}: generator field {data.get('generator')!r}")
    rep.check("F_{m+1}(q) = F_m'(q)/q" in data.get("convention", ""), f"{label}: convention field")
    entries = 0
    seen: dict = {}  # (d, canonical entry) -> result, so repeated identical entries are cheap
    for pair in data["pairs"]:
        d, k = pair["d"], pair["k"]
        want = [list(a) for a in multi_indices(d, k)]
        rep.check(pair["multi_indices"] == want, f"{label} d={d} k={k}: multi_indices not in docs/method.md §6 order")
        rs = [e["r"] for e in pair["derivatives"]]
        rep.check(rs == want, f"{label} d={d} k={k}: derivatives not one per |r| <= k in docs/method.md §6 order")
        for e in pair["derivatives"]:
            r = tuple(e["r"])
            where = f"{label} d={d} k={k} r={e['r']} ({e.get('name')!r})"
            ok = rep.check(len(r) == d and e["name"] == letters(r), f"{where}: name/length")
            terms = []
            ms = [t["m"] for t in e["terms"]]
            ok &= rep.check(len(set(ms)) == len(ms) and all(0 <= m <= sum(r) for m in ms), f"{where}: m values {ms}")
            for t in e["terms"]:
                exps = [tuple(mo["exponent"]) for mo in t["monomials"]]
                ok &= rep.check(len(exps) == len(set(exps)) and all(len(x) == d for x in exps) and bool(t["monomials"]),
                                f"{where}: monomials of m={t['m']}")
                for mo in t["monomials"]:
                    c = mo["coefficient"]
                    ok &= rep.check(isinstance(c, int) and not isinstance(c, bool) and c != 0,
                                    f"{where}: coefficient {c!r} is not a non-zero integer")
                    terms.append((t["m"], tuple(mo["exponent"]), Fraction(c)))
            if not ok:
                continue
            key = (d, r, tuple(sorted(terms)))
            if key not in seen:
                diff = normal_form({**{kk: -v for kk, v in lhs(d, r).items()}}, d)
                total = dict(diff)
                for kk, v in rhs(d, terms).items():
                    total[kk] = total.get(kk, Fraction(0)) + v
                total = {kk: v for kk, v in total.items() if v != 0}
                seen[key] = total
            total = seen[key]
            rep.check(not total, f"{where}: sum_m P F_m − D^r w = {describe(total)} (≠ 0)")
            entries += 1
    return entries


def export(max_order: int | None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "tables.json")
        cmd = ["cargo", "run", "-q", "-p", "ksph-codegen", "--", "--export-json", path]
        if max_order is not None:
            cmd += ["--max-order", str(max_order)]
        print(f"  running: {' '.join(cmd)}")
        subprocess.run(cmd, cwd=REPO, check=True)
        with open(path) as f:
            return json.load(f)


def mutations(data: dict):
    """Corrupted copies, each of which must fail: (description, document)."""
    def first_with(pred):
        for pi, p in enumerate(data["pairs"]):
            for ei, e in enumerate(p["derivatives"]):
                for ti, t in enumerate(e["terms"]):
                    for mi, mo in enumerate(t["monomials"]):
                        if pred(p, e, t, mo):
                            return pi, ei, ti, mi
        raise LookupError

    out = []
    # Coefficient off by one in a 3-D fourth derivative (or the deepest available).
    deep = max((sum(e["r"]), p["d"]) for p in data["pairs"] for e in p["derivatives"])
    pi, ei, ti, mi = first_with(lambda p, e, t, mo: (sum(e["r"]), p["d"]) == deep and abs(mo["coefficient"]) > 1)
    doc = copy.deepcopy(data)
    doc["pairs"][pi]["derivatives"][ei]["terms"][ti]["monomials"][mi]["coefficient"] += 1
    out.append((f"coefficient +1 in pair {pi} r={data['pairs'][pi]['derivatives'][ei]['r']}", doc))
    # Sign of one coefficient.
    pi, ei, ti, mi = first_with(lambda p, e, t, mo: sum(e["r"]) == 2 and p["d"] == 2)
    doc = copy.deepcopy(data)
    doc["pairs"][pi]["derivatives"][ei]["terms"][ti]["monomials"][mi]["coefficient"] *= -1
    out.append(("sign of a second-derivative coefficient", doc))
    # A dropped monomial.
    pi, ei, ti, mi = first_with(lambda p, e, t, mo: len(t["monomials"]) > 1)
    doc = copy.deepcopy(data)
    del doc["pairs"][pi]["derivatives"][ei]["terms"][ti]["monomials"][mi]
    out.append(("a dropped monomial", doc))
    # A wrong exponent (same degree, so homogeneity alone would not notice).
    pi, ei, ti, mi = first_with(lambda p, e, t, mo: p["d"] >= 2 and mo["exponent"][0] >= 1)
    doc = copy.deepcopy(data)
    ex = doc["pairs"][pi]["derivatives"][ei]["terms"][ti]["monomials"][mi]["exponent"]
    ex[0] -= 1
    ex[1] += 1
    out.append(("an exponent moved from x to y", doc))
    # A term attached to the wrong m.
    pi, ei, ti, mi = first_with(lambda p, e, t, mo: sum(e["r"]) >= 3 and t["m"] < sum(e["r"]))
    doc = copy.deepcopy(data)
    terms = doc["pairs"][pi]["derivatives"][ei]["terms"]
    terms[ti]["m"] += 1
    if len({t["m"] for t in terms}) < len(terms):  # merged into an existing m: keep it valid JSON
        other = next(t for j, t in enumerate(terms) if j != ti and t["m"] == terms[ti]["m"])
        other["monomials"] += terms[ti]["monomials"]
        del terms[ti]
    out.append(("a term moved to m + 1", doc))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", help="check this export instead of running the generator")
    ap.add_argument("--max-order", type=int, default=6, help="order for the second export (default 6)")
    ap.add_argument("--mutation-test", action="store_true", help="also check that corrupted copies fail")
    args = ap.parse_args()
    t0 = time.time()
    rep = Report("check_derivative_tables: generator P_{r,m} vs sympy.diff of a generic w(|y|)")
    if args.json:
        with open(args.json) as f:
            docs = [(args.json, json.load(f))]
    else:
        docs = [("default export", export(None)), (f"--max-order {args.max_order}", export(args.max_order))]
    for label, data in docs:
        n = check_export(rep, data, label)
        pairs = ", ".join(f"d{p['d']}k{p['k']}" for p in data["pairs"])
        print(f"  {label}: {n} tables checked exactly over pairs {pairs}")
    # The tables this folder builds itself, against the same reference.
    own = 0
    for d in (1, 2, 3):
        for r, terms in recurrence_table(d, 6).items():
            total = dict(normal_form({kk: -v for kk, v in lhs(d, r).items()}, d))
            for kk, v in rhs(d, terms).items():
                total[kk] = total.get(kk, Fraction(0)) + v
            total = {kk: v for kk, v in total.items() if v != 0}
            rep.check(not total, f"sympy_ref recurrence d={d} r={r}: {describe(total)}")
            own += 1
    print(f"  sympy_ref's own recurrence tables: {own} checked (d = 1..3, |r| <= 6)")
    if args.mutation_test:
        base = docs[0][1]
        for what, doc in mutations(base):
            sub = Report(f"mutation: {what}", quiet=True)
            check_export(sub, doc, "corrupted")
            caught = bool(sub.failures)
            print(f"  corrupted copy ({what}): {'rejected' if caught else 'NOT REJECTED'}"
                  + (f" — {sub.failures[0]}" if caught else ""))
            rep.check(caught, f"mutation test: {what} was not detected")
    print(f"  ({time.time() - t0:.1f} s)")
    return rep.finish()


if __name__ == "__main__":
    sys.exit(main())
