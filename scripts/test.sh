#!/usr/bin/env bash
# The one test command: installs what is missing, builds every preset that has
# tests and runs them all through CTest.
#   scripts/test.sh            everything (native, asan, fuzz smoke, wasm under node)
#   MG_TEST_QUICK=1 scripts/test.sh   native only
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
export OPENBLAS_NUM_THREADS=1
export NODE_PATH=/usr/share/nodejs  # Debian's emcc needs it to find acorn
jobs=$(nproc)

run_preset() {
  local p=$1
  echo "== $p: configure and build"
  cmake --preset "$p" >/dev/null
  cmake --build --preset "$p" -j "$jobs"
  echo "== $p: test"
  (cd "build/$p" && ctest --output-on-failure -j "$jobs")
}

run_preset native
if [[ -z "${MG_TEST_QUICK:-}" ]]; then
  run_preset asan
  run_preset fuzz
  run_preset wasm
fi
echo "== all test presets passed"
