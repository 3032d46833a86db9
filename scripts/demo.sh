#!/usr/bin/env bash
# The demo command: installs what is missing, builds the native tools and the
# web page (wasm) with the shipped model, writes a few example walks as BVH
# into out/demo/, and serves the page on 127.0.0.1 (Ctrl-C stops it).
#   scripts/demo.sh [port=8080]
set -euo pipefail
cd "$(dirname "$0")/.."
port="${1:-8080}"
bash scripts/deps.sh
cmake --preset native >/dev/null
cmake --build --preset native -j "$(nproc)" --target mg
bash scripts/build_web.sh models/default.safetensors
mg=build/native/native_train/mg
model=models/default.safetensors
mkdir -p out/demo
$mg generate --model "$model" --style normal --path "0,0;8,0" --out out/demo/normal_line.bvh
$mg generate --model "$model" --style old --path "0,0;3,0;3,3;0,3;0,0" --out out/demo/old_square.bvh
$mg generate --model "$model" --style "happy:0.5,proud:0.5" --path "0,0;2,1;4,-1;6,1;8,0" --out out/demo/happy_proud_zigzag.bvh
$mg generate --model "$model" --style "old - normal + active" --path "0,0;4,0;6,2;6,5" --out out/demo/arithmetic.bvh
echo "demo: example BVH files are in $(pwd)/out/demo/ (open them in Blender or any BVH viewer)"
echo "demo: the page (draw a path, mix styles, share the link) is served below; open the URL in a browser"
exec node web/serve.mjs build/wasm/web "$port"
