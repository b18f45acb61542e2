#!/usr/bin/env bash
# Sets up, builds and runs every adaptune test (what CI runs).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh "$@"
ctest --test-dir build --output-on-failure -j "$(nproc)"
