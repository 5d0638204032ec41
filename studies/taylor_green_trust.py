#!/usr/bin/env python3
"""Does `ok` mean right on a real snapshot? PySPH's Taylor–Green vortex (cli/tests/data/, nx = 30)
evaluated by `ksph approx` on a 128² grid of the periodic unit square at order 3 with Wendland C4
(issue 22), under each combination of the trust options; the error of u at every ok target against
the exact solution (cli/tests/data/README.md), relative to max|u|, and the vorticity's likewise.

    python3 studies/taylor_green_trust.py [--ksph target/release/ksph] [--t 0.227273] [--file ...]

Standard library only (the CLI writes CSV). `t` is the file's /solver_data attribute `t`
(0.227273 for taylor_green_nx30.hdf5, cli/tests/data/README.md; cli/tests/taylor_green_trust.rs
reads it from the file). Each line: the extra flags, targets ok / flagged by status, the largest
u and vorticity errors at ok targets, the ok targets whose u error exceeds 10 % of max|u|.
"""

import argparse
import csv
import io
import math
import subprocess
import sys

BASE = ["approx", "--fields", "u,v", "--order", "3", "--kernel", "wendland-c4", "--grid", "128x128",
        "--periodic", "--box", "0,0:1,1", "--vector", "vel=u,v", "--derivs", "value,curl"]

SETTINGS = [
    [],
    ["--lambda"],
    ["--refine", "data"],
    ["--lambda", "--refine", "data"],
    ["--support", "adaptive"],
    ["--lambda", "--support", "adaptive"],
    ["--lambda", "--support", "adaptive", "--refine", "data"],
]


def run(exe, path, extra):
    p = subprocess.run([exe] + BASE + ["--particles", path] + extra, capture_output=True, text=True)
    if p.returncode != 0:
        return None, p.stderr.strip()
    return list(csv.DictReader(io.StringIO(p.stdout))), p.stderr.strip()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ksph", default="target/release/ksph")
    ap.add_argument("--file", default="cli/tests/data/taylor_green_nx30.hdf5")
    ap.add_argument("--t", type=float, default=0.227273)
    ap.add_argument("--extra", action="append", help="one more setting, flags separated by spaces")
    a = ap.parse_args()
    amp = math.exp(-8 * math.pi**2 / 100 * a.t)
    settings = SETTINGS + [e.split() for e in (a.extra or [])]
    print("| flags | ok | not ok (by status) | max u err / max|u| | ok with u err > 10 % | max ω err / max|ω| |")
    print("|---|---|---|---|---|---|")
    for extra in settings:
        rows, err = run(a.ksph, a.file, extra)
        if rows is None:
            print(f"| `{' '.join(extra) or '(defaults)'}` | failed: {err} |")
            continue
        statuses = {}
        worst_u = worst_w = 0.0
        over = 0
        for r in rows:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
            if r["status"] != "ok":
                continue
            x, y = 2 * math.pi * float(r["x"]), 2 * math.pi * float(r["y"])
            u = -amp * math.cos(x) * math.sin(y)
            w = 4 * math.pi * amp * math.cos(x) * math.cos(y)
            eu = abs(float(r["u"]) - u) / amp
            ew = abs(float(r["vel_curl"]) - w) / (4 * math.pi * amp)
            worst_u, worst_w = max(worst_u, eu), max(worst_w, ew)
            over += eu > 0.1
        ok = statuses.pop("ok", 0)
        bad = ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())) or "0"
        print(f"| `{' '.join(extra) or '(defaults)'}` | {ok} | {bad} | {100 * worst_u:.1f} % | {over} | {100 * worst_w:.1f} % |")
        for line in err.splitlines():
            if "warning" in line:
                print(f"  stderr: {line}", file=sys.stderr)


if __name__ == "__main__":
    main()
