#!/usr/bin/env bash
# The reliability drill (ctest runs it; TESTING.md keeps its figures): faults thrown at the built binary,
# about a minute in all. For each family it prints how many tries were made, how many ended as they must
# (survived), how many lost or damaged something (lost) and how many outlived their time limit (hung).
#   kill-builtin    kill -9 at a random moment of a learning session on the built-in region, then
#                   `learn --resume N`: the frame must equal an uninterrupted session's, the file intact
#   kill-evaluator  the same with a slow external evaluator, resumed by id alone
#   writers         4 writers at once on a new knowledge base, 10 rounds: all succeed
#   full-disk       the file size limit (RLIMIT_FSIZE) reached mid-session: a clean error, the file intact,
#                   then resumed to the uninterrupted result
#   output-paths    a device node, a FIFO, a symlink and a directory as --plot: none replaced
#   processes       an evaluator that closes its output, one that leaves a child behind, one that floods
#                   a line: each a failed trial with its reason, in time, nothing left running
# Usage: tests/drill.sh ADAPTUNE_BINARY [SEED]
# ADAPTUNE_DRILL_QUICK=1 (the checking build, where each run is some twenty times slower): the same
# families with fewer tries of the repeated ones (6 kills of a session, 3 of an evaluator, 4 rounds of
# writers), so that the sanitizers still see every fault path.
set -uo pipefail
A="$(realpath "${1:?usage: drill.sh ADAPTUNE_BINARY [SEED]}")"
kills=20 evaluator_kills=8 writer_rounds=10
if [ "${ADAPTUNE_DRILL_QUICK:-0}" = 1 ]; then kills=6 evaluator_kills=3 writer_rounds=4; fi
RANDOM=${2:-20261216}
here="$(cd "$(dirname "$0")" && pwd)"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"

declare -A tried survived lost hung cut
family_order=()
record() {  # family outcome(survived|lost|hung) [detail]
  local f=$1 o=$2
  if [ -z "${tried[$f]+x}" ]; then
    tried[$f]=0; survived[$f]=0; lost[$f]=0; hung[$f]=0; cut[$f]=0; family_order+=("$f")
  fi
  tried[$f]=$((tried[$f] + 1))
  case $o in
    survived) survived[$f]=$((survived[$f] + 1)) ;;
    lost) lost[$f]=$((lost[$f] + 1)); echo "drill: $f: LOST: ${3:-}" >&2 ;;
    hung) hung[$f]=$((hung[$f] + 1)); echo "drill: $f: HUNG: ${3:-}" >&2 ;;
  esac
}
# Runs a command under a time limit; 124 means it hung.
limited() { timeout -k 5 "$@"; }
optimal() { sed -n '/"optimal"/,/"sensitivity"/p' "$1" | grep -v sensitivity; }
sleep_random() {  # up to $1 ms
  local ms=$((RANDOM % $1))
  sleep "$(printf '%d.%03d' $((ms / 1000)) $((ms % 1000)))"
}

# ---- kill -9 mid-session, then resume --------------------------------------------------------------
kill_and_resume() {  # family window_ms region_args...
  local family=$1 window=$2; shift 2
  local db="$family-$RANDOM.sqlite"
  "$A" --db "$db" learn "$@" --quiet >/dev/null 2>&1 &
  local pid=$!
  sleep_random "$window"
  kill -9 "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  if [ ! -f "$db" ]; then record "$family" survived; return; fi  # killed before it began
  local check
  check=$(limited 30 "$A" --db "$db" query check 2>&1)
  if [ $? -ne 0 ]; then record "$family" lost "integrity: $check"; return; fi
  local status
  status=$("$A" --db "$db" query sessions --json | grep -o '"status": "[a-z]*"' | head -1)
  if [ -z "$status" ]; then record "$family" survived; return; fi  # killed before a session began
  if [ "$status" != '"status": "finished"' ]; then
    [ -z "${cut[$family]+x}" ] && cut[$family]=0
    cut[$family]=$((cut[$family] + 1))  # the kill landed mid-session
    if [ $((RANDOM % 2)) = 0 ]; then
      # Half the time the resumed session is killed too.
      "$A" --db "$db" learn --resume 1 --quiet >/dev/null 2>&1 &
      pid=$!
      sleep_random "$window"
      kill -9 "$pid" 2>/dev/null
      wait "$pid" 2>/dev/null
    fi
    status=$("$A" --db "$db" query sessions --json | grep -o '"status": "[a-z]*"' | head -1)
  fi
  if [ "$status" != '"status": "finished"' ]; then
    limited 60 "$A" --db "$db" learn --resume 1 --quiet --json >resumed.json 2>resumed.err
    local rc=$?
    if [ $rc -eq 124 ]; then record "$family" hung "resume"; return; fi
    if [ $rc -ne 0 ]; then record "$family" lost "resume exit $rc: $(cat resumed.err)"; return; fi
  else
    "$A" --db "$db" query frames --json >/dev/null
  fi
  # The frame, whichever way it was reached, equals the uninterrupted one.
  "$A" --db "$db" query frame 1 --json | grep -A6 '"optimal"' | grep -A4 params >frame.txt
  if ! diff -q frame.txt "reference-$family.txt" >/dev/null; then
    record "$family" lost "frame differs from the uninterrupted session"; return
  fi
  local frames
  frames=$("$A" --db "$db" query frames --json | grep -c '"id"')
  if [ "$frames" -ne 1 ]; then record "$family" lost "$frames frames"; return; fi
  record "$family" survived
}

reference() {  # family region_args...
  local family=$1; shift
  "$A" --db "reference-$family.sqlite" learn "$@" --quiet >/dev/null 2>&1
  "$A" --db "reference-$family.sqlite" query frame 1 --json | grep -A6 '"optimal"' | grep -A4 params \
    >"reference-$family.txt"
}

reference kill-builtin --max-evals 200
for _ in $(seq "$kills"); do kill_and_resume kill-builtin 200 --max-evals 200; done

cat >slow.toml <<EOF
name = "slow-rig"
[parameters]
kp = 1.0
[evaluator]
command = "MODE=slow SLEEP=0.01 exec sh $here/evaluators/misbehaving.sh"
timeout_s = 10
[performance.weights]
rms = 1.0
me = 0.0
st = 0.0
EOF
reference kill-evaluator --region slow.toml
for _ in $(seq "$evaluator_kills"); do kill_and_resume kill-evaluator 900 --region slow.toml; done

# ---- concurrent writers on a new knowledge base -----------------------------------------------------
for round in $(seq "$writer_rounds"); do
  db="race-$round.sqlite"
  pids=()
  for _ in 1 2 3 4; do
    limited 60 "$A" --db "$db" simulate --record >/dev/null 2>>"race-$round.err" &
    pids+=($!)
  done
  failed=0
  for p in "${pids[@]}"; do wait "$p" || failed=$((failed + 1)); done
  n=$("$A" --db "$db" query sessions --json 2>/dev/null | grep -c '"learner"')
  if [ "$failed" -ne 0 ] || [ "$n" -ne 4 ]; then
    record writers lost "round $round: $failed failed, $n sessions: $(cat "race-$round.err")"
  else
    record writers survived
  fi
done

# ---- a full disk (the file size limit) mid-session --------------------------------------------------
for limit_kb in 40 56 72 96 128 192; do
  db="full-$limit_kb.sqlite"
  # SIGXFSZ ignored: a write past the limit fails with EFBIG, as on a full disk.
  (trap '' XFSZ; ulimit -f "$limit_kb"; exec "$A" --db "$db" learn --max-evals 200 --quiet) \
    >/dev/null 2>"full-$limit_kb.err"
  rc=$?
  if [ $rc -eq 0 ]; then record full-disk survived; continue; fi  # fitted within the limit
  if [ $rc -ne 1 ] && [ $rc -ne 2 ]; then
    record full-disk lost "exit $rc: $(cat "full-$limit_kb.err")"; continue
  fi
  if [ ! -f "$db" ]; then record full-disk survived; continue; fi
  if ! "$A" --db "$db" query check >/dev/null 2>&1; then
    record full-disk lost "integrity after the limit"; continue
  fi
  if "$A" --db "$db" query sessions --json | grep -q '"learner"'; then
    "$A" --db "$db" learn --resume 1 --quiet >/dev/null 2>"full-$limit_kb.resume" || {
      record full-disk lost "resume: $(cat "full-$limit_kb.resume")"; continue; }
    "$A" --db "$db" query frame 1 --json | grep -A6 '"optimal"' | grep -A4 params >frame.txt
    if ! diff -q frame.txt reference-kill-builtin.txt >/dev/null; then
      record full-disk lost "resumed frame differs"; continue
    fi
  fi
  record full-disk survived
done

# ---- hostile output paths ---------------------------------------------------------------------------
kind() { stat -c %F "$1" 2>/dev/null; }
if [ "$(id -u)" = 0 ]; then
  mknod node c 1 3
  "$A" simulate --plot node >/dev/null 2>&1
  [ "$(kind node)" = "character special file" ] && record output-paths survived \
    || record output-paths lost "device node became $(kind node)"
fi
mkfifo fifo
(limited 30 cat fifo >fifo.out) &
reader=$!
limited 30 "$A" simulate --plot fifo >/dev/null 2>&1
wait $reader
if [ "$(kind fifo)" = "fifo" ] && grep -q '</svg>' fifo.out; then record output-paths survived
else record output-paths lost "fifo became $(kind fifo)"; fi
echo old >target.svg
ln -s target.svg link.svg
"$A" simulate --plot link.svg >/dev/null 2>&1
if [ -L link.svg ] && grep -q '</svg>' target.svg; then record output-paths survived
else record output-paths lost "symlink replaced"; fi
mkdir folder
"$A" simulate --plot folder >/dev/null 2>&1
rc=$?
if [ $rc -eq 2 ] && [ -d folder ]; then record output-paths survived
else record output-paths lost "directory: exit $rc"; fi

# ---- misbehaving processes --------------------------------------------------------------------------
rig() {  # file command timeout [extra]
  printf 'name = "%s"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "%s"\ntimeout_s = %s\n%s' \
    "${1%.toml}" "$2" "$3" "${4:-}" >"$1"
}
rig closes.toml "MODE=closes exec sh $here/evaluators/misbehaving.sh" 2
limited 20 "$A" simulate --region closes.toml >/dev/null 2>closes.err
rc=$?
if [ $rc -eq 124 ]; then record processes hung "closes its output"
elif [ $rc -eq 1 ] && grep -q "closed its output" closes.err; then record processes survived
else record processes lost "closes its output: exit $rc $(cat closes.err)"; fi

rig background.toml "MODE=background PIDFILE=$work/bg.pid exec sh $here/evaluators/misbehaving.sh" 5
limited 60 "$A" --db bg.sqlite learn --region background.toml --max-evals 5 --quiet >/dev/null 2>&1
rc=$?
sleep 0.3
bg=$(cat bg.pid 2>/dev/null)
state=$(awk '{print $3}' "/proc/$bg/stat" 2>/dev/null)
if [ $rc -eq 124 ]; then record processes hung "background child"
elif [ -n "$state" ] && [ "$state" != Z ]; then record processes lost "child $bg survived"; kill -9 "$bg"
else record processes survived; fi

rig flood.toml "MODE=flood BYTES=100000000 exec sh $here/evaluators/misbehaving.sh" 60
limited 60 "$A" simulate --region flood.toml >/dev/null 2>flood.err
rc=$?
if [ $rc -eq 124 ]; then record processes hung "flood"
elif [ $rc -eq 1 ] && grep -q "longer than 64 MiB" flood.err; then record processes survived
else record processes lost "flood: exit $rc $(cat flood.err)"; fi

# ---- the figures ------------------------------------------------------------------------------------
printf '%-16s %6s %9s %5s %5s   %s\n' family tried survived lost hung "(kills mid-session)"
bad=0
for f in "${family_order[@]}"; do
  printf '%-16s %6d %9d %5d %5d' "$f" "${tried[$f]}" "${survived[$f]}" "${lost[$f]}" "${hung[$f]}"
  case $f in kill-*) printf '   %d' "${cut[$f]}" ;; esac
  printf '\n'
  bad=$((bad + lost[$f] + hung[$f]))
done
exit $((bad > 0 ? 1 : 0))
