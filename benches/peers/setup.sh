#!/usr/bin/env bash
# Installs pycompadre 1.7.6 into benches/peers/.venv at its fastest build:
# built from source, its nanobind module without -Os (NOMINSIZE), -Ofast -march=native, no MPI.
# The plain wheel is slower (its binding, which holds the neighbour search and the operator
# application, is compiled for size), so a comparison against it would flatter ksph.
# Idempotent: does nothing if the venv already imports pycompadre 1.7.6.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
version=1.7.6
python="${PYTHON:-python3.11}"

if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c "import pycompadre, sys; sys.exit(pycompadre.__version__ != '$version')" 2>/dev/null; then
    echo "pycompadre $version already installed in $venv"
    exit 0
fi

"$python" -m venv "$venv"
pip=("$venv/bin/python" -m pip --disable-pip-version-check)
"${pip[@]}" install --quiet --upgrade pip
# The build's own needs (its pyproject's build-system list) go into the venv itself, so that the
# build below can run without isolation and its cmake is the one from PyPI; numpy is also what
# the peer script uses.
"${pip[@]}" install --quiet "cmake>=3.24" "numpy>=2.1" nanobind "setuptools>=61.0" packaging wheel

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# Only pycompadre itself as source: `--no-binary :all:` would also build its build dependencies
# (numpy, cmake, ...) from source just to prepare its metadata, which takes far longer.
"${pip[@]}" download --quiet --no-deps --no-binary pycompadre -d "$work" "pycompadre==$version"
tar -xzf "$work"/pycompadre-"$version".tar.gz -C "$work"
src="$work/pycompadre-$version"

# The binding is built with nanobind's default MINSIZE (-Os); NOMINSIZE lets -Ofast apply to it.
if ! grep -q 'nanobind_add_module(_pycompadre NOMINSIZE' "$src/CMakeLists.txt"; then
    sed -i 's/nanobind_add_module(_pycompadre/nanobind_add_module(_pycompadre NOMINSIZE/' "$src/CMakeLists.txt"
fi
grep -q 'nanobind_add_module(_pycompadre NOMINSIZE' "$src/CMakeLists.txt" \
    || { echo "could not add NOMINSIZE to nanobind_add_module in $src/CMakeLists.txt" >&2; exit 1; }

cat > "$work/fast.cmake" <<'OPTS'
CMAKE_CXX_FLAGS=' -Ofast -funroll-loops -march=native -mtune=native '
Compadre_USE_MPI:BOOL=OFF
OPTS

echo "building pycompadre $version from source (about 2.5 minutes on 2 cores)..."
CMAKE_BUILD_TYPE=Release CMAKE_CONFIG_FILE="$work/fast.cmake" PATH="$venv/bin:$PATH" \
    "${pip[@]}" install --no-build-isolation "$src"
"$venv/bin/python" -c "import pycompadre; print('pycompadre', pycompadre.__version__, 'installed')"

# The binding's recorded compile flags must show the fast options and no -Os: a silent fallback
# to the plain build would make every comparison flatter ksph.
flags="$("$venv/bin/python" -c "import pycompadre, pathlib; print(pathlib.Path(pycompadre.__file__).with_name('compile_flags.txt').read_text())" | grep '^CXX_FLAGS')"
echo "binding $flags"
case "$flags" in
    *-Os*) echo "the binding was built with -Os: NOMINSIZE did not take" >&2; exit 1 ;;
    *"-Ofast -funroll-loops -march=native -mtune=native"*) ;;
    *) echo "the binding was not built with the fast flags" >&2; exit 1 ;;
esac
