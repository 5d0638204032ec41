#!/usr/bin/env python3
"""Markdown tables for docs/fast-gauss.md from the CSV files of the fast_gauss study.

    python3 studies/fast_gauss_tables.py docs/data/fast_gauss_2d.csv docs/data/fast_gauss_3d.csv ...

Per (dimension, N): µs per target of a whole evaluation against h/Δx for the direct path
(`gaussian` cut at 3h, `gaussian-uncut` cut at 6.5h) and the transform at each tolerance; then,
per tolerance, the crossover (the smallest measured h/Δx from which the transform is cheaper than
each direct path), the growth of its cost per doubling of h/Δx beyond it, and the ratio of its RMS
errors to the direct uncut path's.
"""
import csv
import sys


def load(paths):
    rows = []
    for p in paths:
        with open(p) as f:
            rows += list(csv.DictReader(f))
    for r in rows:
        r["dim"], r["n"], r["ratio"] = int(r["dim"]), int(r["n"]), float(r["h_over_dx"])
        r["cost"] = float(r["whole_per_target_us"])
    return rows


def cell(v):
    return f"{v:.3g}" if v < 1000 else f"{v:.0f}"


def main():
    rows = load(sys.argv[1:])
    for dim, n in sorted({(r["dim"], r["n"]) for r in rows}):
        rs = [r for r in rows if r["dim"] == dim and r["n"] == n]
        ratios = sorted({r["ratio"] for r in rs})
        tols = sorted({r["tolerance"] for r in rs if r["tolerance"]}, key=float, reverse=True)
        methods = [("direct gaussian", ""), ("direct gaussian-uncut", "")] + [("fast-gauss", t) for t in tols]

        def get(m, t, ra):
            x = [r for r in rs if r["method"] == m and r["tolerance"] == t and r["ratio"] == ra]
            return x[0] if x else None

        print(f"\n**{dim}-D, N = {n}**: µs per target (whole evaluation), by h/Δx\n")
        print("| method | " + " | ".join(f"{ra:g}" for ra in ratios) + " |")
        print("|---|" + "---|" * len(ratios))
        for m, t in methods:
            label = m.replace("direct ", "direct, ") if not t else f"fast-gauss {t}"
            cells = [get(m, t, ra) for ra in ratios]
            print(f"| {label} | " + " | ".join(cell(c["cost"]) if c else "—" for c in cells) + " |")
        print("\n| tolerance | crossover vs gaussian | vs gaussian-uncut | cost × per doubling beyond | RMS error / direct gaussian-uncut (f, ∇f, H), worst over h/Δx | RMS error / direct gaussian |")
        print("|---|---|---|---|---|---|")
        for t in tols:
            def cross(direct):
                for ra in ratios:
                    f, d = get("fast-gauss", t, ra), get(direct, "", ra)
                    if f and d and f["cost"] < d["cost"] and all(
                        get("fast-gauss", t, rb) and get(direct, "", rb) and get("fast-gauss", t, rb)["cost"] < get(direct, "", rb)["cost"]
                        for rb in ratios if rb >= ra):
                        return ra
                return None
            c1, c2 = cross("direct gaussian"), cross("direct gaussian-uncut")
            start = c2 if c2 is not None else None
            growth = "—"
            if start is not None:
                steps = [get("fast-gauss", t, ra)["cost"] for ra in ratios if ra >= start]
                if len(steps) > 1:
                    growth = f"{max(b / a for a, b in zip(steps, steps[1:])):.2f}"
            def worst(direct):
                w = [0.0, 0.0, 0.0]
                for ra in ratios:
                    f, d = get("fast-gauss", t, ra), get(direct, "", ra)
                    if f and d:
                        for i, k in enumerate(["rms_value", "rms_gradient", "rms_hessian"]):
                            w[i] = max(w[i], float(f[k]) / float(d[k]))
                return ", ".join(f"{v:.4f}" for v in w)
            fmt = lambda v: f"from {v:g}" if v is not None else f"none up to {ratios[-1]:g}"
            print(f"| {t} | {fmt(c1)} | {fmt(c2)} | {growth} | {worst('direct gaussian-uncut')} | {worst('direct gaussian')} |")


if __name__ == "__main__":
    main()
