#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (build-fuzz/) and runs each for a bounded time from its seed
# corpus (fuzz/corpus/TARGET). New inputs go to a temporary folder; a crash prints its input as base64.
#   scripts/fuzz.sh [--build-dir DIR] [SECONDS_PER_TARGET]
# (the test command uses `--build-dir build-asan 5`: the targets of the checking build, see
# scripts/setup.sh --sanitize; without --build-dir they are built alone in build-fuzz/; a longer run:
# scripts/fuzz.sh 600)
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-fuzz
if [ "${1:-}" = --build-dir ]; then
  build=$2
  shift 2
fi
seconds=${1:-10}
targets=(region_toml scenario_toml frequency_json time_history_csv trajectory_csv ilc_reply evaluator_region evaluator_reply import_json rule_file)
if [ "$build" = build-fuzz ]; then
  cmake -S . -B build-fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DADAPTUNE_FUZZ=ON -DADAPTUNE_BUILD_TESTS=OFF -DADAPTUNE_BUILD_BENCH=OFF >/dev/null
fi
cmake --build "$build" -j "$(nproc)" --target "${targets[@]/%/_fuzz}" >/dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
passed=0
failed=0
for t in "${targets[@]}"; do
  mkdir -p "$work/$t"
  extra=()
  # CLIPS 6.30 (Debian's libclips) leaks a few hundred bytes when its parser recovers from some syntax
  # errors (found by this fuzzer; the input is fuzz/corpus/rule_file/regression-clips-parse-error-leak.clp).
  # That is inside the library, so leak detection is off for this target; memory errors still fail it.
  asan=${ASAN_OPTIONS:-}
  if [ "$t" = rule_file ]; then
    extra=(-detect_leaks=0)
    asan=detect_leaks=0
  fi
  if ASAN_OPTIONS=$asan "$build/fuzz/${t}_fuzz" "$work/$t" "fuzz/corpus/$t" -max_total_time="$seconds" -rss_limit_mb=2048 \
       -artifact_prefix="$work/$t-" "${extra[@]}" >"$work/$t.log" 2>&1; then
    echo "PASS fuzz $t: $(grep -o 'Done [0-9]* runs in [0-9]* second(s)' "$work/$t.log" | tail -n 1)"
    passed=$((passed + 1))
  else
    echo "FAIL fuzz $t"
    tail -n 40 "$work/$t.log"
    for crash in "$work/$t"-*; do
      [ -f "$crash" ] && { echo "input ($crash), base64:"; base64 "$crash"; }
    done
    failed=$((failed + 1))
  fi
done
echo "fuzz: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
