"""Array-likes in (issue 23): anything with `__array__` is read as its array — pandas columns, a
DataFrame by column names (`data=`), h5py datasets and groups — with the same bits as the NumPy
arrays it holds."""

from __future__ import annotations

import numpy as np
import pytest

import ksph
from conftest import halton, same_bits

N = 1200
X = halton(N, 2)
M = np.full(N, 1 / N) * (1 + 0.2 * np.sin(5 * X[:, 0]))
RHO = 1 + 0.1 * np.cos(3 * X[:, 1])
HS = 1.5 / np.sqrt(N) * (1 + 0.1 * np.sin(4 * X[:, 1]))
F = np.sin(3 * X[:, 0]) * np.cos(2 * X[:, 1])
G = X[:, 0] ** 2 + X[:, 1]


def reference():
    a = ksph.Approximator(X, masses=M, densities=RHO, smoothing_lengths=HS, kernel="wendland-c4", order=2)
    return a.evaluate({"f": F, "g": G}, vectors={"fg": ("f", "g")}, derivs="gradient,divergence,curl")


class Wrapped:
    """The least array-like: only `__array__`."""

    def __init__(self, a):
        self._a = a

    def __array__(self, dtype=None, copy=None):
        return self._a if dtype is None else self._a.astype(dtype)


def check(r, ref):
    assert same_bits(r["f"].gradient, ref["f"].gradient) and same_bits(r["g"].gradient, ref["g"].gradient)
    assert same_bits(r.vector("fg").curl, ref.vector("fg").curl)


def test_objects_with_array_are_read_as_their_arrays():
    ref = reference()
    a = ksph.Approximator(Wrapped(X), masses=Wrapped(M), densities=Wrapped(RHO), smoothing_lengths=Wrapped(HS),
                          kernel="wendland-c4", order=2)
    check(a.evaluate({"f": Wrapped(F), "g": Wrapped(G)}, vectors={"fg": ("f", "g")}, derivs="gradient,divergence,curl"), ref)
    # A vector as one (n, d) array-like.
    r = a.evaluate({"f": F, "g": G}, vectors={"fg": Wrapped(np.column_stack([F, G]))}, derivs="gradient,divergence,curl")
    check(r, ref)


def test_pandas_columns_and_a_dataframe_by_column_names():
    pd = pytest.importorskip("pandas")
    df = pd.DataFrame({"x": X[:, 0], "y": X[:, 1], "m": M, "rho": RHO, "h": HS, "f": F, "g": G})
    ref = reference()
    a = ksph.Approximator(df[["x", "y"]], masses=df["m"], densities=df["rho"], smoothing_lengths=df["h"],
                          kernel="wendland-c4", order=2)
    check(a.evaluate({"f": df["f"], "g": df["g"]}, vectors={"fg": ("f", "g")}, derivs="gradient,divergence,curl"), ref)
    b = ksph.Approximator(["x", "y"], masses="m", densities="rho", smoothing_lengths="h", data=df,
                          kernel="wendland-c4", order=2)
    check(b.evaluate(["f", "g"], vectors={"fg": ("f", "g")}, derivs="gradient,divergence,curl"), ref)
    # Components straight from the DataFrame's columns (not among the fields).
    r = b.evaluate("f", vectors={"fg": ("f", "g")}, derivs="gradient,divergence,curl")
    assert same_bits(r.vector("fg").divergence, ref.vector("fg").divergence)
    with pytest.raises(ValueError, match=r"^fields: data has no column 'rho2'"):
        b.evaluate("rho2")
    with pytest.raises(TypeError, match=r"^masses: 'm' names a column, but no data="):
        ksph.Approximator(X, masses="m", densities=RHO, h=0.1)


def test_h5py_datasets_and_groups(tmp_path):
    h5py = pytest.importorskip("h5py")
    ref = reference()
    with h5py.File(tmp_path / "p.h5", "w") as f:
        g = f.create_group("gas")
        for name, v in {"x": X[:, 0], "y": X[:, 1], "m": M, "rho": RHO, "h": HS, "f": F, "g": G}.items():
            g[name] = v
        g["pos"] = X
    with h5py.File(tmp_path / "p.h5", "r") as f:
        g = f["gas"]
        a = ksph.Approximator(g["pos"], masses=g["m"], densities=g["rho"], smoothing_lengths=g["h"],
                              kernel="wendland-c4", order=2)
        check(a.evaluate({"f": g["f"], "g": g["g"]}, vectors={"fg": ("f", "g")}, derivs="gradient,divergence,curl"), ref)
        b = ksph.Approximator(["x", "y"], masses="m", densities="rho", smoothing_lengths="h", data=g,
                              kernel="wendland-c4", order=2)
        check(b.evaluate(["f", "g"], vectors={"fg": ("f", "g")}, derivs="gradient,divergence,curl"), ref)
