"""Units kept (issue 23): unyt arrays in (what swiftsimio returns), unyt arrays out with the units of
the field over the positions' length to the derivative's order; lengths given in other units are
converted to the positions' first. The numbers are the same bits as without units, and without
unyt (or for plain arrays) nothing changes."""

from __future__ import annotations

import numpy as np
import pytest

import ksph
from conftest import halton, same_bits

unyt = pytest.importorskip("unyt")

N = 1500
X = halton(N, 2)
V = np.column_stack([np.sin(3 * X[:, 1]), X[:, 0] ** 2 - X[:, 1]])
T = np.vstack([X[::50], [[0.5, 0.5]]])
H = 1.6 / np.sqrt(N)


def test_a_gradient_of_km_per_s_over_mpc_is_km_per_s_per_mpc():
    pos = unyt.unyt_array(X, "Mpc")
    u = unyt.unyt_array(V[:, 0], "km/s")
    a = ksph.Approximator(pos, kernel="wendland-c4", order=2, h=unyt.unyt_quantity(H, "Mpc"))
    r = a.evaluate({"u": u}, targets=unyt.unyt_array(T, "Mpc"))
    assert r["u"].value.units == unyt.Unit("km/s")
    assert r["u"].gradient.units == unyt.Unit("km/s/Mpc")
    assert r["u"].hessian.units == r["u"].laplacian.units == r["u"]["xy"].units == unyt.Unit("km/s/Mpc**2")
    assert r.scale.units == unyt.Unit("Mpc")
    plain = ksph.Approximator(X, kernel="wendland-c4", order=2, h=H).evaluate({"u": V[:, 0]}, targets=T)
    assert same_bits(np.asarray(r["u"].gradient), plain["u"].gradient)
    assert type(plain["u"].gradient) is np.ndarray and type(plain.scale) is np.ndarray
    # A gradient in 1/s once converted: km/s/Mpc is 1/(3.0857e19 s).
    g = r["u"].gradient.to("1/s")
    assert np.allclose(np.asarray(g), plain["u"].gradient * 1e3 / 3.0856775814913673e22, rtol=1e-12, equal_nan=True)


def test_lengths_in_other_units_are_converted_to_the_positions_units():
    pos = unyt.unyt_array(X, "Mpc")
    h_kpc = unyt.unyt_quantity(H * 1000, "kpc")
    targets_kpc = unyt.unyt_array(T * 1000, "kpc")
    r = ksph.Approximator(pos, kernel="wendland-c4", order=2, h=h_kpc).evaluate(V[:, 0], targets=targets_kpc)
    h = float(h_kpc.to("Mpc"))
    t = np.asarray(targets_kpc.to("Mpc"))
    plain = ksph.Approximator(X, kernel="wendland-c4", order=2, h=h).evaluate(V[:, 0], targets=t)
    assert same_bits(np.asarray(r.gradient), plain.gradient)
    assert r.gradient.units == unyt.Unit("1/Mpc")  # a dimensionless field
    with pytest.raises(ValueError, match=r"^h: its units s cannot be converted"):
        ksph.Approximator(pos, h=unyt.unyt_quantity(1.0, "s"))


def test_vector_operators_and_masses_keep_units():
    pos = unyt.unyt_array(X, "Mpc")
    vel = unyt.unyt_array(V, "km/s")
    m = unyt.unyt_array(np.full(N, 2.0), "Msun")
    rho = unyt.unyt_array(np.full(N, 3.0), "Msun/Mpc**2")
    a = ksph.Approximator(pos, masses=m, densities=rho, kernel="wendland-c4", order=2, h=H * unyt.Mpc,
                          box=((0, 0), (1, 1)))
    r = a.evaluate(vectors={"vel": vel}, derivs="divergence,curl,gradient-tensor")
    v = r.vector("vel")
    for q in (v.divergence, v.curl, v.gradient_tensor):
        assert q.units == unyt.Unit("km/s/Mpc")
    # Plain SPH carries the volumes' units over L^d (dimensionless here: Mpc² / Mpc²).
    p = ksph.Approximator(pos, masses=m, densities=rho, kernel="wendland-c4", order=2, h=H * unyt.Mpc,
                          method="plain").evaluate({"u": vel[:, 0]})
    assert p["u"].value.units == unyt.Unit("km/s")
    with pytest.raises(ValueError, match="different units"):
        a.evaluate({"u": vel[:, 0], "w": unyt.unyt_array(V[:, 1], "m/s")}, vectors={"vel": ("u", "w")}, derivs="curl")


def test_without_unyt_nothing_changes(monkeypatch):
    """With unyt missing (as if not installed), unyt inputs are read as their numbers and every
    result is a plain ndarray of the same bits."""
    from ksph import _units

    with_units = ksph.Approximator(unyt.unyt_array(X, "Mpc"), kernel="wendland-c4", order=2, h=H).evaluate(
        unyt.unyt_array(V[:, 0], "km/s")
    )
    monkeypatch.setattr(_units, "_unyt", lambda: None)
    r = ksph.Approximator(unyt.unyt_array(X, "Mpc"), kernel="wendland-c4", order=2, h=H).evaluate(
        unyt.unyt_array(V[:, 0], "km/s")
    )
    assert type(r.gradient) is np.ndarray and type(r.value) is np.ndarray
    assert same_bits(r.gradient, np.asarray(with_units.gradient))
