"""A derivative map: Franke's function sampled on scattered particles, its value, gradient
magnitude and Laplacian on a regular grid of targets, plotted with matplotlib (docs/python.md).

The grid reaches a little beyond the unit square the particles fill: targets there see
particles on one side only, and some fail (too few neighbours, or an ill-conditioned system).
They come back as NaN with ``ok == False`` and are left blank in the maps, with their status
shown in the last panel.

    python python/examples/derivative_map.py                        # prints the errors
    python python/examples/derivative_map.py --figure docs/img/python-derivative-map.png
"""

from __future__ import annotations

import argparse

import numpy as np

import ksph

# Franke's function as a sum of c · Π_axis exp(p t² + q t + r), t = 9 x_axis (as ksph::scene).
FRANKE_TERMS = [
    (0.75, (-0.25, 1.0, -1.0), (-0.25, 1.0, -1.0)),
    (0.75, (-1.0 / 49.0, -2.0 / 49.0, -1.0 / 49.0), (0.0, -0.1, -0.1)),
    (0.5, (-0.25, 3.5, -12.25), (-0.25, 1.5, -2.25)),
    (-0.2, (-1.0, 8.0, -16.0), (-1.0, 14.0, -49.0)),
]


def franke(x: np.ndarray, alpha: tuple[int, int] = (0, 0)) -> np.ndarray:
    """D^alpha of Franke's function at the rows of x (alpha: order per axis, ≤ 2)."""
    total = np.zeros(len(x))
    for c, ax, ay in FRANKE_TERMS:
        term = np.full(len(x), c)
        for axis, (p, q, r) in enumerate((ax, ay)):
            t = 9.0 * x[:, axis]
            g = np.exp(p * t * t + q * t + r)
            dq = 2.0 * p * t + q
            term *= {0: g, 1: dq * g, 2: (dq * dq + 2.0 * p) * g}[alpha[axis]] * 9.0 ** alpha[axis]
        total += term
    return total


def halton(n: int) -> np.ndarray:
    pts = np.empty((n, 2))
    for axis, base in enumerate((2, 3)):
        i = np.arange(1, n + 1, dtype=np.uint64)
        inv = 1.0 / base
        f, r = inv, np.zeros(n)
        while i.any():
            r += f * (i % np.uint64(base)).astype(np.float64)
            i //= np.uint64(base)
            f *= inv
        pts[:, axis] = r
    return pts


def compute(n: int = 16384, grid: int = 200, order: int = 2, margin: float = 0.05) -> dict:
    """The maps on a grid × grid lattice over [−margin, 1 + margin]², and the errors against
    the exact derivatives over the ok targets inside the unit square."""
    x = halton(n)
    dx = n ** -0.5
    approx = ksph.Approximator(x, np.full(n, 1.0 / n), kernel="gaussian", order=order, h=1.3 * dx)
    g = np.linspace(-margin, 1 + margin, grid)
    gx, gy = np.meshgrid(g, g)
    targets = np.column_stack([gx.ravel(), gy.ravel()])
    r = approx.evaluate(franke(x), targets=targets)
    inside = np.all((targets >= 0) & (targets <= 1), axis=1) & r.ok
    exact_grad = np.column_stack([franke(targets, (1, 0)), franke(targets, (0, 1))])
    exact_lap = franke(targets, (2, 0)) + franke(targets, (0, 2))
    rms = lambda e: float(np.sqrt(np.mean(e[inside] ** 2)))
    return {
        "targets": targets, "shape": gx.shape, "result": r, "dx": dx, "n": n, "order": order,
        "error_value": rms(r.value - franke(targets)),
        "error_gradient": rms(np.linalg.norm(r.gradient - exact_grad, axis=1)),
        "error_laplacian": rms(r.laplacian - exact_lap),
        "inside_ok": int(inside.sum()), "inside": int(np.all((targets >= 0) & (targets <= 1), axis=1).sum()),
    }


def figure(m: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    r, shape = m["result"], m["shape"]
    ext = (m["targets"][:, 0].min(), m["targets"][:, 0].max(), m["targets"][:, 1].min(), m["targets"][:, 1].max())
    panels = [
        ("f", r.value),
        ("|∇f|", np.linalg.norm(r.gradient, axis=1)),
        ("Δf", r.laplacian),
    ]
    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    for ax, (title, v) in zip(axes, panels):
        im = ax.imshow(v.reshape(shape), origin="lower", extent=ext, cmap="viridis")  # NaN: blank
        ax.set_title(f"{title} (k = {m['order']})")
        ax.plot([0, 1, 1, 0, 0], [0, 0, 1, 1, 0], "w-", lw=0.6)
        fig.colorbar(im, ax=ax, shrink=0.8)
    names = ksph.STATUS_NAMES[:4]
    im = axes[3].imshow(r.status.reshape(shape), origin="lower", extent=ext, vmin=-0.5, vmax=3.5,
                        cmap=ListedColormap(["#dddddd", "#d62728", "#ff7f0e", "#9467bd"]))
    axes[3].set_title("status")
    bar = fig.colorbar(im, ax=axes[3], shrink=0.8, ticks=range(4))
    bar.ax.set_yticklabels(names)
    fig.suptitle(f"Franke's function on {m['n']} Halton particles, {shape[0]}² targets, Gaussian kernel, h = 1.3 Δx")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=16384, help="particles")
    ap.add_argument("--grid", type=int, default=200, help="targets per side")
    ap.add_argument("--order", type=int, default=2)
    ap.add_argument("--figure", help="write the figure here (PNG)")
    args = ap.parse_args()
    m = compute(args.n, args.grid, args.order)
    r = m["result"]
    print(f"{m['n']} particles, {len(r)} targets: {r.status_counts()}")
    print(f"RMS errors over the {m['inside_ok']} ok targets of {m['inside']} inside the square: "
          f"f {m['error_value']:.2e}, ∇f {m['error_gradient']:.2e}, Δf {m['error_laplacian']:.2e}")
    if args.figure:
        figure(m, args.figure)
        print(f"written {args.figure}")


if __name__ == "__main__":
    main()
