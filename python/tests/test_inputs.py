"""Bad input raises ValueError or TypeError naming the argument (and the first bad row, where
there is one); it never crashes the interpreter, and nothing is computed from it."""

from __future__ import annotations

import re

import numpy as np
import pytest

import ksph
from conftest import halton

X = halton(400, 2)
VOL = np.full(400, 1 / 400)
F = np.sin(X[:, 0]) + X[:, 1]


def approx(**kw):
    options = dict(kernel="wendland-c4", order=2, h=0.1) | kw
    return ksph.Approximator(X, VOL, **options)


def raises(exc, *patterns):
    """pytest.raises whose message must contain every pattern (regular expressions)."""

    class Check:
        def __enter__(self):
            self.ctx = pytest.raises(exc)
            self.info = self.ctx.__enter__()
            return self.info

        def __exit__(self, *a):
            out = self.ctx.__exit__(*a)
            msg = str(self.info.value)
            for p in patterns:
                assert re.search(p, msg), f"{p!r} not in {msg!r}"
            return out

    return Check()


def bad_at(a, index, value, axis=None):
    a = np.array(a, dtype=float, copy=True)
    if axis is None:
        a[index] = value
    else:
        a[index, axis] = value
    return a


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_inputs_name_the_argument_and_the_row(value):
    with raises(ValueError, r"^positions: ", "coordinate y", "particle 17"):
        ksph.Approximator(bad_at(X, 17, value, 1), VOL, h=0.1)
    with raises(ValueError, r"^volumes: ", "particle 3"):
        ksph.Approximator(X, bad_at(VOL, 3, value), h=0.1)
    with raises(ValueError, r"^smoothing_lengths: ", "particle 8"):
        ksph.Approximator(X, VOL, smoothing_lengths=bad_at(np.full(400, 0.1), 8, value))
    a = approx()
    with raises(ValueError, r"^fields: ", "particle 5"):
        a.evaluate(bad_at(F, 5, value))
    with raises(ValueError, r"^fields\['rho'\]: ", "particle 9"):
        a.evaluate({"u": F, "rho": bad_at(F, 9, value)})
    with raises(ValueError, r"^fields\[:, 1\]: ", "particle 2"):
        a.evaluate(np.column_stack([F, bad_at(F, 2, value)]))
    with raises(ValueError, r"^targets: ", "coordinate x", "target 1"):
        a.evaluate(F, targets=[[0.5, 0.5], [value, 0.2]])
    with raises(ValueError, r"^fields: ", "particle 5"):
        a.stencils().apply(bad_at(F, 5, value))
    with raises(ValueError, r"^targets: ", "target 0"):
        a.audit(targets=[[value, 0.5]])


def test_volumes_and_smoothing_lengths_must_be_positive():
    with raises(ValueError, r"^volumes: ", "particle 4", "> 0"):
        ksph.Approximator(X, bad_at(VOL, 4, -1.0), h=0.1)
    with raises(ValueError, r"^volumes: ", "particle 0"):
        ksph.Approximator(X, np.zeros(400), h=0.1)
    with raises(ValueError, r"^smoothing_lengths: ", "particle 6"):
        ksph.Approximator(X, smoothing_lengths=bad_at(np.full(400, 0.1), 6, 0.0))
    for h in (0.0, -0.1, np.nan, np.inf):
        with raises(ValueError, r"^h: "):
            ksph.Approximator(X, h=h)


def test_shapes():
    with raises(ValueError, r"^positions: ", r"\(n, d\)", r"\(400, 4\)"):
        ksph.Approximator(np.zeros((400, 4)), h=0.1)
    with raises(ValueError, r"^positions: ", "empty"):
        ksph.Approximator(np.zeros((0, 2)), h=0.1)
    with raises(ValueError, r"^positions: "):
        ksph.Approximator(np.zeros((2, 2, 2)), h=0.1)
    with raises(ValueError, r"^volumes: ", r"\(400,\)", r"\(399,\)"):
        ksph.Approximator(X, VOL[:-1], h=0.1)
    with raises(ValueError, r"^smoothing_lengths: ", r"\(400,\)"):
        ksph.Approximator(X, smoothing_lengths=np.ones((400, 1)))
    a = approx()
    with raises(ValueError, r"^fields: ", r"\(400,\)", r"\(399,\)"):
        a.evaluate(F[:-1])
    with raises(ValueError, r"^fields: "):
        a.evaluate(np.zeros((400, 2, 2)))
    with raises(ValueError, r"^fields: ", r"\(2, 400\)"):
        a.evaluate([F, F])  # a list of fields is read as one (2, 400) array
    with raises(ValueError, r"^fields\['g'\]: ", r"\(400,\)"):
        a.evaluate({"f": F, "g": F[:10]})
    with raises(ValueError, r"^targets: ", r"\(t, 2\)", r"\(3, 3\)"):
        a.evaluate(F, targets=np.zeros((3, 3)))
    with raises(ValueError, r"^targets: "):
        a.evaluate(F, targets=np.zeros(6))
    with raises(ValueError, r"^fields: ", "cannot be read"):
        a.evaluate([[1.0, 2.0], [3.0]])


def test_dtypes():
    with raises(TypeError, r"^positions: ", "complex"):
        ksph.Approximator(X.astype(complex), h=0.1)
    with raises(TypeError, r"^positions: ", "dtype"):
        ksph.Approximator(np.array([["a", "b"]] * 3), h=0.1)
    with raises(TypeError, r"^volumes: ", "bool"):
        ksph.Approximator(X, np.ones(400, dtype=bool), h=0.1)
    a = approx()
    with raises(TypeError, r"^fields: ", "object"):
        a.evaluate(np.array([None] * 400))
    with raises(TypeError, r"^fields: ", "keys"):
        a.evaluate({1: F})
    with raises(TypeError, r"^targets: "):
        a.evaluate(F, targets=np.array([["x", "y"]]))
    with raises(TypeError, r"^derivs: "):
        a.evaluate(F, derivs=["x", 2])
    with raises(TypeError, r"^kernel: "):
        ksph.Approximator(X, h=0.1, kernel=3)
    with raises(TypeError, r"^order: "):
        ksph.Approximator(X, h=0.1, order=2.5)
    with raises(TypeError, r"^order: "):
        ksph.Approximator(X, h=0.1, order=True)
    with raises(TypeError, r"^h: "):
        ksph.Approximator(X, h="0.1")
    with raises(TypeError, r"^neighbors: "):
        ksph.Approximator(X, neighbors=20.0)


def test_configuration():
    with raises(ValueError, r"^kernel: ", "gauss", "wendland-c6"):
        ksph.Approximator(X, h=0.1, kernel="gauss")
    with raises(ValueError, r"order", "cubic-spline", "order 3", "smooth to order 2"):
        ksph.Approximator(X, h=0.1, kernel="cubic-spline", order=3)
    with raises(ValueError, r"wendland-c2", "order 4"):
        ksph.Approximator(X, h=0.1, kernel="wendland_c2", order=4)
    with raises(ValueError, r"^order: ", "up to 10"):
        ksph.Approximator(X, h=0.1, order=11)
    with raises(ValueError, r"^order: ", "at least 0"):
        ksph.Approximator(X, h=0.1, order=-1)
    with raises(ValueError, r"^neighbors: ", "5 neighbours", "6 needed"):
        ksph.Approximator(X, neighbors=5, order=2)
    with raises(ValueError, "exactly one", "none was given"):
        ksph.Approximator(X)
    with raises(ValueError, "exactly one", "h, neighbors were given"):
        ksph.Approximator(X, h=0.1, neighbors=10)
    with raises(ValueError, r"^rcond_min: "):
        ksph.Approximator(X, h=0.1, rcond_min=1.5)
    with raises(ValueError, r"^method: "):
        ksph.Approximator(X, h=0.1, method="shepard")
    with raises(ValueError, r"^fallback: "):
        ksph.Approximator(X, h=0.1, fallback="higher")
    with raises(ValueError, "plain"):
        ksph.Approximator(X, h=0.1, method="plain", refine=True)
    with raises(ValueError, r"^threads: "):
        ksph.Approximator(X, h=0.1, threads=0)
    with raises(ValueError, r"^lambda_max: ", "0"):
        ksph.Approximator(X, h=0.1, lambda_max=0.0)
    with raises(ValueError, r"^lambda_max: "):
        ksph.Approximator(X, h=0.1, lambda_max=np.nan)
    with raises(TypeError, r"^amplification: "):
        ksph.Approximator(X, h=0.1, amplification="yes")
    with raises(ValueError, "plain", "amplification"):
        ksph.Approximator(X, h=0.1, method="plain", amplification=True)
    a = approx()
    # A vector operator without a vector field: the library's refusal, by the argument to give.
    with raises(ValueError, r"^vectors: ", "curl", "no vector field"):
        a.evaluate(F, derivs="curl")
    with raises(ValueError, r"^derivs: ", "order 2", "order 3", "xxy"):
        a.evaluate(F, derivs="xxy")
    with raises(ValueError, r"^derivs: ", "z"):
        a.evaluate(F, derivs="xz")
    s = a.stencils()
    with raises(ValueError, r"^derivative: ", "gradient", "one"):
        s.to_scipy("gradient")
    with raises(ValueError, r"^derivative: ", "xz|z"):
        s.to_scipy("xz")
    with raises(ValueError, r"^failed: "):
        s.to_scipy("x", failed="zero")
    with raises(ValueError, r"^constant: "):
        a.audit(constant=np.nan)
    with raises(IndexError, "out of range"):
        s.weights(400)


def test_a_derivative_that_was_not_computed_raises_key_error_naming_what_was():
    r = approx().evaluate(F, derivs="gradient")
    with raises(KeyError, "value", "x, y"):
        r.value
    with raises(KeyError, "xx"):
        r.laplacian
    with raises(KeyError, "not a derivative name"):
        r["speed"]
    with raises(KeyError, "axis"):
        r["z"]
    assert r["f_x"].shape == (400,)


def test_the_options_of_issue_23_name_their_argument():
    """Periodic boxes, vectors, the adaptive support, refinement and the fast Gauss transform:
    each refusal (mostly the library's) starts with the argument to change."""
    with raises(ValueError, r"^box: ", "particle 17", "outside the periodic box"):
        ksph.Approximator(bad_at(X, 17, 1.5, 0), h=0.1, kernel="wendland-c4", box=((0, 0), (1, 1)))
    with raises(ValueError, r"^box: ", "not above", "along y"):
        ksph.Approximator(X, h=0.1, box=((0, 1), (1, 1)))
    with raises(ValueError, r"^box: ", "2-D"):
        ksph.Approximator(X, h=0.1, box=((0, 0, 0), (1, 1, 1)))
    with raises(ValueError, r"^h: ", "more than half the periodic box"):
        ksph.Approximator(X, h=0.3, kernel="wendland-c4", box=((0, 0), (1, 1)))
    with raises(ValueError, r"^periodic: ", "axis 'z'"):
        ksph.Approximator(X, h=0.1, box=(0, 1), periodic="z")
    with raises(ValueError, r"^periodic: ", "box"):
        ksph.Approximator(X, h=0.1, periodic="x")
    with raises(ValueError, r"^support: ", "growth"):
        ksph.Approximator(X, h=0.1, support={"growth": 0.9})
    with raises(ValueError, r"^support: "):
        ksph.Approximator(X, h=0.1, support="wider")
    with raises(ValueError, r"^refine: ", "'qr'"):
        ksph.Approximator(X, h=0.1, refine="qr")
    with raises(ValueError, r"^fast_gauss: ", r"\(0, 1\)"):
        ksph.Approximator(X, h=0.1, kernel="gaussian-uncut", fast_gauss=2.0)
    with raises(ValueError, r"^kernel: ", "gaussian-uncut"):
        ksph.Approximator(X, h=0.1, kernel="gaussian", fast_gauss=1e-8)
    with raises(ValueError, r"^support: ", "fast Gauss"):
        ksph.Approximator(X, h=0.1, kernel="gaussian-uncut", fast_gauss=1e-8, support="adaptive")
    with raises(ValueError, r"^box: ", "fast Gauss"):
        ksph.Approximator(X, h=0.05, kernel="gaussian-uncut", fast_gauss=1e-8, box=(0, 1))
    a = approx()
    with raises(ValueError, r"^vectors: ", "vector v", "3 components", "2-D"):
        a.evaluate(vectors={"v": np.column_stack([F, F, F])}, derivs="curl")
    with raises(ValueError, r"^vectors\['v'\]: ", "shape"):
        a.evaluate(vectors={"v": F}, derivs="curl")
    with raises(ValueError, r"^vectors\['v'\]\[:, 1\]: ", "particle 4"):
        a.evaluate(vectors={"v": np.column_stack([F, bad_at(F, 4, np.nan)])}, derivs="curl")
    r = a.evaluate(vectors={"v": np.column_stack([F, F])}, derivs="divergence")
    with raises(KeyError, "curl of v was not computed", "divergence"):
        r.vector("v").curl
