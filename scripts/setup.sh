#!/usr/bin/env bash
# Installs adaptune's dependencies from Debian packages and builds it into build/.
# Usage: scripts/setup.sh [--no-install] [--build-dir DIR] [--sanitize]
#   --sanitize: the checking build (clang, ASan + UBSan, the fuzz targets), as scripts/test.sh uses it
set -euo pipefail
cd "$(dirname "$0")/.."

install=1
build_dir=build
cmake_extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --no-install) install=0 ;;
    --build-dir) build_dir="$2"; shift ;;
    # The checking build: clang, ASan + UBSan, and the libFuzzer targets from the same objects
    # (one build instead of two; scripts/fuzz.sh --build-dir runs them).
    --sanitize) cmake_extra+=(-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DADAPTUNE_SANITIZE=ON
                              -DADAPTUNE_FUZZ=ON -DADAPTUNE_BUILD_BENCH=OFF) ;;
    *) echo "setup.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
  shift
done

packages=(
  cmake g++ make pkg-config
  libeigen3-dev            # linear algebra, matrix exponential (unsupported/MatrixFunctions)
  libsundials-dev          # CVODE
  libboost-graph-dev       # topological sort, strong components of the block diagram
  libclips-dev             # the rule engine (6.30)
  libsqlite3-dev           # the knowledge database
  libpq-dev                # PostgreSQL knowledge bases shared by many machines (--db postgresql://...)
  postgresql               # the throwaway server the PostgreSQL tests start (tests/pg_server.sh)
  libtomlplusplus-dev      # region / scenario files
  nlohmann-json3-dev       # --json documents, process protocol
  libcli11-dev             # command line
  libgtest-dev libgmock-dev libbenchmark-dev
  libnlopt-cxx-dev         # bench/optimizer_comparison: NLopt's derivative-free methods
  clang libclang-rt-14-dev # scripts/fuzz.sh: libFuzzer targets
  python3-numpy            # the Python module's arrays; bench/numpy_loop.py
  pybind11-dev python3-dev # the Python module (python/, docs/python.md)
  python3-pytest           # its tests (tests/python)
  python3-scipy            # examples/python/tune_pid_scipy.py: a plant simulated by scipy.signal
  python3-matplotlib       # examples/python/learning_curve.py (optional there: skipped when absent)
)

if [ "$install" = 1 ]; then
  missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    sudo_cmd=()
    [ "$(id -u)" = 0 ] || sudo_cmd=(sudo)
    "${sudo_cmd[@]}" apt-get update
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y --no-install-recommends "${missing[@]}"
  fi
fi

cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "${cmake_extra[@]}" >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
