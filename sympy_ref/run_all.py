"""Run every SymPy reference check; exit non-zero if any fails (for CI).

1. check_moments.py                     kernels, ∫K = 1, continuum moment identities
2. check_derivative_tables.py --mutation-test
                                        generator tables vs sympy.diff, and corrupted copies fail
3. the same script on a corrupted copy of an export written to disk must exit non-zero
4. data/kernel_values.json is exactly what export_kernel_values.py writes now (not stale)
5. a sample of those values recomputed by direct substitution / sympy.limit (independent route)

Usage: python3 sympy_ref/run_all.py   (from anywhere; needs cargo for the generator export)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
PY = sys.executable


def run(label: str, args: list[str], expect_success: bool = True) -> bool:
    t = time.time()
    print(f"\n### {label}: {' '.join(os.path.basename(a) if a.endswith('.py') else a for a in args)}", flush=True)
    proc = subprocess.run([PY, *args], cwd=HERE)
    ok = (proc.returncode == 0) == expect_success
    what = "exit 0" if proc.returncode == 0 else f"exit {proc.returncode}"
    print(f"### {label}: {what} ({'as expected' if ok else 'UNEXPECTED'}), {time.time() - t:.1f} s", flush=True)
    return ok


def corrupted_export_fails() -> bool:
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "tables.json")
        subprocess.run(["cargo", "run", "-q", "-p", "ksph-codegen", "--", "--export-json", path], cwd=REPO, check=True)
        with open(path) as f:
            data = json.load(f)
        # One coefficient of the d = 3, k = 3 table for r = xxy, off by one.
        pair = next(p for p in data["pairs"] if p["d"] == 3 and p["k"] == 3)
        entry = next(e for e in pair["derivatives"] if e["name"] == "xxy")
        entry["terms"][-1]["monomials"][0]["coefficient"] += 1
        bad = os.path.join(tmp, "corrupted.json")
        with open(bad, "w") as f:
            json.dump(data, f)
        print(f"(corrupted: d=3 k=3 r=xxy, m={entry['terms'][-1]['m']}, first coefficient + 1)")
        return run("corrupted export must be rejected", ["check_derivative_tables.py", "--json", bad], expect_success=False)


def data_is_fresh() -> bool:
    t = time.time()
    print("\n### data/kernel_values.json is up to date", flush=True)
    sys.path.insert(0, HERE)
    import export_kernel_values as ex

    text = ex.build()
    try:
        with open(ex.DEFAULT_OUT) as f:
            committed = f.read()
    except FileNotFoundError:
        committed = None
    ok = committed == text
    if ok:
        print(f"data/kernel_values.json matches a fresh export ({len(text)} bytes)")
    else:
        print("STALE: data/kernel_values.json differs from what export_kernel_values.py writes now;"
              " run `python3 sympy_ref/export_kernel_values.py` and commit the result")
    n, failures = ex.spot_check(text)
    for f in failures[:10]:
        print(f"FAIL spot check: {f}")
    print(f"spot check: {n} values recomputed by direct substitution into sympy.diff (limits at y = 0),"
          f" {len(failures)} differ beyond the 25 stored digits")
    ok = ok and not failures
    print(f"### data check: {'ok' if ok else 'FAILED'}, {time.time() - t:.1f} s", flush=True)
    return ok


def main() -> int:
    t0 = time.time()
    results = {
        "check_moments": run("moments", ["check_moments.py"]),
        "check_derivative_tables": run("derivative tables", ["check_derivative_tables.py", "--mutation-test"]),
        "corrupted export rejected": corrupted_export_fails(),
        "kernel_values.json fresh and right": data_is_fresh(),
    }
    print(f"\n=== run_all ({time.time() - t0:.0f} s):")
    for name, ok in results.items():
        print(f"  {'ok  ' if ok else 'FAIL'} {name}")
    return 0 if all(results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
