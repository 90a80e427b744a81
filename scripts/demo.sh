#!/usr/bin/env bash
# make demo: grow the burl-walnut sample on the Stanford bunny and write the textured bunny
# (OBJ + MTL + PNG, GLB), the synthesis surface (PLY, GLB), a PNG render and a viewer page
# under out/, plus a planar texture next to its sample.
set -euo pipefail
BUILD=${1:-build}
cd "$(dirname "$0")/.."
mkdir -p out
CLI="$BUILD/surftex"
echo "surftex demo: texturing data/meshes/bunny.obj from data/textures/walnut_burl.png"
"$CLI" synth --sample data/textures/walnut_burl.png --mesh data/meshes/bunny.obj \
  --faces 40000 --levels 4 --seed 1 --texture-size 1024 \
  --out out/bunny.obj --out out/bunny.glb --out out/bunny.ply --out out/bunny.surface.glb \
  --out out/bunny_render.png --stats out/bunny_stats.json
if command -v node >/dev/null 2>&1 && [ -d tools/web/node_modules/three ]; then
  node tools/web/make_viewer.mjs out/bunny.glb out/index.html
  viewer="  out/index.html        the textured bunny in a browser (three.js, works offline from file://)"
else
  viewer="  (no out/index.html: node or tools/web/node_modules missing; run scripts/install-deps.sh)"
fi
echo "surftex demo: a 192 x 192 planar texture from the same sample"
"$CLI" synth --sample data/textures/walnut_burl.png --plane 192 --levels 4 --seed 1 \
  --out out/plane.png --stats out/plane_stats.json
echo
echo "Results in $(pwd)/out:"
echo "  out/bunny.obj         the input bunny with a generated UV atlas (+ bunny.mtl, bunny.png texture)"
echo "  out/bunny.glb         the same as one glTF 2.0 file, texture embedded (Blender, engines, browsers)"
echo "$viewer"
echo "  out/bunny.ply         the synthesis surface with face and vertex colours (MeshLab, Blender)"
echo "  out/bunny.surface.glb the synthesis surface, one colour per face (glTF)"
echo "  out/bunny_render.png  preview render of the synthesis surface"
echo "  out/plane.png         a 192 x 192 texture synthesised on a plane"
echo "  out/*_stats.json      timings, faces per level, histogram distance, texture figures"
