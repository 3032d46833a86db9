#!/usr/bin/env bash
# Builds the page into build/wasm/web/: the wasm module, the page, three.js and the model.
#   scripts/build_web.sh [model=models/default.safetensors]
set -euo pipefail
cd "$(dirname "$0")/.."
model="$(realpath "${1:-models/default.safetensors}")"
export NODE_PATH=/usr/share/nodejs
cmake --preset wasm -DMG_WEB_MODEL="$model" >/dev/null
cmake --build --preset wasm -j "$(nproc)"
echo "build_web: build/wasm/web ready (model $model)"
