#!/usr/bin/env bash
# One training iteration of the same model in the C++ trainer and in Python
# PyTorch (Debian's python3-torch), timed in the same run; prints the ratio.
# The two sides alternate (rounds of reps each), so a load change on this
# shared machine hits both alike; medians of the rounds' medians.
#   scripts/bench_train_step.sh [config=configs/default.json] [batch=32] [reps=20] [rounds=3]
set -euo pipefail
cd "$(dirname "$0")/.."
cfg="${1:-configs/default.json}"; batch="${2:-32}"; reps="${3:-20}"; rounds="${4:-3}"
export OPENBLAS_NUM_THREADS=1
ms() { sed -E 's/.*: ([0-9.]+) ms.*/\1/' <<<"$1"; }
cs=() ps=()
for ((r = 0; r < rounds; r++)); do
  cpp=$(build/native/native_train/mg bench --train-step --config "$cfg" --batch "$batch" --reps "$reps")
  py=$(/usr/bin/python3 scripts/bench_train_step.py "$cfg" "$batch" "$reps")
  echo "round $((r + 1)): $cpp | $py"
  cs+=("$(ms "$cpp")"); ps+=("$(ms "$py")")
done
median() { printf '%s\n' "$@" | sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
c=$(median "${cs[@]}"); p=$(median "${ps[@]}")
awk -v c="$c" -v p="$p" -v n="$rounds" 'BEGIN { printf "C++ %.1f ms, Python %.1f ms (medians of %d alternating rounds); Python / C++ step time: %.2f (above 1: the C++ trainer is faster)\n", c, p, n, p / c }'
