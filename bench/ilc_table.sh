#!/bin/bash
# Prints the rows of docs/ilc.md's table: for every method on every built-in
# plant (p = 9, T = 2 s), the first repetition whose SSE is at most 1e-6 and
# 1e-20 of repetition 0's ("-": not within 2000), and the smallest relative
# SSE reached. Each row is one `adaptune ilc ... --json` run.
#   bench/ilc_table.sh [build/adaptune]
set -euo pipefail
adaptune=${1:-build/adaptune}
row() {  # plant label options...
  local plant=$1 label=$2
  shift 2
  "$adaptune" ilc --plant "$plant" --reps 2000 "$@" --json 2>/dev/null |
    awk -v plant="$plant" -v label="$label" -v sweep="${sweep:-}" '
    /^  "sse": \[/ { in_sse = 1; k = 0; next }
    in_sse && /^  \]/ { in_sse = 0; next }
    in_sse {
      x = $1 + 0
      if (k == 0) s0 = x
      r = x / s0
      if (a == "" && r <= 1e-6) a = k
      if (b == "" && r <= 1e-20) b = k
      if (m == "" || r < m) m = r
      if (k == 10) at10 = r
      ++k
      next
    }
    /^  "failed": true/ { failed = 1 }
    /^  "message": / { message = $0 }
    END {
      if (failed) {
        sub(/^  "message": "/, "", message)
        sub(/",?$/, "", message)
        note = " (" message ")"
      }
      if (sweep) {
        printf "| %s | %s | %s%s |\n", label, b == "" ? "-" : b,
               at10 == "" ? "(converged before)" : sprintf("%.1e", at10), note
      } else {
        printf "| %s | %s | %s | %s | %.1e%s |\n", plant, label,
               a == "" ? "-" : a, b == "" ? "-" : b, m, note
      }
    }' || true
}
for plant in linear-msd nonlinear-msd pendulum; do
  row "$plant" "secant, P0 = 0.05 I" --method secant --p0 identity
  row "$plant" "secant, P0 = model" --method secant --p0 model
  row "$plant" "secant, P0 = identified" --method secant --p0 identified
  row "$plant" "secant, self-tuning start" --method secant --p0 self-tuning
  row "$plant" "inverse, self-tuning start" --method inverse --p0 self-tuning
  row "$plant" "inverse, P0 = model" --method inverse --p0 model
  row "$plant" "p-type" --method p-type --p0 identity
  row "$plant" "direct-search" --method direct-search --p0 identity
  row "$plant" "bfgs-fd" --method bfgs-fd --p0 identity
  row "$plant" "powell" --method powell --p0 identity
  row "$plant" "rosenbrock" --method rosenbrock --p0 identity
  row "$plant" "era" --method era --p0 identity
done
# The second table: the secant learner on linear-msd from initial models
# P0 = s I, with adaptune's tests and with the conditioning test off: the
# repetition of zero error (1e-20) and the
# relative SSE at mp + 1 = 10.
echo
sweep=1
for s in 0.01 0.02 0.05 0.1 0.2 0.5 1 2 5 10; do
  row linear-msd "P0 = $s I" --p0-scale "$s"
  row linear-msd "P0 = $s I, \`--cond-limit 0\`" --p0-scale "$s" --cond-limit 0
done
