#!/usr/bin/env bash
# Renders one plot of each kind adaptune draws (SVG) and converts it to the PNG in docs/plots/ that
# docs/plots.md shows. Needs build/adaptune and rsvg-convert (Debian librsvg2-bin, installed here
# when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v rsvg-convert >/dev/null; then
  sudo_cmd=()
  [ "$(id -u)" = 0 ] || sudo_cmd=(sudo)
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y --no-install-recommends librsvg2-bin
fi
a="$PWD/build/adaptune"
out="$PWD/docs/plots"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$out"
cd "$work"
"$a" simulate --plot simulate.svg >/dev/null
"$a" --db k.sqlite learn --plot learn.svg >/dev/null
"$a" --db k.sqlite learn --scenario builtin >/dev/null
"$a" --db k.sqlite supervise --plot supervise.svg >/dev/null 2>&1
"$a" mnmv --frequency-data "$OLDPWD/examples/mnmv-closed-loop.json" --optimise-phi --plot mnmv.svg >/dev/null
"$a" ilc --plot ilc.svg >/dev/null
# docs/plants.md: the Wood-Berry column under BLT and under the loops learned from it
wb="$OLDPWD/examples/wood-berry-pi.toml"
"$a" simulate --region "$wb" --plot wood-berry-blt.svg >/dev/null
learned=$("$a" --db wb.sqlite learn --region "$wb" --json |
  /usr/bin/python3 -c 'import json, sys; p = json.load(sys.stdin)["optimal"]["params"]; print(",".join(f"{k}={v!r}" for k, v in p.items()))')
"$a" simulate --region "$wb" --set "$learned" --plot wood-berry-learned.svg >/dev/null
for f in *.svg; do rsvg-convert -b white "$f" -o "$out/${f%.svg}.png"; done
ls -l "$out"
