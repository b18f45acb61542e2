#!/bin/sh
# A stand-in for a rig, speaking adaptune's JSON-lines protocol: for {"params": {"kp": X, "ki": Y}} it
# answers rms = 0.01 + ((kp - 2)^2 + (ki - 1)^2) / 10, me = 0.05 + |kp - 2| / 20, st = 1 + (ki - 1)^2,
# so PI (100, 10, 0.1) is smallest at kp = 2, ki = 1. The shell reads line by line (awk alone may
# buffer its input from a pipe and never answer).
while IFS= read -r line; do
  printf '%s\n' "$line" | awk '
    function num(name,   m) {
      if (match($0, "\"" name "\": *[-+0-9.eE]+")) { m = substr($0, RSTART, RLENGTH); sub(/^[^:]*: */, "", m); return m + 0 }
      return 0
    }
    {
      dk = num("kp") - 2; di = num("ki") - 1
      printf("{\"rms\": %.17g, \"me\": %.17g, \"st\": %.17g}\n", 0.01 + (dk * dk + di * di) / 10, 0.05 + (dk < 0 ? -dk : dk) / 20, 1 + di * di)
    }'
done
