#!/usr/bin/env bash
# make structure-quality: do the elements survive? Every texture of data/ (samples larger
# than SAMPLE px centre-cropped to SAMPLE x SAMPLE, smaller ones whole) on a PLANE x PLANE
# plane, K = LEVELS, seed SEED, once per configuration of CONFIGS (";"-separated lists of synth
# flags, each named by its first word after "name="), measured with `surftex eval` on the PNG:
# the element-size error, the spectrum error and W1 against the sample's pixels
# (docs/metrics.md), and synthesis seconds. RENDER (inverse, the default, or nearest) is the
# --render of the PNGs (docs/metrics.md, "The grid round trip"); RENDER=both measures each run
# twice, its nearest PNG and its faces (PLY) rendered inverse by report_tool, in columns
# NAME and NAME/inv. Writes $OUT (default BUILD/structure_quality.md).
set -euo pipefail
BUILD=${1:-build}
cd "$(dirname "$0")/.."
CLI="$BUILD/surftex"
TOOL="$BUILD/tests/report_tool"
DATA=${SURFTEX_DATA:-data}
SEED=${SEED:-3}
LEVELS=${LEVELS:-4}
PLANE=${PLANE:-160}
SAMPLE=${SAMPLE:-128}
RENDER=${RENDER:-inverse}
TEXTURES=${TEXTURES:-$(cd "$DATA/textures" && ls *.png | sed 's/\.png$//')}
CONFIGS=${CONFIGS:-"paper=--method paper;coherent=--coherence 1 --passes 2"}
OUT=${OUT:-$BUILD/structure_quality.md}
for f in "$CLI" "$TOOL"; do
  [ -x "$f" ] || { echo "structure-quality: $f is missing; run 'make build' first" >&2; exit 1; }
done
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
IFS=';' read -r -a configs <<< "$CONFIGS"
if [ "$RENDER" = both ]; then
  cols=()
  for c in "${configs[@]}"; do cols+=("${c%%=*}" "${c%%=*}/inv"); done
else
  cols=("${configs[@]%%=*}")
fi
{
  echo "Planes $PLANE x $PLANE, K = $LEVELS, seed $SEED, --render $RENDER, samples centre-cropped to at most $SAMPLE px,"
  echo "commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown). Per configuration: element-size error"
  echo "(log2 units), spectrum error (log2 units), histogram W1 against the sample's pixels (0-255), synthesis seconds."
  echo
  printf '| texture |'
  for c in "${cols[@]}"; do printf ' %s elem | %s spec | %s W1 | %s s |' "$c" "$c" "$c" "$c"; done
  printf '\n|---|'
  for c in "${cols[@]}"; do printf -- '--:|--:|--:|--:|'; done
  printf '\n'
} > "$OUT"
for t in $TEXTURES; do
  size=$("$TOOL" fit "$DATA/textures/$t.png" "$W/probe.png" 100000 | cut -d' ' -f1)
  if [ "$size" -gt "$SAMPLE" ]; then "$TOOL" crop "$DATA/textures/$t.png" "$W/$t.png" "$SAMPLE"; else cp "$DATA/textures/$t.png" "$W/$t.png"; fi
  row="| $t |"
  for c in "${configs[@]}"; do
    name=${c%%=*}
    read -r -a flags <<< "${c#*=}"
    render=$RENDER
    extra=()
    if [ "$RENDER" = both ]; then render=nearest; extra=(--out "$W/$t.$name.ply"); fi
    "$CLI" synth --sample "$W/$t.png" --plane "$PLANE" --levels "$LEVELS" --seed "$SEED" --render "$render" "${flags[@]}" \
      --out "$W/$t.$name.png" "${extra[@]}" --stats "$W/$t.$name.stats.json" --quiet
    secs=$("$TOOL" get "$W/$t.$name.stats.json" seconds.synthesis)
    pngs=("$name")
    if [ "$RENDER" = both ]; then
      "$TOOL" render-inverse "$W/$t.$name.ply" "$PLANE" "$LEVELS" "$W/$t.$name.inv.png"
      pngs+=("$name.inv")
    fi
    for p in "${pngs[@]}"; do
      "$CLI" eval --sample "$W/$t.png" --result "$W/$t.$p.png" --queries 1 --json > "$W/$t.$p.eval.json"
      read -r elem spec w1 <<< "$("$TOOL" get "$W/$t.$p.eval.json" element_size_error spectrum_error histogram_w1)"
      row="$row $elem | $spec | $w1 | $secs |"
      echo "structure-quality: $t $p: element error $elem, spectrum error $spec, W1 $w1, $secs s" >&2
      [ -n "${KEEP:-}" ] && mkdir -p "$KEEP" && cp "$W/$t.$p.png" "$KEEP/"
    done
  done
  echo "$row" >> "$OUT"
done
echo "structure-quality: results in $OUT" >&2
