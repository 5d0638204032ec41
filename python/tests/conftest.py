"""Shared helpers of the Python tests: the Halton layout (bit-identical to ksph::scene's),
the `ksph` command-line binary the agreement tests compare with, and CSV files written in
shortest round-trip form (so that the CLI reads the very same float64 values)."""

from __future__ import annotations

import csv
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "python" / "examples"
sys.path.insert(0, str(EXAMPLES))

EPS = float(np.finfo(np.float64).eps)


def halton(n: int, dim: int) -> np.ndarray:
    """Points 1..=n of the Halton sequence in bases 2, 3, 5, with the floating-point operations of
    `radical_inverse` in src/audit/scene.rs (benches/peers/compadre.py checks the same code against
    the points ksph writes)."""
    pts = np.empty((n, dim))
    for axis, base in enumerate((2, 3, 5)[:dim]):
        i = np.arange(1, n + 1, dtype=np.uint64)
        inv = 1.0 / base
        f, r = inv, np.zeros(n)
        while i.any():
            r += f * (i % np.uint64(base)).astype(np.float64)
            i //= np.uint64(base)
            f *= inv
        pts[:, axis] = r
    return pts


def ksph_binary() -> pathlib.Path:
    """`$KSPH_BIN`, else target/release/ksph, else target/debug/ksph (`cargo build -p ksph-cli`)."""
    if "KSPH_BIN" in os.environ:
        path = pathlib.Path(os.environ["KSPH_BIN"])
        if not path.is_file():
            pytest.fail(f"KSPH_BIN={path} does not exist")
        return path
    for profile in ("release", "debug"):
        path = REPO / "target" / profile / "ksph"
        if path.is_file():
            return path
    pytest.fail("no ksph binary: run `cargo build -p ksph-cli` (or set KSPH_BIN)")


def write_csv(path: pathlib.Path, columns: dict[str, np.ndarray]) -> None:
    """A CSV of float columns, each number as `repr` writes it: the shortest text that parses back
    to the same float64."""
    names = list(columns)
    rows = zip(*(np.asarray(columns[n], dtype=np.float64).tolist() for n in names))
    with open(path, "w", newline="") as fh:
        fh.write(",".join(names) + "\n")
        for row in rows:
            fh.write(",".join(repr(v) for v in row) + "\n")


def read_cli_csv(path: pathlib.Path) -> dict[str, np.ndarray]:
    """`ksph approx` output: float columns (an empty cell is NaN) and `status` as strings."""
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = list(reader)
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        cells = [r[j] for r in rows]
        if name == "status":
            out[name] = np.array(cells)
        else:
            out[name] = np.array([float(c) if c else np.nan for c in cells])
    return out


def run_cli(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([str(ksph_binary()), *args], check=True, capture_output=True, text=True)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit, NaN where the other is NaN (any NaN: the CLI's empty cell)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return False
    nan = np.isnan(a)
    return bool(np.array_equal(nan, np.isnan(b)) and np.array_equal(a[~nan].view(np.uint64), b[~nan].view(np.uint64)))
