#!/usr/bin/env bash
# make demo: grow the burl-walnut sample on the Stanford bunny and write PLY, GLB and a PNG
# render under out/, plus a planar texture next to its sample.
set -euo pipefail
BUILD=${1:-build}
cd "$(dirname "$0")/.."
mkdir -p out
CLI="$BUILD/surftex"
echo "surftex demo: texturing data/meshes/bunny.obj from data/textures/walnut_burl.png"
"$CLI" synth --sample data/textures/walnut_burl.png --mesh data/meshes/bunny.obj \
  --faces 40000 --levels 4 --seed 1 \
  --out out/bunny.ply --out out/bunny.glb --out out/bunny.png --stats out/bunny_stats.json
echo "surftex demo: a 192 x 192 planar texture from the same sample"
"$CLI" synth --sample data/textures/walnut_burl.png --plane 192 --levels 4 --seed 1 \
  --out out/plane.png --stats out/plane_stats.json
echo
echo "Results in $(pwd)/out:"
echo "  out/bunny.png         preview render of the textured bunny"
echo "  out/bunny.ply         the mesh with per-face colours (MeshLab, Blender)"
echo "  out/bunny.glb         the same as glTF 2.0 (any glTF viewer)"
echo "  out/plane.png         a 192 x 192 texture synthesised on a plane"
echo "  out/*_stats.json      timings, faces per level, histogram distance to the sample"
