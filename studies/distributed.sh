#!/usr/bin/env bash
# The distributed study (docs/distributed.md): a uniform 3-D scene of N particles (default 10⁶),
# evaluated at order 2 with one fixed h (about 74 neighbours), by one process on one core, by one
# process on every core, and by `mpirun -np P` for P = 1 and 2 (one rayon thread per rank).
# Prints each run's wall time, the throughput against the one-core process, the time split
# (read, decomposition, exchange, evaluate, write: the slowest rank's per phase), each rank's
# owned particles, ghosts, ghost fraction and bytes exchanged, and checks that every output file
# is byte for byte the one-core process's.
#
#   studies/distributed.sh [N] [P...]        e.g. studies/distributed.sh 1000000 1 2
#
# Run it on a quiet machine: the figures are wall times.
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-1000000}
shift || true
if [ $# -gt 0 ]; then ranks=("$@"); else ranks=(1 2); fi

cargo build --release --locked -p ksph-cli --features mpi
bin="$PWD/target/release/ksph"
dir="$PWD/target/distributed-study"
mkdir -p "$dir"
scene="$dir/scene-$n.csv"
# Mean spacing 1/∛N; h = 1.3 spacings (Wendland C4 support 2h: about 74 neighbours).
h=$(python3 -c "print(repr(1.3 / $n ** (1 / 3)))")
if [ ! -s "$scene" ]; then
  python3 - "$n" "$scene" <<'EOF'
import math, random, sys
n, path = int(sys.argv[1]), sys.argv[2]
rng = random.Random(20261220)
with open(path, "w") as f:
    f.write("x,y,z,f\n")
    for _ in range(n):
        x, y, z = rng.random(), rng.random(), rng.random()
        f.write(f"{x!r},{y!r},{z!r},{math.sin(3 * x) + y * z!r}\n")
EOF
fi
args=(approx --particles "$scene" --kernel wendland-c4 --order 2 --h "$h")

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); $(date -u +%Y-%m-%dT%H:%MZ)"
echo "scene: $n particles, uniform in the unit cube, h = $h"

wall() { # label, command...: runs it, prints its wall time and stderr, leaves the time in $took
  local label=$1
  shift
  local t0 t1
  t0=$(date +%s.%N)
  KSPH_TIMINGS=1 "$@" 2>"$dir/stderr.txt"
  t1=$(date +%s.%N)
  took=$(python3 -c "print(f'{$t1 - $t0:.3f}')")
  # The phases' sum (the slowest rank's per phase under MPI): the run without process start-up,
  # MPI_Init and the launcher.
  phases=$(python3 - "$dir/stderr.txt" <<'EOF2'
import re, sys
line = next(l for l in open(sys.argv[1]) if "timings" in l)
phases = line.split(";")[0].split(":", 2)[-1]
total = sum(float(x) for x in re.findall(r"([0-9.]+) s\b", phases))
print(f"{total:.3f}")
EOF2
)
  echo
  echo "== $label: $took s wall, $phases s in its phases"
  grep -v '^note:' "$dir/stderr.txt" || true
}

wall "one process, one core (RAYON_NUM_THREADS=1)" env RAYON_NUM_THREADS=1 "$bin" "${args[@]}" --out "$dir/single.csv"
base=$took
base_phases=$phases
ratio() { python3 -c "print(f'throughput: {$base / $took:.2f} x the one-core process (wall), {$base_phases / $phases:.2f} x (phases)')"; }
wall "one process, every core" "$bin" "${args[@]}" --out "$dir/threads.csv"
ratio
cmp "$dir/single.csv" "$dir/threads.csv" && echo "output: identical to the one-core process's"
for p in "${ranks[@]}"; do
  wall "mpirun -np $p" timeout 3600 mpirun --allow-run-as-root --oversubscribe --bind-to core -np "$p" \
    "$bin" "${args[@]}" --out "$dir/mpi$p.csv"
  ratio
  cmp "$dir/single.csv" "$dir/mpi$p.csv" && echo "output: identical to the one-core process's"
done
