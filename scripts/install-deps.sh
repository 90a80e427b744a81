#!/usr/bin/env bash
# Installs the Debian 12 packages surftex needs to build, test and run.
# Does nothing (and needs no network) when every package is already present.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libcgal-dev          # isotropic remeshing, PLY/OFF soup readers (remesh.cpp + io_soup.cpp: one unity TU)
  libeigen3-dev        # CGAL's LSCM chart flattening (bake/atlas_cgal.cpp) solves with Eigen; eval/spectrum.cpp: its FFT module
  libassimp-dev        # mesh readers: OBJ, PLY, OFF, STL, glTF/GLB
  libstb-dev           # PNG/JPEG decode, PNG encode
  zlib1g-dev           # image.cpp: counts a PNG's inflated bytes before stb inflates (decompression bombs)
  libpng-dev libjpeg-dev  # tests/test_image.cpp only: reference decoder, 16-bit PNG and progressive JPEG writers
  libtinygltf-dev nlohmann-json3-dev  # GLB writer
  libcli11-dev         # argument parsing (src/app/main.cpp only)
  libosmesa6-dev       # headless preview renderer (Mesa, no display, no GPU)
  liblemon-dev         # network simplex: the exact colour-histogram EMD of eval (src/surftex/eval/emd.cpp only; header-only use)
  libgtest-dev libbenchmark-dev
  clang libclang-rt-14-dev  # libFuzzer target for the readers (optional build)
  libomp-dev           # OpenMP for clang: scripts/fuzz.sh configures the project with clang++
  chromium             # make test: the viewer page's screenshot (headless); tests skip without it
)

# Node and npm (make test: the Khronos glTF validator; make demo: the three.js viewer page,
# tools/web): Debian's nodejs + npm unless a node with npm is already installed (NodeSource's
# nodejs bundles npm and conflicts with Debian's npm package).
if ! command -v npm >/dev/null 2>&1; then PACKAGES+=(nodejs npm); fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

# npm packages of tools/web (package-lock.json pins them) into the ignored tools/web/node_modules.
install_web() {
  local web
  web="$(cd "$(dirname "$0")/.." && pwd)/tools/web"
  if command -v npm >/dev/null 2>&1 && [ ! -f "$web/node_modules/.package-lock.json" ]; then
    echo "install-deps: npm ci in tools/web (gltf-validator, three)" >&2
    (cd "$web" && npm ci --no-audit --no-fund --loglevel=error >/dev/null) ||
      echo "install-deps: warning: npm ci failed (offline?); the glTF validator and viewer tests will be skipped" >&2
  fi
}

if [ ${#missing[@]} -eq 0 ]; then
  install_web
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
install_web
echo "install-deps: done" >&2
