#!/usr/bin/env bash
# Installs everything the project needs from Debian packages and npm.
# Idempotent: when everything is present it returns in about a second.
# Usage: scripts/deps.sh [--no-web]   (run as root on Debian 12)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"

pkgs=(g++ cmake ninja-build pkg-config libeigen3-dev
      libtorch-dev libopenblas0-pthread libgloo-dev
      libxnnpack-dev libpthreadpool-dev libcpuinfo-dev
      catch2 nlohmann-json3-dev libcli11-dev
      clang-14 libclang-rt-14-dev
      emscripten chromium gnuplot-nox python3-torch time
      rollup terser)
web=1
[[ "${1:-}" == "--no-web" ]] && web=0

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# node and npm: a machine may have them from another source (whose nodejs
# package bundles npm); install Debian's only when the commands are absent.
command -v node >/dev/null || missing+=(nodejs)
command -v npm  >/dev/null || missing+=(npm)
if ((${#missing[@]})); then
  echo "deps: installing ${missing[*]}"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if ((web)) && [[ -f "$here/package.json" ]]; then
  if [[ ! -d "$here/node_modules" || "$here/package-lock.json" -nt "$here/node_modules/.package-lock.json" ]]; then
    (cd "$here" && npm ci --no-audit --no-fund)
  fi
fi
echo "deps: ok"
