#!/usr/bin/env python3
"""Prints the medians criterion measured for `cargo bench -p ksph --bench assembly` as a Markdown table,
with the reference/generated ratio of each (d, k) pair (both measured in the same run)."""
import json
import pathlib
import platform
import re
import sys

root = pathlib.Path(__file__).resolve().parent.parent / "target" / "criterion" / "assemble+solve"
if not root.is_dir():
    sys.exit(f"no criterion results under {root}: run `cargo bench -p ksph --bench assembly` first")

medians = {}
for est in root.glob("*/*/new/estimates.json"):
    backend, pair = est.parts[-4], est.parts[-3]
    medians[(pair, backend)] = json.loads(est.read_text())["median"]["point_estimate"]

def key(pair):
    d, k, n = map(int, re.match(r"d(\d)k(\d)_n(\d+)", pair).groups())
    return (d, k)

cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), platform.processor())
print(f"Machine: {cpu}, {platform.machine()}; medians of criterion samples, one thread.\n")
print("| (d, k) | M | neighbours | generated µs | reference µs | reference / generated |")
print("|---|---|---|---|---|---|")
for pair in sorted({p for p, _ in medians}, key=key):
    d, k = key(pair)
    n = int(pair.split("_n")[1])
    g, r = medians.get((pair, "generated")), medians.get((pair, "reference"))
    if g is None or r is None:
        continue
    from math import comb
    print(f"| ({d}, {k}) | {comb(d + k, k)} | {n} | {g / 1e3:.3f} | {r / 1e3:.3f} | {r / g:.1f}× |")

# `cargo bench -p ksph --bench pipeline`: the solve comparison and the per-target phases, if they ran.
crit = root.parent
solves = {}
for est in crit.glob("solve/*/*/new/estimates.json"):
    solves[(est.parts[-3], est.parts[-4])] = json.loads(est.read_text())["median"]["point_estimate"]
if solves:
    print("\n| system | generated LU + solve ns | nalgebra static LU ns | nalgebra dynamic LU ns | static / generated |")
    print("|---|---|---|---|---|")
    for name in sorted({n for n, _ in solves}):
        g, s, d = (solves.get((name, b)) for b in ("generated", "nalgebra-static", "nalgebra-dynamic"))
        fmt = lambda v: "—" if v is None else f"{v:.0f}"
        ratio = f"{s / g:.1f}×" if g and s else "—"
        print(f"| {name} | {fmt(g)} | {fmt(s)} | {fmt(d)} | {ratio} |")
for scene in sorted(crit.glob("scene_n*")):
    n = int(scene.name.removeprefix("scene_n"))
    print(f"\n| phase ({n} targets, 2-D Halton, order 2, Gaussian h = 1.3 Δx) | µs per target |")
    print("|---|---|")
    for est in sorted(scene.glob("**/new/estimates.json")):
        phase = "/".join(est.relative_to(scene).parts[:-2])
        print(f"| {phase} | {json.loads(est.read_text())['median']['point_estimate'] / 1e3 / n:.3f} |")
