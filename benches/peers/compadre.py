#!/usr/bin/env python3
"""ksph beside Compadre (pycompadre 1.7.6), same scene, same run, one thread.

Scene: Halton points in the unit square (256²) or cube (32³), Franke's function, the targets
at the particles. ksph: corrected SPH, Gaussian kernel, h = 1.3 Δx. Compadre: GMLS by QR, its
kNN-then-radius neighbour search with epsilon multiplier 2.56 (~45 neighbours in 2-D, order 2),
its default weighting. Both are timed twice: in memory (phase by phase) and as a whole process
that reads and writes the same CSV files.

    python3 benches/peers/compadre.py            # installs pycompadre first if needed
    python3 benches/peers/compadre.py --quick    # small scenes: checks the plumbing only

Prints a Markdown table and writes it to benches/peers/results.md (not with --quick).
"""
import argparse
import datetime
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent
VENV = HERE / ".venv"
PIPELINE = REPO / "target" / "release" / "examples" / "pipeline"
KSPH = REPO / "target" / "release" / "ksph"

# One thread everywhere: Kokkos (OpenMP) and rayon read these at start-up, so they must be in
# the environment before pycompadre is imported and before any child process starts.
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OMP_PROC_BIND": "false", "RAYON_NUM_THREADS": "1"}
os.environ.update(ONE_THREAD)

H_OVER_DX = 1.3  # ksph's Gaussian smoothing length in units of the mean spacing
EPSILON_MULTIPLIER = 2.56  # Compadre's radius: this times the distance to its k-th neighbour


def in_venv():
    return pathlib.Path(sys.prefix).resolve() == VENV.resolve()


def enter_venv():
    """Installs pycompadre (setup.sh does nothing if it is there) and reruns this script in its
    venv, so that `python3 compadre.py` works from a fresh clone."""
    subprocess.run(["bash", str(HERE / "setup.sh")], check=True)
    python = str(VENV / "bin" / "python")
    os.execv(python, [python, str(pathlib.Path(__file__).resolve()), *sys.argv[1:]])


# ---------------------------------------------------------------------------------------------
# The scene, written the same way as src/audit/scene.rs so that the points are bit-identical.

def halton(n, dim):
    """Points 1..=n of the Halton sequence in bases 2, 3, 5, as `radical_inverse` in
    src/audit/scene.rs computes them: the same floating-point operations in the same order (a
    finished index adds exact zeros), so the coordinates match bit for bit."""
    import numpy as np

    pts = np.empty((n, dim))
    for axis, base in enumerate((2, 3, 5)[:dim]):
        i = np.arange(1, n + 1, dtype=np.uint64)
        inv = 1.0 / base
        f = inv
        r = np.zeros(n)
        while i.any():
            r += f * (i % np.uint64(base)).astype(np.float64)
            i //= np.uint64(base)
            f *= inv
        pts[:, axis] = r
    return pts


# Franke's function as a sum of c · Π_axis exp(p t² + q t + r), t = 9 x_axis; 3-D takes the z
# factor like the y factor (src/audit/scene.rs `TestFunction::Franke`).
FRANKE_TERMS = [
    (0.75, (-0.25, 1.0, -1.0), (-0.25, 1.0, -1.0)),
    (0.75, (-1.0 / 49.0, -2.0 / 49.0, -1.0 / 49.0), (0.0, -0.1, -0.1)),
    (0.5, (-0.25, 3.5, -12.25), (-0.25, 1.5, -2.25)),
    (-0.2, (-1.0, 8.0, -16.0), (-1.0, 14.0, -49.0)),
]


def franke(x, alpha):
    """D^alpha of Franke's function at the rows of x (alpha: derivative order per axis, ≤ 2)."""
    import numpy as np

    dim = x.shape[1]
    total = np.zeros(len(x))
    for c, ax, ay in FRANKE_TERMS:
        term = np.full(len(x), c)
        for axis, (p, q, r) in enumerate((ax, ay, ay)[:dim]):
            t = 9.0 * x[:, axis]
            g = np.exp(p * t * t + q * t + r)
            dq = 2.0 * p * t + q  # g' = Q' g, g'' = (Q'² + 2p) g
            factor = {0: g, 1: dq * g, 2: (dq * dq + 2.0 * p) * g}[alpha[axis]]
            term *= factor * 9.0 ** alpha[axis]
        total += term
    return total


def exact(x):
    """f, ∂f/∂x and the Laplacian, exactly."""
    dim = x.shape[1]
    unit = lambda axis, m: tuple(m if a == axis else 0 for a in range(dim))
    lap = sum(franke(x, unit(axis, 2)) for axis in range(dim))
    return franke(x, (0,) * dim), franke(x, unit(0, 1)), lap


def rms(a, b):
    import numpy as np

    return float(np.sqrt(np.mean((a - b) ** 2)))


# ---------------------------------------------------------------------------------------------
# Compadre

_kokkos = None


def kokkos():
    """Kokkos is initialised once per process and must outlive every GMLS object."""
    global _kokkos
    if _kokkos is None:
        import pycompadre

        _kokkos = pycompadre.KokkosParser()
    return _kokkos


def compadre_run(x, f, order):
    """One Compadre pass over the targets x (= the sources): times in seconds per phase, the
    results and the neighbour counts."""
    import numpy as np
    import pycompadre

    kokkos()
    dim = x.shape[1]
    ops = pycompadre.TargetOperation
    t = {}
    t0 = time.perf_counter()
    gmls = pycompadre.GMLS(order, dim, "QR", "STANDARD")
    helper = pycompadre.ParticleHelper(gmls)
    helper.generateKDTree(x)
    t1 = time.perf_counter()
    helper.generateNeighborListsFromKNNSearchAndSet(x, order, dim, EPSILON_MULTIPLIER)
    t2 = time.perf_counter()
    gmls.addTargets([ops.ScalarPointEvaluation, ops.GradientOfScalarPointEvaluation,
                     ops.LaplacianOfScalarPointEvaluation])
    gmls.generateAlphas(1, False)
    t3 = time.perf_counter()
    value = helper.applyStencil(f, ops.ScalarPointEvaluation)
    t4 = time.perf_counter()
    grad = helper.applyStencil(f, ops.GradientOfScalarPointEvaluation)
    t5 = time.perf_counter()
    lap = helper.applyStencil(f, ops.LaplacianOfScalarPointEvaluation)
    t6 = time.perf_counter()
    t = {"tree": t1 - t0, "search": t2 - t1, "weights": t3 - t2, "apply_f": t4 - t3,
         "apply_grad": t5 - t4, "apply_lap": t6 - t5, "total": t6 - t0}
    nl = helper.getNeighborLists()
    counts = (nl.getTotalNeighborsOverAllLists() / len(x), nl.getMaxNumNeighbors())
    results = (np.asarray(value).copy(), np.asarray(grad)[:, 0].copy(), np.asarray(lap).copy())
    # Kokkos views inside these must be freed while Kokkos is still alive.
    del nl, helper, gmls
    return t, results, counts


def compadre_worker(particles, out, order):
    """The whole-process run of Compadre: read P.csv, approximate, write O.csv (x.., f, f_x,
    f_y[, f_z], lap). Reports its own phase times on stdout for the breakdown."""
    t0 = time.perf_counter()
    import numpy as np
    import pycompadre  # its import and Kokkos' start are part of what a user pays

    kokkos()
    t1 = time.perf_counter()
    with open(particles) as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(particles, delimiter=",", skiprows=1)
    dim = sum(1 for n in names if n in ("x", "y", "z"))
    x = np.ascontiguousarray(data[:, :dim])
    f = np.ascontiguousarray(data[:, names.index("f")])
    t2 = time.perf_counter()
    ops = pycompadre.TargetOperation
    gmls = pycompadre.GMLS(order, dim, "QR", "STANDARD")
    helper = pycompadre.ParticleHelper(gmls)
    helper.generateKDTree(x)
    helper.generateNeighborListsFromKNNSearchAndSet(x, order, dim, EPSILON_MULTIPLIER)
    gmls.addTargets([ops.ScalarPointEvaluation, ops.GradientOfScalarPointEvaluation,
                     ops.LaplacianOfScalarPointEvaluation])
    gmls.generateAlphas(1, False)
    value = helper.applyStencil(f, ops.ScalarPointEvaluation)
    grad = helper.applyStencil(f, ops.GradientOfScalarPointEvaluation)
    lap = helper.applyStencil(f, ops.LaplacianOfScalarPointEvaluation)
    table = np.column_stack([x, value, grad, lap])
    del helper, gmls
    t3 = time.perf_counter()
    header = ",".join(["x", "y", "z"][:dim] + ["f"] + [f"f_{a}" for a in "xyz"[:dim]] + ["lap"])
    # %.17g: enough digits to round-trip, like ksph's shortest round-trip output.
    np.savetxt(out, table, delimiter=",", header=header, comments="", fmt="%.17g")
    t4 = time.perf_counter()
    print(json.dumps({"import": t1 - t0, "read": t2 - t1, "compute": t3 - t2, "write": t4 - t3}))


# ---------------------------------------------------------------------------------------------
# ksph

def build_ksph():
    subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "ksph-cli", "--bin", "ksph"],
                   cwd=REPO, check=True)
    subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "ksph-studies", "--example", "pipeline"],
                   cwd=REPO, check=True)


def ksph_in_memory(dim, n, order, reps, points_csv):
    """studies/pipeline.rs: its RESULT lines (one per repetition); also writes the scene."""
    out = subprocess.run([str(PIPELINE), str(dim), str(n), str(order), str(H_OVER_DX), "gaussian",
                          "--reps", str(reps), "--points", str(points_csv)],
                         check=True, capture_output=True, text=True).stdout
    return [json.loads(line[len("RESULT "):]) for line in out.splitlines() if line.startswith("RESULT ")]


def read_ksph_output(path, dim):
    """f, f_x and the Laplacian from `ksph approx` output (empty cells of failed targets → nan)."""
    import numpy as np

    data = np.genfromtxt(path, delimiter=",", names=True, dtype=float)
    lap = sum(data["f_" + a + a] for a in "xyz"[:dim])
    return data["f"], data["f_x"], lap


def wall(cmd):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return time.perf_counter() - t0


# ---------------------------------------------------------------------------------------------

def run_case(dim, side, order, reps, workdir):
    import numpy as np

    n = side ** dim
    name = f"{dim}-D {side}^{dim} k={order}"
    print(f"== {name}", file=sys.stderr, flush=True)
    pcsv = workdir / f"particles_d{dim}_n{n}.csv"

    ks = ksph_in_memory(dim, n, order, reps, pcsv)

    # The same points: ours against the ones ksph wrote (shortest round-trip, so exact).
    x = halton(n, dim)
    data = np.loadtxt(pcsv, delimiter=",", skiprows=1)
    assert np.array_equal(x, data[:, :dim]), "Halton points differ from ksph's"
    # Contiguous: pycompadre's binding reads a strided column view as if it were contiguous
    # (silently wrong answers), so every array handed to it is copied into place first.
    f = np.ascontiguousarray(data[:, dim + 1])
    f_exact, fx_exact, lap_exact = exact(x)
    assert np.max(np.abs(f - f_exact)) <= 1e-14, "Franke's function differs from ksph's"

    cp_times, cp_res, cp_counts = [], None, None
    for _ in range(reps):
        t, cp_res, cp_counts = compadre_run(x, f, order)
        cp_times.append(t)
    cp_err = [rms(a, b) for a, b in zip(cp_res, (f_exact, fx_exact, lap_exact))]

    # Whole processes on the same CSV file.
    kcsv, ccsv = workdir / "ksph_out.csv", workdir / "compadre_out.csv"
    h = H_OVER_DX * n ** (-1.0 / dim)
    ksph_cmd = [str(KSPH), "approx", "--particles", str(pcsv), "--order", str(order),
                "--kernel", "gaussian", "--h", repr(h), "--out", str(kcsv)]
    cp_cmd = [sys.executable, str(pathlib.Path(__file__).resolve()), "--worker", str(pcsv), str(ccsv),
              str(order)]
    ksph_wall, cp_wall, cp_inside = [], [], []
    for _ in range(reps):
        # Alternated, so that a slow spell of the shared machine falls on both.
        ksph_wall.append(wall(ksph_cmd))
        t0 = time.perf_counter()
        out = subprocess.run(cp_cmd, check=True, capture_output=True, text=True).stdout
        cp_wall.append(time.perf_counter() - t0)
        cp_inside.append(json.loads(out.strip().splitlines()[-1]))
    k_file = read_ksph_output(kcsv, dim)
    c_file = np.loadtxt(ccsv, delimiter=",", skiprows=1)
    k_file_err = [rms(a, b) for a, b in zip(k_file, (f_exact, fx_exact, lap_exact))]
    c_file_err = [rms(c_file[:, dim + j], e) for j, e in
                  zip((0, 1, 1 + dim), (f_exact, fx_exact, lap_exact))]
    # The files must carry the same answers as the in-memory runs.
    ks_err = [ks[-1]["rms_f"], ks[-1]["rms_fx"], ks[-1]["rms_lap"]]
    assert np.allclose(k_file_err, ks_err, rtol=1e-6), (k_file_err, ks_err)
    assert np.allclose(c_file_err, cp_err, rtol=1e-6), (c_file_err, cp_err)

    med = statistics.median
    return {
        "name": name, "n": n, "dim": dim, "order": order,
        "ksph": {"particle_set": med(r["particle_set_s"] for r in ks),
                 "evaluate": med(r["evaluate_s"] for r in ks),
                 "total": med(r["total_s"] for r in ks),
                 "err": [ks[-1]["rms_f"], ks[-1]["rms_fx"], ks[-1]["rms_lap"]],
                 "nb": (ks[-1]["neighbours_mean"], ks[-1]["neighbours_max"]), "ok": ks[-1]["ok"]},
        "compadre": {k: med(t[k] for t in cp_times) for k in cp_times[0]} | {"err": cp_err, "nb": cp_counts},
        "whole": {"ksph": med(ksph_wall), "compadre": med(cp_wall),
                  "compadre_inside": {k: med(c[k] for c in cp_inside) for k in cp_inside[0]}},
    }


def machine():
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    flags = next((l for l in open("/proc/cpuinfo") if l.startswith("flags")), "")
    simd = "AVX-512" if " avx512f" in flags else ("AVX2" if " avx2" in flags else "no AVX2")
    return f"{cpu} ({simd}), nproc {os.cpu_count()}"


def table(cases, reps):
    import pycompadre

    us = lambda s, n: f"{s / n * 1e6:.2f}"
    commit = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=REPO, capture_output=True,
                            text=True).stdout.strip()
    lines = [
        "# ksph beside Compadre",
        "",
        f"Machine: {machine()}. Date: {datetime.datetime.now().astimezone():%Y-%m-%d %H:%M %Z}. "
        f"ksph {commit}; pycompadre {pycompadre.__version__} built from source with -Ofast -march=native "
        f"(NOMINSIZE, Release, no MPI). One thread (OMP_NUM_THREADS=1, RAYON_NUM_THREADS=1); medians "
        f"of {reps} repetitions, both measured in the same run. Targets = particles; Halton points, "
        f"Franke's function. ksph: Gaussian, h = {H_OVER_DX} Δx. Compadre: QR, kNN-then-radius search, "
        f"epsilon multiplier {EPSILON_MULTIPLIER}, default weighting.",
        "",
        "## In memory, µs per target",
        "",
        "| case | ksph particle set + index | ksph evaluate (search, assembly, solve, all derivatives ≤ k) "
        "| **ksph total** | Compadre kd-tree | Compadre neighbour search | Compadre weights (f, ∇f, Δf) "
        "| apply f | apply ∇f | apply Δf | **Compadre total** | Compadre / ksph |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        k, p, n = c["ksph"], c["compadre"], c["n"]
        lines.append(
            f"| {c['name']} | {us(k['particle_set'], n)} | {us(k['evaluate'], n)} | **{us(k['total'], n)}** "
            f"| {us(p['tree'], n)} | {us(p['search'], n)} | {us(p['weights'], n)} | {us(p['apply_f'], n)} "
            f"| {us(p['apply_grad'], n)} | {us(p['apply_lap'], n)} | **{us(p['total'], n)}** "
            f"| {p['total'] / k['total']:.1f}× |")
    lines += [
        "",
        "## Whole process, reading and writing CSV, µs per target (wall clock)",
        "",
        "| case | ksph approx | Compadre (Python) | Compadre / ksph | Compadre inside: import + Kokkos / read / compute / write |",
        "|---|---|---|---|---|",
    ]
    for c in cases:
        w, n = c["whole"], c["n"]
        i = w["compadre_inside"]
        lines.append(
            f"| {c['name']} | {us(w['ksph'], n)} | {us(w['compadre'], n)} | {w['compadre'] / w['ksph']:.1f}× "
            f"| {us(i['import'], n)} / {us(i['read'], n)} / {us(i['compute'], n)} / {us(i['write'], n)} |")
    lines += [
        "",
        "## Accuracy (RMS error over all targets) and neighbours",
        "",
        "| case | ksph f | ksph ∂f/∂x | ksph Δf | Compadre f | Compadre ∂f/∂x | Compadre Δf "
        "| neighbours ksph mean / max | neighbours Compadre mean / max |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        k, p = c["ksph"], c["compadre"]
        e = lambda v: "—" if v is None else f"{v:.2e}"
        lines.append(
            f"| {c['name']} | {' | '.join(e(v) for v in k['err'])} | {' | '.join(e(v) for v in p['err'])} "
            f"| {k['nb'][0]:.1f} / {k['nb'][1]} | {p['nb'][0]:.1f} / {p['nb'][1]} |")
    lines += [
        "",
        "What is timed. ksph in memory (studies/pipeline.rs): *particle set* is `ParticleSet::new` "
        "with volumes (validation; its k-d tree is built on first use, which one fixed h never "
        "needs); *evaluate* is `Approximator::new` + `evaluate` (cell list, neighbour search, assembly, solve and applying to the field, all derivatives up "
        "to order k). Compadre in memory: *kd-tree* is GMLS + ParticleHelper + `generateKDTree`; "
        "*search* is `generateNeighborListsFromKNNSearchAndSet`; *weights* is `addTargets` + "
        "`generateAlphas` for value, gradient and Laplacian; *apply* is `applyStencil` per operator. "
        "Totals are medians of per-repetition totals (so not exactly the sum of the phase medians). "
        "Whole process: wall clock of the whole command from this script, process start to exit: "
        "`ksph approx --particles P.csv --order K --kernel gaussian --h H --out O.csv` (reads x, y[, z], "
        "vol, f; writes every derivative up to k, rcond and status); Compadre: a fresh Python process "
        "that imports numpy and pycompadre, initialises Kokkos, reads the same P.csv with "
        "`numpy.loadtxt`, does the work above and writes x, f, ∇f, Δf with `numpy.savetxt`.",
        "",
    ]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=5, help="repetitions per measurement (median; ≥ 3)")
    ap.add_argument("--quick", action="store_true", help="small scenes, to check the plumbing")
    ap.add_argument("--cases", default="2:2,2:3,3:2", help="DIM:ORDER list (default 2:2,2:3,3:2)")
    ap.add_argument("--worker", nargs=3, metavar=("P.csv", "O.csv", "ORDER"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        compadre_worker(args.worker[0], args.worker[1], int(args.worker[2]))
        return
    if not in_venv():
        enter_venv()
    build_ksph()
    sides = {2: 48, 3: 12} if args.quick else {2: 256, 3: 32}
    cases = []
    with tempfile.TemporaryDirectory(prefix="ksph-peers-") as tmp:
        for spec in args.cases.split(","):
            dim, order = map(int, spec.split(":"))
            cases.append(run_case(dim, sides[dim], order, max(args.reps, 1), pathlib.Path(tmp)))
    text = table(cases, args.reps)
    print(text)
    if not args.quick:
        (HERE / "results.md").write_text(text)
        print(f"written to {HERE / 'results.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
