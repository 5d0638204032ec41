"""Bit-for-bit agreement with the library through the command line: the same particles, fields
and targets (written in shortest round-trip form, so `ksph approx` reads the very same float64
values) give the same bits from `ksph.Approximator.evaluate` as from `ksph approx`, which is a thin
layer over the library's `Approximator::evaluate` — for every smoothing mode, plain SPH, `derivs`,
the fallback and refinement, in 1-D, 2-D and 3-D. And the audit against `ksph audit --json`."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ksph
from conftest import halton, read_cli_csv, run_cli, same_bits, write_csv


def fields_of(x: np.ndarray, three: bool = False) -> dict[str, np.ndarray]:
    s = x.sum(axis=1)
    out = {"f": np.sin(3 * s) + x[:, 0] ** 2, "g": np.exp(-(x**2).sum(axis=1)) * np.cos(5 * x[:, -1])}
    if three:
        out["w"] = np.cos(4 * x[:, 0] - 2 * x[:, 1]) * x[:, -1]
    return out


def targets_of(dim: int, x: np.ndarray) -> np.ndarray:
    """A lattice over [−0.1, 1.1]^d (some targets fail out there) and a few particles."""
    g = np.linspace(-0.1, 1.1, {1: 40, 2: 13, 3: 6}[dim])
    grid = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), axis=-1).reshape(-1, dim)
    return np.vstack([grid, x[::37]])


# (name, dim, particles, Python options, CLI flags, derivs)
CASES = [
    ("fixed-h gaussian k=2", 2, 1200, dict(kernel="gaussian", order=2, h="1.3dx"), ["--kernel", "gaussian", "--order", "2", "--h", "1.3dx"], None),
    ("neighbors wendland-c4 k=3", 2, 1200, dict(kernel="wendland-c4", order=3, neighbors=24), ["--kernel", "wendland-c4", "--order", "3", "--neighbors", "24"], None),
    ("per-particle h quintic k=2", 2, 1200, dict(kernel="quintic-spline", order=2, smoothing_lengths="h"), ["--kernel", "quintic-spline", "--order", "2"], None),
    ("plain SPH cubic spline", 2, 1200, dict(kernel="cubic-spline", order=2, h="1.3dx", method="plain"), ["--kernel", "cubic-spline", "--order", "2", "--h", "1.3dx", "--plain"], None),
    ("derivs gradient,laplacian", 2, 1200, dict(kernel="gaussian", order=2, h="1.3dx"), ["--kernel", "gaussian", "--order", "2", "--h", "1.3dx", "--derivs", "gradient,laplacian"], "gradient,laplacian"),
    ("derivs xy at k=3", 2, 1200, dict(kernel="wendland-c6", order=3, h="1.6dx"), ["--kernel", "wendland-c6", "--order", "3", "--h", "1.6dx", "--derivs", "xy"], "xy"),
    ("fallback lower-order", 2, 1200, dict(kernel="wendland-c2", order=2, h="0.9dx", fallback="lower-order", rcond_min=1e-3), ["--kernel", "wendland-c2", "--order", "2", "--h", "0.9dx", "--fallback", "lower-order", "--rcond-min", "0.001"], None),
    ("refine k=3", 2, 1200, dict(kernel="gaussian", order=3, h="1.3dx", refine=True), ["--kernel", "gaussian", "--order", "3", "--h", "1.3dx", "--refine"], None),
    ("amplification k=3", 2, 1200, dict(kernel="gaussian", order=3, h="1.3dx", amplification=True), ["--kernel", "gaussian", "--order", "3", "--h", "1.3dx", "--lambda"], None),
    ("lambda_max k=2", 2, 1200, dict(kernel="wendland-c4", order=2, h="1.6dx", lambda_max=50.0), ["--kernel", "wendland-c4", "--order", "2", "--h", "1.6dx", "--lambda-max", "50"], None),
    ("1-D k=4", 1, 300, dict(kernel="wendland-c6", order=4, h="2.5dx"), ["--kernel", "wendland-c6", "--order", "4", "--h", "2.5dx"], None),
    ("3-D k=2", 3, 729, dict(kernel="gaussian", order=2, h="1.3dx"), ["--kernel", "gaussian", "--order", "2", "--h", "1.3dx"], None),
    # Issue 23: every option of the library's Config and Request.
    ("periodic box", 2, 1200, dict(kernel="wendland-c4", order=2, h="1.6dx", box=([0, 0], [1, 1])), ["--kernel", "wendland-c4", "--order", "2", "--h", "1.6dx", "--periodic", "--box", "0,0:1,1"], None),
    ("periodic along x", 2, 1200, dict(kernel="wendland-c4", order=2, h="1.6dx", box=([0, 0], [1, 1]), periodic=("x",)), ["--kernel", "wendland-c4", "--order", "2", "--h", "1.6dx", "--periodic", "x", "--box", "0,0:1,1"], None),
    ("periodic 3-D box, neighbors", 3, 729, dict(kernel="gaussian", order=2, neighbors=30, box=([0, 0, 0], [1, 1, 1])), ["--kernel", "gaussian", "--order", "2", "--neighbors", "30", "--periodic", "--box", "0,0,0:1,1,1"], None),
    ("support adaptive", 2, 1200, dict(kernel="wendland-c2", order=2, h="1.0dx", support="adaptive"), ["--kernel", "wendland-c2", "--order", "2", "--h", "1.0dx", "--support", "adaptive"], None),
    ("support adaptive, neighbors", 2, 1200, dict(kernel="wendland-c4", order=3, neighbors=10, support="adaptive"), ["--kernel", "wendland-c4", "--order", "3", "--neighbors", "10", "--support", "adaptive"], None),
    ("refine data k=3", 2, 1200, dict(kernel="gaussian", order=3, h="1.3dx", refine="data"), ["--kernel", "gaussian", "--order", "3", "--h", "1.3dx", "--refine", "data"], None),
    ("fast gauss 1e-10", 2, 1200, dict(kernel="gaussian-uncut", order=2, h="1.3dx", fast_gauss=1e-10), ["--kernel", "gaussian-uncut", "--order", "2", "--h", "1.3dx", "--fast-gauss", "1e-10"], None),
    ("fast gauss 3-D 1e-6", 3, 729, dict(kernel="gaussian-uncut", order=2, h="1.3dx", fast_gauss=1e-6), ["--kernel", "gaussian-uncut", "--order", "2", "--h", "1.3dx", "--fast-gauss", "1e-06"], None),
    ("2-D vector operators", 2, 1200, dict(kernel="wendland-c4", order=2, h="1.6dx"), ["--kernel", "wendland-c4", "--order", "2", "--h", "1.6dx", "--vector", "vel=f,g", "--derivs", "gradient,divergence,curl,gradient-tensor,strain-rate"], "gradient,divergence,curl,gradient-tensor,strain-rate"),
    ("3-D vector operators in a box", 3, 729, dict(kernel="gaussian", order=2, h="1.3dx", box=([0, 0, 0], [1, 1, 1])), ["--kernel", "gaussian", "--order", "2", "--h", "1.3dx", "--periodic", "--box", "0,0,0:1,1,1", "--vector", "vel=f,g,w", "--derivs", "value,divergence,curl,gradient-tensor,strain-rate"], "value,divergence,curl,gradient-tensor,strain-rate"),
]

# The vector fields of the cases that have them (Python's vectors=, the CLI's --vector).
VECTORS = {"2-D vector operators": {"vel": ("f", "g")}, "3-D vector operators in a box": {"vel": ("f", "g", "w")}}


def scene(dim: int, n: int):
    x = halton(n, dim)
    dx = n ** (-1.0 / dim)
    vol = np.full(n, 1.0 / n)
    # Per-particle smoothing lengths that vary by ±20 %.
    hs = 1.4 * dx * (1 + 0.2 * np.sin(7 * x[:, 0]))
    return x, dx, vol, hs


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_evaluate_equals_the_command_line_bit_for_bit(case, tmp_path):
    name, dim, n, options, flags, derivs = case
    x, dx, vol, hs = scene(dim, n)
    vectors = VECTORS.get(name)
    fields = fields_of(x, three=vectors is not None and dim == 3)
    targets = targets_of(dim, x)
    axes = "xyz"[:dim]
    columns = {a: x[:, i] for i, a in enumerate(axes)} | {"vol": vol} | fields
    options = dict(options)
    if options.get("h", None) is not None:
        options["h"] = float(options["h"][:-2]) * dx
    if options.get("smoothing_lengths") == "h":
        options["smoothing_lengths"] = hs
        columns["h"] = hs
    flags = [repr(float(f[:-2]) * dx) if isinstance(f, str) and f.endswith("dx") else f for f in flags]
    write_csv(tmp_path / "P.csv", columns)
    write_csv(tmp_path / "T.csv", {a: targets[:, i] for i, a in enumerate(axes)})
    run_cli(["approx", "--particles", str(tmp_path / "P.csv"), "--targets", str(tmp_path / "T.csv"),
             "--out", str(tmp_path / "O.csv"), *flags])
    cli = read_cli_csv(tmp_path / "O.csv")

    r = ksph.Approximator(x, vol, **options).evaluate(fields, targets=targets, derivs=derivs, vectors=vectors)
    assert len(r) == len(targets)
    assert list(cli["status"]) == list(r.status_names), name
    assert same_bits(cli["rcond"], r.rcond)
    if "order_used" in cli:
        assert np.array_equal(cli["order_used"], r.order_used)
        assert (r.order_used < options["order"]).any(), "the fallback rescued some target"
    # The amplification indicator: on by default for the corrected method (issue 22), for plain
    # SPH only when asked; where it is off the column is there and empty, and the array all NaN.
    # The fast Gauss transform forms no weights: it leaves Λ̂ off.
    default = options.get("method", "corrected") == "corrected" and "fast_gauss" not in options
    judged = options.get("amplification", default) or "lambda_max" in options
    assert same_bits(cli["lambda"], r.amplification), name
    assert np.isfinite(r.amplification).any() == bool(judged), name
    if "lambda_max" in options:
        unstable = r.status_names == "unstable_stencil"
        assert unstable.any() and r.ok.any(), "the threshold splits the targets"
        # An unstable target keeps its indicator, above the threshold, and has no numbers.
        assert (r.amplification[unstable] > options["lambda_max"]).all()
        assert (r.amplification[r.ok] <= options["lambda_max"]).all()
        assert np.isnan(r["f"]["value"][unstable]).all()
    # With the adaptive support, the h each target's numbers come from; some grew.
    if options.get("support") == "adaptive":
        assert same_bits(cli["h_used"], r.h_used)
        if "h" in options:
            assert (r.h_used > options["h"]).any() and (r.h_used == options["h"]).any()
    else:
        assert "h_used" not in cli
    # The fit at the data (issue 22): one ratio per target, the same bits.
    assert same_bits(cli["fit_ratio"], r.fit_ratio), name
    compared = 0
    estimates = 0
    for col in cli:
        if col in axes or col in ("vol", "rcond", "lambda", "fit_ratio", "status", "order_used", "h_used"):
            continue
        if col.endswith("_err"):
            continue  # beside its value column, below
        field, _, d = col.partition("_")
        got = r[field][d or "value"]
        assert same_bits(cli[col], got), f"{name}: column {col}"
        compared += 1
        # Every value column has its error estimate (issue 22), the same bits where Python has
        # the array: a field's derivatives (not the Laplacian's sum or the vector operators).
        assert f"{col}_err" in cli, f"{name}: no {col}_err"
        if field in fields and (d or "value") in r.derivatives:
            i = list(r.derivatives).index(d or "value")
            assert same_bits(cli[f"{col}_err"], r[field].error_estimate[:, i]), f"{name}: column {col}_err"
            estimates += 1
    assert estimates > 0, f"{name}: no estimate compared"
    n_fields = len(fields)
    if vectors is not None:
        # Every per-field column and every vector column: d(d+1)/2 strain rates, d² gradients,
        # the curl (1 in 2-D, 3 in 3-D) and the divergence.
        per_field = sum({"value": 1, "gradient": dim}[q] for q in derivs.split(",") if q in ("value", "gradient"))
        vector_columns = 1 + (1 if dim == 2 else 3) + dim * dim + dim * (dim + 1) // 2
        assert compared == n_fields * per_field + vector_columns, compared
        v = r.vector("vel")
        assert v.curl.shape == ((len(r),) if dim == 2 else (len(r), 3))
        assert v.gradient_tensor.shape == v.strain_rate.shape == (len(r), dim, dim)
        assert same_bits(v.strain_rate, np.swapaxes(v.strain_rate, 1, 2))
        assert same_bits(v.gradient_tensor[:, 0, 1], cli["vel_grad_xy"])
    elif derivs is None:
        assert compared == n_fields * len(r.derivatives), "every derivative of both fields was compared"
    else:
        assert compared == 2 * len(derivs.split(",")) + (2 if "gradient" in derivs else 0) * (dim - 1)
    # Some targets failed (outside the square, with a fixed h) and some are ok: both kinds were
    # compared. Adaptive smoothing always finds its neighbours, a periodic box has no outside, the
    # uncut Gaussian of the fast Gauss transform sees every particle.
    assert r.ok.any() and ((~r.ok).any() or {"neighbors", "box", "fast_gauss"} & set(options))
    assert np.isnan(r["f"][r.derivatives[0]][~r.ok]).all()


def test_audit_equals_the_command_line(tmp_path):
    x, dx, vol, _ = scene(2, 900)
    write_csv(tmp_path / "P.csv", {"x": x[:, 0], "y": x[:, 1], "vol": vol})
    h = 1.5 * dx
    out = run_cli(["audit", "--particles", str(tmp_path / "P.csv"), "--order", "2", "--kernel", "wendland-c4",
                   "--h", repr(h), "--degree", "3", "--json"]).stdout
    cli = json.loads(out)
    a = ksph.audit(x, vol, kernel="wendland-c4", order=2, h=h, degree=3)
    assert a["verdict"] == cli["verdict"] == "passed"
    for key in ("max_scaled_error", "max_observed_constant", "checked_targets", "failed_targets"):
        assert a[key] == cli[key], key
    for mine, theirs in zip(a["per_monomial"], cli["per_monomial"]):
        assert mine["max_error"] == theirs["max_scaled_error"]
        assert mine["worst_target"] == theirs["worst_target"]
    rc = a["targets"]["rcond"]
    assert rc.min() == cli["rcond"]["min"] and rc.max() == cli["rcond"]["max"]
