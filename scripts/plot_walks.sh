#!/usr/bin/env bash
# Side views of the shipped model walking a 6 m line in several styles, as
# docs/default_model_walks.png: one stick figure every 3 frames (0.2 s).
# Needs the native build (mg), python3 and gnuplot.
#   scripts/plot_walks.sh [model] [out.png] [style ...]
set -euo pipefail
cd "$(dirname "$0")/.."
model=${1:-models/default.safetensors}
out=${2:-docs/default_model_walks.png}
shift $(( $# > 2 ? 2 : $# ))
styles=("$@")
[ ${#styles[@]} -gt 0 ] || styles=(normal old happy proud tired chimpira)
mg=build/native/native_train/mg
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
plots=()
for s in "${styles[@]}"; do
  "$mg" generate --model "$model" --style "$s" --path "0,0;6,0" --seed 1 --out "$tmp/$s.json" > /dev/null
  # Bones as gnuplot segments (x, y side view), blank lines between them.
  python3 - "$tmp/$s.json" "$tmp/$s.dat" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
J, P, par = len(d["parents"]), d["positions"], d["parents"]
with open(sys.argv[2], "w") as f:
    for fr in range(0, d["frames"], 3):
        for j in range(1, J):
            a, b = 3 * (fr * J + j), 3 * (fr * J + par[j])
            f.write(f"{P[a]:.4f} {P[a+1]:.4f}\n{P[b]:.4f} {P[b+1]:.4f}\n\n")
PY
  plots+=("set title '$s' noenhanced; plot '$tmp/$s.dat' with lines lc rgb '#1f77b4' notitle")
done
{
  echo "set terminal pngcairo size 1600,$((260 * ${#styles[@]})) font 'DejaVu Sans,11'"
  echo "set output '$out'"
  echo "set multiplot layout ${#styles[@]},1"
  echo "set size ratio -1; set xrange [-1:7]; set yrange [-0.2:1.5]"
  for p in "${plots[@]}"; do echo "$p"; done
  echo "unset multiplot"
} | gnuplot
echo "wrote $out (${styles[*]})"
