"""The SPH codes' conventions (issue 23), from the library's `ksph::conventions`, which the
command line's snapshot readers use too: volumes m/ρ and smoothing lengths stored as SWIFT (twice
the kernel's σ), GADGET (the support radius) or PySPH (ksph's h) store them give bit for bit what
`ksph approx` gives on the same numbers written as a SWIFT or GADGET snapshot (HDF5 through
h5py); bad masses, densities and smoothing lengths name the argument and the first bad row."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ksph
from conftest import halton, read_cli_csv, run_cli, same_bits

h5py = pytest.importorskip("h5py")

N = 900
X = halton(N, 2)
DX = 1 / math.sqrt(N)
M = np.full(N, DX * DX) * (1 + 0.1 * np.cos(9 * X[:, 1]))
RHO = 1 + 0.3 * np.sin(5 * X[:, 0])
T = np.sin(4 * X[:, 0]) * np.cos(3 * X[:, 1]) + X[:, 0] ** 2
TARGETS = X


def write_swift(path, h):
    with h5py.File(path, "w") as f:
        hd = f.create_group("Header")
        hd.attrs["Code"] = "SWIFT"
        hd.attrs["Dimension"] = np.array([2.0])
        hd.attrs["BoxSize"] = np.array([1.0, 1.0, 1.0])
        f.create_group("Parameters").attrs["InitialConditions:periodic"] = np.array([0])
        g = f.create_group("PartType0")
        g["Coordinates"] = np.column_stack([X, np.zeros(N)])
        g["Masses"], g["Densities"], g["SmoothingLengths"], g["Temperatures"] = M, RHO, h, T


def write_gadget(path, h):
    with h5py.File(path, "w") as f:
        f.create_group("Header").attrs["BoxSize"] = 1.0
        g = f.create_group("PartType0")
        g["Coordinates"] = np.column_stack([X, np.zeros(N)])
        g["Masses"], g["Density"], g["SmoothingLength"], g["Temperatures"] = M, RHO, h, T


@pytest.mark.parametrize(
    "code, kernel, stored",
    [
        # Stored values that give ksph's h ≈ 1.3-1.6 Δx: SWIFT's 2σ = R h / kernel_gamma (SWIFT's
        # src/kernel_hydro.h, 2-D), GADGET's support radius R h.
        ("swift", "wendland-c4", 1.6 * DX * 2 / 2.17124059337),
        ("swift", "quintic-spline", 1.3 * DX * 3 / 2.15812982914),
        ("gadget", "wendland-c4", 1.6 * DX * 2),
        ("gadget", "cubic-spline", 1.3 * DX * 2),
    ],
)
def test_a_code_convention_equals_the_command_line_on_its_snapshot(code, kernel, stored, tmp_path):
    h = stored * (1 + 0.1 * np.sin(7 * X[:, 0]))
    path = tmp_path / f"snap_{code}.hdf5"
    (write_swift if code == "swift" else write_gadget)(path, h)
    out = tmp_path / "O.csv"
    run_cli(["approx", "--particles", str(path), "--fields", "Temperatures", "--kernel", kernel, "--order", "2",
             "--out", str(out), "--no-periodic"])
    cli = read_cli_csv(out)
    r = ksph.Approximator(X, masses=M, densities=RHO, smoothing_lengths=h, convention=code, kernel=kernel,
                          order=2).evaluate({"Temperatures": T})
    assert list(cli["status"]) == list(r.status_names)
    assert r.ok.sum() > 0.9 * N
    assert same_bits(cli["rcond"], r.rcond)
    for d in r.derivatives:
        col = "Temperatures" if d == "value" else f"Temperatures_{d}"
        assert same_bits(cli[col], r["Temperatures"][d]), col
    # The conversion is the library's: ksph's h = factor × stored, the factor the SWIFT and
    # GADGET definitions give (SWIFT: R/(2√μ₂) = kernel_gamma; GADGET: 1/R).
    factor = ksph.h_factor(code, kernel, 2)
    expected = {"swift": {"wendland-c4": 2.17124059337 / 2, "quintic-spline": 2.15812982914 / 3},
                "gadget": {"wendland-c4": 1 / 2, "cubic-spline": 1 / 2}}[code][kernel]
    # The exact values are given to 12 digits: half a unit of the 12th.
    assert abs(factor / expected - 1) < 5e-12 * 3
    # And the per-particle h the evaluation used is factor × stored: the same bits as giving it.
    mine = ksph.Approximator(X, M / RHO, smoothing_lengths=h * factor, kernel=kernel, order=2).evaluate(T)
    assert same_bits(mine.value, r["Temperatures"].value)


def test_pysph_and_ksph_conventions_are_ksph_h():
    base = ksph.Approximator(X, M / RHO, smoothing_lengths=np.full(N, 1.5 * DX), kernel="quintic-spline")
    for code in ("pysph", "ksph", "PySPH"):
        a = ksph.Approximator(X, masses=M, densities=RHO, smoothing_lengths=np.full(N, 1.5 * DX),
                              convention=code, kernel="quintic-spline")
        assert same_bits(a.evaluate(T).gradient, base.evaluate(T).gradient)


@pytest.mark.parametrize("value", [0.0, -1.0, np.nan, np.inf])
def test_bad_masses_densities_and_smoothing_lengths_name_the_argument_and_row(value):
    def bad(a, i):
        a = np.array(a, dtype=float)
        a[i] = value
        return a

    hs = np.full(N, 1.5 * DX)
    with pytest.raises(ValueError, match=r"^masses, row 17: the mass .* is not a finite number > 0"):
        ksph.Approximator(X, masses=bad(M, 17), densities=RHO, h=0.1)
    with pytest.raises(ValueError, match=r"^densities, row 4: the density .* is not a finite number > 0"):
        ksph.Approximator(X, masses=M, densities=bad(RHO, 4), h=0.1)
    with pytest.raises(ValueError, match=r"^smoothing_lengths, row 8: the smoothing length"):
        ksph.Approximator(X, M / RHO, smoothing_lengths=bad(hs, 8), convention="swift", kernel="wendland-c4")


def test_convention_errors():
    with pytest.raises(ValueError, match=r"^masses, densities, row 3: the volume m/ρ"):
        ksph.Approximator(X, masses=np.where(np.arange(N) == 3, 1e-300, M), densities=np.where(np.arange(N) == 3, 1e300, RHO), h=0.1)
    with pytest.raises(ValueError, match=r'^convention: unknown convention "sph"; the known ones are swift, gadget, pysph and ksph'):
        ksph.Approximator(X, smoothing_lengths=np.full(N, 0.1), convention="sph")
    with pytest.raises(ValueError, match=r"^convention: .*none were given"):
        ksph.Approximator(X, h=0.1, convention="swift")
    with pytest.raises(ValueError, match=r"^masses, densities: .*give both"):
        ksph.Approximator(X, masses=M, h=0.1)
    with pytest.raises(ValueError, match=r"^volumes, masses, densities"):
        ksph.Approximator(X, M / RHO, masses=M, densities=RHO, h=0.1)
    assert set(ksph.CONVENTIONS) == {"swift", "gadget", "pysph", "ksph"}
