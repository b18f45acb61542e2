#!/usr/bin/env bash
# Sets up, builds and runs every adaptune test (what CI runs): the suite on the Release build, then the
# same suite under AddressSanitizer + UndefinedBehaviorSanitizer (LeakSanitizer included) in build-asan/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh "$@"
ctest --test-dir build --output-on-failure -j "$(nproc)"
scripts/setup.sh --no-install --sanitize --build-dir build-asan
ctest --test-dir build-asan --output-on-failure -j "$(nproc)"
