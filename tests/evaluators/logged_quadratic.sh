#!/bin/sh
# A rig stand-in with a known optimum: for {"params": {NAME: X, ...}} it answers
# rms = SCALE * sum over the parameters of (X - CENTER_NAME)^2, me = st = 0, so with the weights
# (1, 0, 0) PI is SCALE times the squared distance to the centre. Environment:
#   CENTER  "b=-3,kp=2" (a parameter not named has its centre at 0)
#   SCALE   multiplies the metrics (default 1)
#   LOG     when set, every request line is appended to this file (to check what the rig was sent)
while IFS= read -r line; do
  [ -n "${LOG:-}" ] && printf '%s\n' "$line" >> "$LOG"
  printf '%s\n' "$line" | awk -v center="${CENTER:-}" -v scale="${SCALE:-1}" '
    BEGIN {
      n = split(center, pairs, ",")
      for (i = 1; i <= n; ++i) { split(pairs[i], kv, "="); c[kv[1]] = kv[2] + 0 }
    }
    {
      rest = $0; f = 0
      while (match(rest, "\"[A-Za-z][A-Za-z0-9_-]*\": *[-+0-9.eE]+")) {
        pair = substr(rest, RSTART, RLENGTH); rest = substr(rest, RSTART + RLENGTH)
        name = pair; sub(/^"/, "", name); sub(/".*$/, "", name)
        value = pair; sub(/^[^:]*: */, "", value)
        d = value - ((name in c) ? c[name] : 0); f += d * d
      }
      printf("{\"rms\": %.17g, \"me\": 0, \"st\": 0}\n", scale * f)
    }'
done
