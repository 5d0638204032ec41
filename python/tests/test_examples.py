"""The two end-to-end examples (python/examples/): a derivative map plotted with matplotlib, and a
Poisson problem solved with the CSR Laplacian. Their errors must fall at the expected orders.

Error model: at fixed h/Δx the error of D^α f is C Δx^p (1 + O(Δx)) with p = k + 1 − |α|
(docs/method.md §3, "Accuracy"), so log2 of the ratio of errors at Δx and Δx/2 tends to p. A
measured order decides between the integers on either side of it: the test asks that it round
to p, which tells order p from p ± 1 (the failure it exists to catch)."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import derivative_map  # noqa: E402  (python/examples, on the path through conftest)
import poisson  # noqa: E402


def orders(values):
    return [math.log2(a / b) for a, b in zip(values, values[1:])]


@pytest.fixture(scope="module")
def poisson_k3():
    return poisson.study(3, sides=(16, 32, 64))


def test_poisson_solution_error_falls_at_the_order_of_the_laplacian(poisson_k3):
    """k = 3: the Laplacian's truncation error is O(Δx^{k−1}) = O(Δx²) everywhere, boundary band
    included (an even power: its terms do not cancel on average), and the solution error of a
    stable scheme follows the truncation error."""
    rms = [r["error_rms"] for r in poisson_k3]
    mx = [r["error_max"] for r in poisson_k3]
    assert [round(p) for p in orders(rms)] == [2, 2], orders(rms)
    assert [round(p) for p in orders(mx)] == [2, 2], orders(mx)
    assert rms[-1] < 1e-3


def test_the_laplacian_truncation_order_is_k_minus_one(poisson_k3):
    """The operator itself, L u − Δu at the interior particles (max norm): order k − 1 for k = 2
    and k = 3, so the test tells the orders apart (the solution error of k = 2 converges at 2
    too, its odd truncation terms averaging out in the solve: see docs/python.md)."""
    k3 = orders([r["truncation_max"] for r in poisson_k3])
    k2 = orders([r["truncation_max"] for r in poisson.study(2, sides=(16, 32, 64))])
    assert [round(p) for p in k3] == [2, 2], k3
    assert [round(p) for p in k2] == [1, 1], k2


def test_poisson_figure(poisson_k3, tmp_path):
    path = tmp_path / "poisson.png"
    poisson.figure({3: poisson_k3}, str(path))
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


@pytest.mark.parametrize("k", [2, 3])
def test_derivative_map_gradient_error_falls_at_order_k(k):
    """∇f at order k: p = k + 1 − 1 = k, over the ok targets inside the square."""
    maps = [derivative_map.compute(n, grid=60, order=k) for n in (1024, 4096, 16384)]
    errors = [m["error_gradient"] for m in maps]
    assert [round(p) for p in orders(errors)] == [k, k], orders(errors)
    for m in maps:
        assert m["inside_ok"] == m["inside"], "every target inside the square is ok"


def test_derivative_map_figure_and_failed_targets(tmp_path):
    m = derivative_map.compute(4096, grid=80, order=2)
    r = m["result"]
    outside = ~np.all((m["targets"] >= 0) & (m["targets"] <= 1), axis=1)
    assert (~r.ok).any() and not (~r.ok & ~outside).any(), "only targets outside the square fail"
    assert np.isnan(r.gradient[~r.ok]).all() and np.isnan(r.laplacian[~r.ok]).all()
    path = tmp_path / "map.png"
    derivative_map.figure(m, str(path))
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_taylor_green_vorticity_equals_the_command_line_and_the_documented_figure(tmp_path):
    """The real-data example (issue 23): PySPH's Taylor–Green file read with h5py, the curl in the
    periodic unit square. Its vorticity and divergence are bit for bit `ksph approx --vector
    vel=u,v` on the same file (which reads m/ρ and PySPH's h through the same library code), the
    figure docs/python.md states is the one it measures, and it draws its map."""
    import re

    import taylor_green
    from conftest import REPO, read_cli_csv, run_cli, same_bits

    m = taylor_green.compute(30)
    assert m["ok"] == m["n"] == 900, "a periodic box gives every target a whole neighbourhood"
    out = tmp_path / "tg.csv"
    run_cli(["approx", "--particles", str(taylor_green.path_of(30)), "--fields", "u,v", "--vector", "vel=u,v",
             "--derivs", "divergence,curl", "--periodic", "--box", "0,0:1,1", "--order", "2",
             "--kernel", "quintic-spline", "--out", str(out)])
    cli = read_cli_csv(out)
    vel = m["result"].vector("vel")
    assert same_bits(cli["vel_curl"], vel.curl) and same_bits(cli["vel_divergence"], vel.divergence)
    doc = (REPO / "docs" / "python.md").read_text()
    stated = re.search(r"vorticity error RMS ([0-9.e+-]+), max ([0-9.e+-]+)", doc)
    assert stated, "docs/python.md states the Taylor–Green figure"
    assert stated.groups() == (f"{m['omega_rms']:.2e}", f"{m['omega_max']:.2e}")
    path = tmp_path / "tg.png"
    taylor_green.figure(m, str(path))
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
