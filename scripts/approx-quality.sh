#!/usr/bin/env bash
# make approx-quality: what `--search approx` (coherent candidates, synth/coherence.h) costs in
# quality against `--search exact`, measured with `surftex eval` on every texture of data/
# (planar, PLANE x PLANE, samples reduced to at most SAMPLE_MAX px like make report) and on
# the bunny (FACES finest faces, walnut_burl), same seed. Writes $OUT (default
# BUILD/approx_quality.md): per case synthesis seconds, histogram W1 and 3-D EMD, the mean
# |log2 band energy ratio| over levels 1..K-1 and the finest neighbourhood error, exact vs
# approx, and their geometric means.
set -euo pipefail
BUILD=${1:-build}
cd "$(dirname "$0")/.."
CLI="$BUILD/surftex"
TOOL="$BUILD/tests/report_tool"
DATA=${SURFTEX_DATA:-data}
SEED=${SEED:-0}
LEVELS=${LEVELS:-4}
PLANE=${PLANE:-128}
FACES=${FACES:-100000}
SAMPLE_MAX=${SAMPLE_MAX:-128}
QUERIES=${QUERIES:-8000}
TEXTURES=${TEXTURES:-$(cd "$DATA/textures" && ls *.png | sed 's/\.png$//')}
OUT=${OUT:-$BUILD/approx_quality.md}
for f in "$CLI" "$TOOL"; do
  [ -x "$f" ] || { echo "approx-quality: $f is missing; run 'make build' first" >&2; exit 1; }
done
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
LIST="$W/list.tsv"
: > "$LIST"

# case NAME SAMPLE ARGS...: both searches, their stats and eval JSON, one line of LIST.
run_case() {
  local name=$1 sample=$2
  shift 2
  local f=${name//\//_} line="$name"
  for s in exact approx; do
    "$CLI" synth --sample "$sample" "$@" --levels "$LEVELS" --seed "$SEED" --search "$s" \
      --out "$W/$f.$s.ply" --stats "$W/$f.$s.json" --quiet
    "$CLI" eval --sample "$sample" --result "$W/$f.$s.ply" --stats "$W/$f.$s.json" \
      --queries "$QUERIES" --json > "$W/$f.$s.eval.json"
    line="$line	$W/$f.$s.json	$W/$f.$s.eval.json"
  done
  echo "$line" >> "$LIST"
  echo "approx-quality: $name" >&2
}

for t in $TEXTURES; do
  "$TOOL" fit "$DATA/textures/$t.png" "$W/$t.png" "$SAMPLE_MAX" > /dev/null
  run_case "plane/$t" "$W/$t.png" --plane "$PLANE"
done
"$TOOL" fit "$DATA/textures/walnut_burl.png" "$W/walnut_mesh.png" "$SAMPLE_MAX" > /dev/null
run_case "bunny/walnut_burl" "$W/walnut_mesh.png" --mesh "$DATA/meshes/bunny.obj" --faces "$FACES"

"$TOOL" approx "$LIST" "$OUT" "Planes $PLANE x $PLANE, bunny $FACES finest faces, K = $LEVELS, seed $SEED, \
commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown). Per search: synthesis seconds, histogram W1 and \
3-D EMD (0-255), mean |log2 band energy ratio| over levels 1..K-1, finest neighbourhood error (0-255; docs/metrics.md)."
echo "approx-quality: results in $OUT" >&2
