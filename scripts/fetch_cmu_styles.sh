#!/usr/bin/env bash
# The paper's training data, for users with network access: CMU subjects 137
# ("Stylized Motions") and 142 ("Stylized Walks") as cgspeed's
# MotionBuilder-friendly BVH, by a sparse, blob-filtered git checkout of the
# public mirror una-dinosauria/cmu-mocap (folders data/137 and data/142 only,
# a few hundred MB of the repository's ~790 MB), then a manifest of the
# paper's 28 walking styles (data/cmu/WANTED_STYLE_TRIALS.tsv) for mg data build.
# Never run by the build or the tests. Needs git and the native build (mg).
#   scripts/fetch_cmu_styles.sh DIR
#   build/native/native_train/mg data build --manifest DIR/manifest.tsv --skeletons data/skeletons --out build/cmu.safetensors
#   build/native/native_train/mg train --config configs/paper.json --data build/cmu.safetensors --out runs/paper
# CMU_MOCAP_REPO overrides the repository (a local clone or another mirror
# with the same data/NNN/NN_TT.bvh layout).
set -euo pipefail
if [ $# -ne 1 ] || [ -z "$1" ]; then
  echo "usage: scripts/fetch_cmu_styles.sh DIR" >&2
  exit 2
fi
root=$(cd "$(dirname "$0")/.." && pwd)
mg=$root/build/native/native_train/mg
[ -x "$mg" ] || { echo "fetch_cmu_styles: build mg first (cmake --preset native && cmake --build --preset native)" >&2; exit 1; }
command -v git > /dev/null || { echo "fetch_cmu_styles: git is needed" >&2; exit 1; }
dir=$1
repo=${CMU_MOCAP_REPO:-https://github.com/una-dinosauria/cmu-mocap.git}
mkdir -p "$dir"
if [ ! -d "$dir/cmu-mocap/.git" ]; then
  git clone --depth 1 --filter=blob:none --sparse "$repo" "$dir/cmu-mocap"
fi
git -C "$dir/cmu-mocap" sparse-checkout set data/137 data/142
"$mg" data cmu-manifest --dir "$dir/cmu-mocap" --trials "$root/data/cmu/WANTED_STYLE_TRIALS.tsv" \
  --skeletons "$root/data/skeletons" --out "$dir/manifest.tsv"
echo "next: $mg data build --manifest $dir/manifest.tsv --skeletons $root/data/skeletons --out build/cmu.safetensors"
