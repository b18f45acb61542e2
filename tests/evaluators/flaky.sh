#!/bin/sh
# quadratic.sh, except on chosen requests, counted across restarts in the file $STATE:
#   3 answers non-JSON, 5 hangs past any timeout, 7 exits, 9 replies {"error": ...}, 11 answers half a
#   line and exits, 13 answers NaN, 15 answers without "st", 17 floods standard error, then answers.
: "${STATE:?set STATE to a counter file}"
here=$(dirname "$0")
while IFS= read -r line; do
  n=$(( $(cat "$STATE" 2>/dev/null || echo 0) + 1 ))
  echo "$n" > "$STATE"
  case $n in
    3) echo "this is not json" ;;
    5) sleep 30 ;;
    7) exit 3 ;;
    9) echo '{"error": "rig interlock open"}' ;;
    11) printf '{"rms": 0.1, '; exit 0 ;;
    13) echo '{"rms": NaN, "me": 1, "st": 1}' ;;
    15) echo '{"rms": 0.1, "me": 1}' ;;
    17) i=0; while [ $i -lt 2000 ]; do echo "stderr noise $i" >&2; i=$((i + 1)); done
        echo "$line" | sh "$here/quadratic.sh" ;;
    *) echo "$line" | sh "$here/quadratic.sh" ;;
  esac
done
