#!/usr/bin/env bash
# Runs the libFuzzer targets for a while: scripts/fuzz.sh [seconds per target, default 60] [target...]
# Crashes are written to tests/fuzz/artifacts/.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"; shift || true
targets=("${@:-bvh safetensors model url}")
bash scripts/deps.sh --no-web >/dev/null
cmake --preset fuzz >/dev/null && cmake --build build/fuzz
mkdir -p tests/fuzz/artifacts
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1  # the build also has -fno-sanitize-recover=undefined
for t in ${targets[@]}; do
  mkdir -p "build/fuzz/corpus_$t"
  echo "fuzz: $t for ${secs}s"
  "build/fuzz/tests/fuzz/fuzz_$t" -max_total_time="$secs" -max_len=65536 -rss_limit_mb=2048 \
    -artifact_prefix=tests/fuzz/artifacts/ "build/fuzz/corpus_$t" "tests/fuzz/corpus/$t"
done
