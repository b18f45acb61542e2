#!/bin/sh
# An evaluator that misbehaves in the way MODE names (tests/reliability_test.cc, tests/drill.sh):
#   tiny        answers rms = 4.9e-324 (the smallest double): relative changes overflow
#   wild        PI = (kp - 0.8)^2, but rms = 1e307 (PI overflows) for kp > 1.05, and rms = -1 for
#               0.85 < kp < 0.95
#   flood       answers after BYTES spaces on the same line
#   closes      closes its standard output and keeps running
#   background  starts `sleep 300` in the background (its pid in PIDFILE), then answers as wild
#   slow        answers as wild after SLEEP seconds
here=$(dirname "$0")
case "${MODE:?set MODE}" in
  closes) exec 1>&-; sleep 30; exit 0 ;;
  background) sleep 300 & echo $! > "${PIDFILE:?set PIDFILE}" ;;
esac
while IFS= read -r line; do
  case $MODE in
    tiny) echo '{"rms": 4.9e-324, "me": 0, "st": 0}'; continue ;;
    flood) head -c "${BYTES:-1000000}" /dev/zero | tr '\0' ' '; echo '{"rms": 1, "me": 0, "st": 0}'; continue ;;
    slow) sleep "${SLEEP:-0.05}" ;;
  esac
  printf '%s\n' "$line" | awk '
    {
      kp = 0
      if (match($0, "\"kp\": *[-+0-9.eE]+")) { m = substr($0, RSTART, RLENGTH); sub(/^[^:]*: */, "", m); kp = m + 0 }
      r = (kp - 0.8) * (kp - 0.8)
      if (kp > 1.05) r = 1e307
      if (kp > 0.85 && kp < 0.95) r = -1
      printf("{\"rms\": %.17g, \"me\": 0, \"st\": 0}\n", r)
    }'
done
