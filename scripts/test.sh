#!/usr/bin/env bash
# Sets up, builds and runs every adaptune test (what CI runs): the suite on the Release build, the same
# suite under AddressSanitizer + UndefinedBehaviorSanitizer (LeakSanitizer included) in build-asan/
# (clang), and a bounded run (5 s each) of the libFuzzer targets built from those same objects
# (scripts/fuzz.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
stage() { echo "test.sh: $1 done at ${SECONDS} s"; }  # where the time goes, in the log
scripts/setup.sh "$@"
stage "Release build"
ctest --test-dir build --output-on-failure -j "$(nproc)"
stage "Release tests"
scripts/setup.sh --no-install --sanitize --build-dir build-asan
stage "checking build"
ctest --test-dir build-asan --output-on-failure -j "$(nproc)"
stage "checking tests"
scripts/fuzz.sh --build-dir build-asan 5
stage "fuzz targets"
