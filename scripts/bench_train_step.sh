#!/usr/bin/env bash
# One training iteration of the same model in the C++ trainer and in Python
# PyTorch (Debian's python3-torch), timed in the same run; prints the ratio.
#   scripts/bench_train_step.sh [config=configs/default.json] [batch=32] [reps=20]
set -euo pipefail
cd "$(dirname "$0")/.."
cfg="${1:-configs/default.json}"; batch="${2:-32}"; reps="${3:-20}"
export OPENBLAS_NUM_THREADS=1
cpp=$(build/native/native_train/mg bench --train-step --config "$cfg" --batch "$batch" --reps "$reps")
py=$(/usr/bin/python3 scripts/bench_train_step.py "$cfg" "$batch" "$reps")
echo "$cpp"; echo "$py"
c=$(sed -E 's/.*: ([0-9.]+) ms.*/\1/' <<<"$cpp"); p=$(sed -E 's/.*: ([0-9.]+) ms.*/\1/' <<<"$py")
awk -v c="$c" -v p="$p" 'BEGIN { printf "Python / C++ step time: %.2f (above 1: the C++ trainer is faster)\n", p / c }'
