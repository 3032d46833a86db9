#!/usr/bin/env bash
# The demo command: installs what is missing, builds, and generates walks
# with the shipped model along a few paths and styles into out/demo/.
# (The web page joins here once it lands; see README.)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh --no-web
cmake --preset native >/dev/null
cmake --build --preset native -j "$(nproc)" --target mg
mg=build/native/native_train/mg
model=models/default.safetensors
[[ -f "$model" ]] || { echo "demo: $model is missing (see README: reproduce the default model)"; exit 1; }
mkdir -p out/demo
echo "demo: styles in $model:"; $mg generate --model "$model" --list-styles | tr '\n' ' '; echo
$mg generate --model "$model" --style normal --path "0,0;8,0" --out out/demo/normal_line.bvh
$mg generate --model "$model" --style old --path "0,0;3,0;3,3;0,3;0,0" --out out/demo/old_square.bvh
$mg generate --model "$model" --style "happy:0.5,proud:0.5" --path "0,0;2,1;4,-1;6,1;8,0" --out out/demo/happy_proud_zigzag.bvh
$mg generate --model "$model" --style "old - normal + active" --path "0,0;4,0;6,2;6,5" --out out/demo/arithmetic.bvh
$mg generate --model "$model" --style sad --path "0,0;4,0;6,2;6,5" --out out/demo/sad_curve.json
echo "demo: BVH files (open them in Blender, MotionBuilder or any BVH viewer) are in $(pwd)/out/demo/"
