#!/usr/bin/env bash
# The command line's start-up cost: `mg` (the core only) against `mg-torch`
# (the same CLI linked to LibTorch), wall time and peak RSS, interleaved.
#   scripts/bench_cli.sh [rounds, default 5] [build dir, default build/native]
# Prints the median of each and the ratio; run from the source folder.
set -euo pipefail
rounds=${1:-5}
bin=${2:-build/native}/native_train
[ -x "$bin/mg" ] && [ -x "$bin/mg-torch" ] || { echo "need $bin/mg and $bin/mg-torch (cmake --build --preset native)"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
declare -A wall rss
cases=("--help" "10 s walk" "60 s walk" "10 min walk")
args() {  # the arguments of a case
  case $1 in
    "--help") echo "--help" ;;
    "10 s walk") echo "generate --path 0,0;13,0 --speed 1.3 --out $tmp/w.bvh" ;;
    "60 s walk") echo "generate --path 0,0;78,0 --speed 1.3 --out $tmp/w.bvh" ;;
    "10 min walk") echo "generate --path 0,0;779,0 --speed 1.3 --out $tmp/w.bvh" ;;
  esac
}
for ((r = 0; r < rounds; r++)); do
  for c in "${cases[@]}"; do
    for tool in mg mg-torch; do
      # shellcheck disable=SC2046
      t0=$EPOCHREALTIME
      "$bin/$tool" $(args "$c") > /dev/null 2>&1
      s=$(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { print b - a }')
      /usr/bin/time -f "%M" -o "$tmp/t" "$bin/$tool" $(args "$c") > /dev/null 2>&1  # peak RSS, a run of its own
      read -r kb < "$tmp/t"
      wall["$c|$tool"]+="$s "
      rss["$c|$tool"]+="$kb "
    done
  done
done
median() { tr ' ' '\n' | grep . | sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
printf '| command | mg ms | mg MiB | mg-torch ms | mg-torch MiB | wall ratio | RSS ratio |\n|---|---|---|---|---|---|---|\n'
for c in "${cases[@]}"; do
  a=$(echo "${wall["$c|mg"]}" | median); b=$(echo "${wall["$c|mg-torch"]}" | median)
  ra=$(echo "${rss["$c|mg"]}" | median); rb=$(echo "${rss["$c|mg-torch"]}" | median)
  awk -v c="$c" -v a="$a" -v b="$b" -v ra="$ra" -v rb="$rb" \
    'BEGIN { printf "| %s | %.0f | %.1f | %.0f | %.1f | %.1fx | %.1fx |\n", c, a * 1000, ra / 1024, b * 1000, rb / 1024, b / a, rb / ra }'
done
echo "(medians of $rounds interleaved rounds; wall time from bash's clock around the command, peak RSS from /usr/bin/time in a second run)"
