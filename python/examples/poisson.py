"""−Δu = f on scattered points with ksph's CSR Laplacian (docs/python.md, "A Poisson problem").

Interior particles: the first side² Halton points in the unit square; boundary particles: 4·side
points spaced 1/side along its edges, where u is given (Dirichlet). The Laplacian stencils at the
interior particles (corrected SPH of order k) become one scipy.sparse.csr_matrix L with a row per
interior particle and a column per particle; splitting its columns into interior (I) and boundary
(B) particles gives the linear system

    −L_II u_I = f_I + L_IB g_B,

solved by sparse LU (scipy.sparse.linalg.spsolve). The exact solution u = sin(πx) sin(πy) + x³
measures the error at three resolutions; the truncation error of L (L u − Δu at the interior
particles) is measured beside it.

    python python/examples/poisson.py                          # the table, orders 2, 3, 4
    python python/examples/poisson.py --figure docs/img/python-poisson.png
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import scipy.sparse.linalg

import ksph

KERNEL = "wendland-c4"
#: h / Δx per order: enough neighbours at the corners for M = C(k + 2, 2) unknowns.
H_OVER_DX = {2: 1.6, 3: 1.6, 4: 2.0}


def halton(n: int, dim: int) -> np.ndarray:
    """Points 1..=n of the Halton sequence in bases 2, 3, 5 (as ksph::scene computes them)."""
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


def u_exact(p: np.ndarray) -> np.ndarray:
    return np.sin(math.pi * p[:, 0]) * np.sin(math.pi * p[:, 1]) + p[:, 0] ** 3


def laplacian_exact(p: np.ndarray) -> np.ndarray:
    return -2 * math.pi**2 * np.sin(math.pi * p[:, 0]) * np.sin(math.pi * p[:, 1]) + 6 * p[:, 0]


def scene(side: int) -> tuple[np.ndarray, int, float]:
    """All particles (interior first), the number of interior ones, and Δx."""
    dx = 1.0 / side
    inner = halton(side * side, 2)
    t = np.arange(side) * dx
    zero, one = np.zeros(side), np.ones(side)
    boundary = np.concatenate([np.c_[t, zero], np.c_[one, t], np.c_[1 - t, one], np.c_[zero, 1 - t]])
    return np.vstack([inner, boundary]), len(inner), dx


def solve(side: int, order: int, kernel: str = KERNEL) -> dict:
    """The Poisson problem at one resolution: errors of the solution and of the operator."""
    x, n_i, dx = scene(side)
    inner, boundary = x[:n_i], x[n_i:]
    stencils = ksph.stencils(
        x, np.full(len(x), dx * dx), targets=inner, derivs="laplacian", kernel=kernel, order=order,
        h=H_OVER_DX[order] * dx,
    )
    if not stencils.ok.all():
        raise RuntimeError(f"side {side}, order {order}: {np.count_nonzero(~stencils.ok)} targets failed")
    lap = stencils.to_scipy("laplacian")
    l_ii, l_ib = lap[:, :n_i].tocsc(), lap[:, n_i:]
    rhs = -laplacian_exact(inner) + l_ib @ u_exact(boundary)
    u = scipy.sparse.linalg.spsolve(-l_ii, rhs)
    error = u - u_exact(inner)
    truncation = lap @ u_exact(x) - laplacian_exact(inner)
    return {
        "side": side, "dx": dx, "order": order, "n": len(x), "u": u, "inner": inner,
        "error_rms": float(np.sqrt(np.mean(error**2))), "error_max": float(np.abs(error).max()),
        "truncation_max": float(np.abs(truncation).max()),
        "truncation_rms": float(np.sqrt(np.mean(truncation**2))),
    }


def orders(values: list[float]) -> list[float]:
    """Observed orders between consecutive resolutions (Δx halves each time)."""
    return [math.log2(a / b) for a, b in zip(values, values[1:])]


def study(order: int, sides=(16, 32, 64), kernel: str = KERNEL) -> list[dict]:
    return [solve(s, order, kernel) for s in sides]


def figure(results: dict[int, list[dict]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.2))
    for order, rs in results.items():
        dx = [r["dx"] for r in rs]
        line, = a.loglog(dx, [r["error_rms"] for r in rs], "o-", label=f"k = {order}: solution (RMS)")
        a.loglog(dx, [r["truncation_max"] for r in rs], "s--", color=line.get_color(), alpha=0.6,
                 label=f"k = {order}: L u − Δu (max)")
    a.set_xlabel("Δx")
    a.set_ylabel("error")
    a.set_title("−Δu = f, Dirichlet, Halton points")
    a.legend(fontsize=7)
    finest = results[3][-1] if 3 in results else next(iter(results.values()))[-1]
    err = finest["u"] - u_exact(finest["inner"])
    sc = b.scatter(finest["inner"][:, 0], finest["inner"][:, 1], c=err, s=4, cmap="viridis")
    b.set_aspect("equal")
    b.set_title(f"error u − u_exact, k = {finest['order']}, {finest['side']}² interior particles")
    fig.colorbar(sc, ax=b)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--orders", default="2,3,4")
    ap.add_argument("--sides", default="16,32,64")
    ap.add_argument("--figure", help="write the figure here (PNG)")
    args = ap.parse_args()
    sides = [int(s) for s in args.sides.split(",")]
    results = {k: study(k, sides) for k in map(int, args.orders.split(","))}
    print("| k | interior particles | solution error RMS | max | observed order (RMS) | L u − Δu max | observed order |")
    print("|---|---|---|---|---|---|---|")
    for k, rs in results.items():
        p_rms, p_tr = orders([r["error_rms"] for r in rs]), orders([r["truncation_max"] for r in rs])
        for i, r in enumerate(rs):
            po = f"{p_rms[i - 1]:.2f}" if i else "—"
            pt = f"{p_tr[i - 1]:.2f}" if i else "—"
            print(f"| {k} | {r['side']}² | {r['error_rms']:.2e} | {r['error_max']:.2e} | {po} | {r['truncation_max']:.2e} | {pt} |")
    if args.figure:
        figure(results, args.figure)
        print(f"written {args.figure}")


if __name__ == "__main__":
    main()
