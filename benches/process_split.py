#!/usr/bin/env python3
"""Whole `ksph approx` processes, split into read / evaluate / write (KSPH_TIMINGS=1), for one or
more builds of ksph run interleaved on the same file, so that their ratios come from one run.

    cargo run --release -p ksph-studies --example pipeline -- 2 65536 2 1.3 gaussian --points /tmp/P.csv
    RAYON_NUM_THREADS=1 python3 benches/process_split.py /tmp/P.csv target/release/ksph OTHER/ksph

The particles may also be a `.npz` (`x`, `y`[, `z`], `vol`, `f`, e.g. `np.savez` of the CSV's
columns) or, with `--fields f`, an HDF5 file ksph reads (PySPH layout: `/particles/fluid/arrays`
with `x`, `y`, `m`, `rho`, `f`); `--out-ext npz` (or `h5`) writes that format instead of CSV.

Prints a Markdown table of medians (µs per target) and the machine and date, with the median
over the runs of the whole process over its own evaluate phase (the in-memory evaluation of the
same run). The smoothing
length is 1.3 Δx with Δx = N^(-1/d), as in the peer scripts; the order is `--order` (2).
"""
import argparse
import datetime
import os
import platform
import re
import statistics
import subprocess
import tempfile
import time


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def count(points):
    """(particles, dimension) of a CSV, `.npz` or HDF5 (PySPH layout) particle file."""
    with open(points, "rb") as f:
        magic = f.read(8)
    if magic.startswith(b"PK"):
        import numpy
        with numpy.load(points) as z:
            return len(z["x"]), sum(1 for c in ("x", "y", "z") if c in z.files)
    if magic == b"\x89HDF\r\n\x1a\n":
        import h5py
        with h5py.File(points) as f:
            (group,) = f["particles"].values()
            a = group["arrays"]
            return len(a["x"]), sum(1 for c in ("x", "y", "z") if c in a)
    with open(points) as f:
        header = f.readline().strip().split(",")
        n = sum(1 for line in f if line.strip())
    return n, sum(1 for c in header if c in ("x", "y", "z"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("points", help="particle CSV (x, y[, z], vol, f)")
    ap.add_argument("binaries", nargs="+", help="ksph executables to compare")
    ap.add_argument("--order", type=int, default=2)
    ap.add_argument("--reps", type=int, default=9)
    ap.add_argument("--out-ext", default="csv", help="the output's extension: csv, npz, h5, …")
    ap.add_argument("--fields", help="--fields for ksph (needed for HDF5 input)")
    args = ap.parse_args()

    n, dim = count(args.points)
    h = 1.3 * n ** (-1.0 / dim)
    split = re.compile(r"read ([0-9.]+) s, evaluate ([0-9.]+) s, write ([0-9.]+) s")
    runs = {b: [] for b in args.binaries}
    env = dict(os.environ, KSPH_TIMINGS="1")
    with tempfile.TemporaryDirectory(prefix="ksph-split-") as tmp:
        out = os.path.join(tmp, "O." + args.out_ext)
        for _ in range(args.reps):
            for b in args.binaries:
                cmd = [b, "approx", "--particles", args.points, "--order", str(args.order),
                       "--kernel", "gaussian", "--h", repr(h), "--out", out]
                if args.fields:
                    cmd += ["--fields", args.fields]
                t0 = time.perf_counter()
                p = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
                wall = time.perf_counter() - t0
                m = split.search(p.stderr)
                runs[b].append((wall, *(float(x) for x in m.groups())))
    us = lambda s: s / n * 1e6
    threads = os.environ.get("RAYON_NUM_THREADS", "all")
    print(f"{cpu_name()}, {os.cpu_count()} cores; {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; "
          f"{n} particles, d = {dim}, k = {args.order}; RAYON_NUM_THREADS={threads}; medians of {args.reps}, "
          f"interleaved; {os.path.basename(args.points)} to .{args.out_ext}\n")
    print("| build | whole process | read | evaluate | write | process / evaluate | process / first |")
    print("|---|---|---|---|---|---|---|")
    first = None
    for b, r in runs.items():
        med = [statistics.median(x[i] for x in r) for i in range(4)]
        # Each run's whole process over its own evaluate phase, then the median.
        ratio = statistics.median(x[0] / x[2] for x in r)
        first = first or med[0]
        print(f"| {b} | {us(med[0]):.2f} | {us(med[1]):.2f} | {us(med[2]):.2f} | {us(med[3]):.2f} | "
              f"{ratio:.3f} | {med[0] / first:.2f} |")


if __name__ == "__main__":
    main()
