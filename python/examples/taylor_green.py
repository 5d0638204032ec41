"""A real snapshot from Python: PySPH's Taylor–Green vortex (cli/tests/data/taylor_green_nx30.hdf5,
900 particles, t = 0.227), read with h5py, its vorticity computed with ksph's `curl` in the
periodic unit square and compared with the exact solution, and a map drawn with matplotlib.

The exact solution (cli/tests/data/README.md): u = −A cos 2πx sin 2πy, v = A sin 2πx cos 2πy,
A = U e^{−8π²t/Re} (U = 1, Re = 100), so the vorticity is ω = ∂v/∂x − ∂u/∂y = 4πA cos 2πx cos 2πy
and the divergence is 0. PySPH stores `m`, `rho` and its `h` (ksph's h: `convention="pysph"`),
not its domain: the periodic box is given here.

    python python/examples/taylor_green.py --figure docs/img/python-taylor-green.png
"""

from __future__ import annotations

import argparse
import pathlib

import h5py
import numpy as np

import ksph

DATA = pathlib.Path(__file__).resolve().parents[2] / "cli" / "tests" / "data"
RE = 100.0


def path_of(nx: int = 30) -> pathlib.Path:
    return DATA / f"taylor_green_nx{nx}.hdf5"


def compute(nx: int = 30) -> dict:
    """The vorticity and divergence of the file's velocities, and their errors against the exact
    solution, relative to the vorticity's amplitude 4πA (RMS and max over the ok targets)."""
    with h5py.File(path_of(nx), "r") as f:
        arrays = f["particles/fluid/arrays"]
        t = float(f["solver_data"].attrs["t"])
        approx = ksph.Approximator(
            ["x", "y"], masses="m", densities="rho", smoothing_lengths="h", convention="pysph",
            kernel="quintic-spline", order=2, box=((0, 0), (1, 1)), data=arrays,
        )
        r = approx.evaluate(vectors={"vel": ("u", "v")}, derivs="divergence,curl")
        x, y = np.asarray(arrays["x"]), np.asarray(arrays["y"])
    amplitude = np.exp(-8 * np.pi**2 / RE * t)
    exact = 4 * np.pi * amplitude * np.cos(2 * np.pi * x) * np.cos(2 * np.pi * y)
    vel = r.vector("vel")
    scale = 4 * np.pi * amplitude
    error = (vel.curl - exact) / scale
    ok = r.ok
    return {
        "nx": nx,
        "t": t,
        "x": x,
        "y": y,
        "result": r,
        "omega": vel.curl,
        "exact": exact,
        "ok": int(ok.sum()),
        "n": len(x),
        "omega_rms": float(np.sqrt(np.mean(error[ok] ** 2))),
        "omega_max": float(np.abs(error[ok]).max()),
        "divergence_rms": float(np.sqrt(np.mean((vel.divergence[ok] / scale) ** 2))),
    }


def figure(m: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), constrained_layout=True)
    limit = float(np.abs(m["exact"]).max())
    panels = [
        (m["omega"], f"ω = curl(u, v) from the file (nx = {m['nx']}, t = {m['t']:.3f})", "RdBu_r", limit),
        (m["exact"], "exact ω = 4πA cos 2πx cos 2πy", "RdBu_r", limit),
        (m["omega"] - m["exact"], f"error (RMS {m['omega_rms']:.2e} of 4πA)", "PuOr_r", None),
    ]
    for ax, (values, title, cmap, lim) in zip(axes, panels):
        lim = lim if lim is not None else float(np.nanmax(np.abs(values)))
        s = ax.scatter(m["x"], m["y"], c=values, s=14, cmap=cmap, vmin=-lim, vmax=lim)
        ax.set_title(title, fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        fig.colorbar(s, ax=ax, shrink=0.85)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--nx", type=int, default=30, choices=(20, 30, 40))
    parser.add_argument("--figure", help="write the map here (PNG)")
    args = parser.parse_args()
    m = compute(args.nx)
    print(
        f"nx {m['nx']}, t {m['t']:.4f}: {m['ok']} of {m['n']} targets ok; vorticity error RMS "
        f"{m['omega_rms']:.2e}, max {m['omega_max']:.2e}; divergence RMS {m['divergence_rms']:.2e} "
        "(relative to 4πA)"
    )
    if args.figure:
        figure(m, args.figure)


if __name__ == "__main__":
    main()
