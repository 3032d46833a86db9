#!/usr/bin/env bash
# Builds the page into build/web/: the wasm module, the page, three.js and the model.
#   scripts/build_web.sh [model=models/default.safetensors]
set -euo pipefail
cd "$(dirname "$0")/.."
model="${1:-models/default.safetensors}"
export NODE_PATH=/usr/share/nodejs
cmake --preset wasm >/dev/null
cmake --build --preset wasm -j "$(nproc)" --target mg_wasm
out=build/web
rm -rf "$out"; mkdir -p "$out/vendor/addons/controls" "$out/models"
cp web/index.html web/style.css web/app.js "$out/"
cp build/wasm/wasm_runtime/mg_wasm.mjs build/wasm/wasm_runtime/mg_wasm.wasm "$out/"
cp node_modules/three/build/three.module.js node_modules/three/build/three.core.js "$out/vendor/"
cp node_modules/three/examples/jsm/controls/OrbitControls.js "$out/vendor/addons/controls/"
cp "$model" "$out/models/default.safetensors"
echo "build_web: $out ready (model $model)"
