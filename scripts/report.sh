#!/usr/bin/env bash
# make report: every method on every texture of data/ (planar) and on two meshes, all with the
# same seed, measured with `surftex eval`; writes report/index.html (images next to it),
# report/summary.md (the tables of docs/evaluation.md) and report/metrics.tsv.
#
# Sizes (environment overrides) are chosen so that the whole run takes about 20 minutes on a
# 2-core machine: planar PLANE x PLANE, meshes at FACES finest faces, K = LEVELS, samples
# larger than SAMPLE_MAX px reduced 2:1 (box average) until they fit (the exact search's cost
# grows with the sample's candidate count; see docs/evaluation.md).
set -euo pipefail
BUILD=${1:-build}
cd "$(dirname "$0")/.."
CLI="$BUILD/surftex"
TOOL="$BUILD/tests/report_tool"
DATA=${SURFTEX_DATA:-data}
SEED=${SEED:-0}
LEVELS=${LEVELS:-4}
PLANE=${PLANE:-128}
FACES=${FACES:-24000}
SAMPLE_MAX=${SAMPLE_MAX:-128}
QUERIES=${QUERIES:-8000}
METHODS=${METHODS:-"paper greedy no-replacement random-init wei-levoy triplanar"}
# Configurations beyond the methods: ";"-separated "LABEL=FLAGS", shown as LABEL: the paper's
# method plus FLAGS, or FLAGS alone where they name a --method; e.g. the coherence bias of
# docs/method.md ("Structure") and the default method, appearance with its defaults ("Defaults").
VARIANTS=${VARIANTS-"coherent=--coherence 1 --passes 2;appearance=--method appearance"}
TEXTURES=${TEXTURES:-$(cd "$DATA/textures" && ls *.png | sed 's/\.png$//')}
MESHES=${MESHES:-"bunny mech_holes"}
MESH_TEXTURES=${MESH_TEXTURES:-"burlwood walnut_burl"}

for f in "$CLI" "$TOOL"; do
  [ -x "$f" ] || { echo "report: $f is missing; run 'make build' first" >&2; exit 1; }
done
R=report
rm -rf "$R"
mkdir -p "$R/img" "$R/data"
M="$R/manifest.tsv"
: > "$M"
t_start=$(date +%s)
runs=0
variants=()
[ -n "$VARIANTS" ] && IFS=';' read -r -a variants <<< "$VARIANTS"
commit="$(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
if [ -n "$(git status --porcelain --untracked-files=no 2>/dev/null)" ]; then commit="$commit (+ uncommitted changes)"; fi

# sample NAME -> report/img/NAME_sample.png (reduced to SAMPLE_MAX), prints "note"
prepare_sample() {
  local name=$1 size
  size=$("$TOOL" fit "$DATA/textures/$name.png" "$R/img/${name}_sample.png" "$SAMPLE_MAX")
  local orig
  orig=$("$TOOL" fit "$DATA/textures/$name.png" "$R/data/.probe.png" 100000)
  rm -f "$R/data/.probe.png"
  if [ "$size" != "$orig" ]; then
    echo "sample ${orig% *} px reduced 2:1 to ${size% *} px (SAMPLE_MAX=$SAMPLE_MAX)"
  else
    echo "sample ${size% *} px"
  fi
}

# run_case GROUP LABEL SAMPLE METHOD_FLAGS TARGET_ARGS... (METHOD_FLAGS: one word-split string)
run_case() {
  local group=$1 method=$2 sample=$3
  local -a mflags
  read -r -a mflags <<< "$4"
  shift 4
  local base="$R/data/${group//\//_}_$method" img="img/${group//\//_}_$method.png"
  local cmd="surftex synth --sample $sample $* --levels $LEVELS --seed $SEED ${mflags[*]} --out $img"
  local t0=$(date +%s)
  "$CLI" synth --sample "$sample" "$@" --levels "$LEVELS" --seed "$SEED" "${mflags[@]}" \
    --out "$R/$img" --out "$base.ply" --stats "$base.stats.json" --quiet
  "$CLI" eval --sample "$sample" --result "$base.ply" --stats "$base.stats.json" --queries "$QUERIES" --json \
    > "$base.eval.json"
  rm -f "$base.ply"
  if [[ $group == plane/* ]]; then  # the PNG itself: element sizes, spectrum, W1 against the pixels
    "$CLI" eval --sample "$sample" --result "$R/$img" --queries 1 --json > "$base.pix.eval.json"
  fi
  printf 'case\t%s\t%s\t%s\t%s\t%s\n' "$group" "$method" "$img" "data/$(basename "$base").eval.json" "$cmd" >> "$M"
  runs=$((runs + 1))
  echo "report: $group $method ($(( $(date +%s) - t0 )) s, $(( $(date +%s) - t_start )) s total)"
}

# variant_flags "LABEL=FLAGS" -> the method flags of the variant
variant_flags() {
  local f=${1#*=}
  if [[ " $f " == *" --method "* ]]; then echo "$f"; else echo "--method paper $f"; fi
}

for t in $TEXTURES; do
  note=$(prepare_sample "$t")
  printf 'group\tplane/%s\t%s: planar %d x %d\t%s\t%s\n' "$t" "$t" "$PLANE" "$PLANE" "img/${t}_sample.png" "$note" >> "$M"
  for m in $METHODS; do run_case "plane/$t" "$m" "$R/img/${t}_sample.png" "--method $m" --plane "$PLANE"; done
  for v in "${variants[@]}"; do run_case "plane/$t" "${v%%=*}" "$R/img/${t}_sample.png" "$(variant_flags "$v")" --plane "$PLANE"; done
done
for mesh in $MESHES; do
  for t in $MESH_TEXTURES; do
    [ -f "$R/img/${t}_sample.png" ] || note=$(prepare_sample "$t")
    printf 'group\t%s/%s\t%s on %s.obj, %s finest faces\t%s\t%s\n' "$mesh" "$t" "$t" "$mesh" "$FACES" "img/${t}_sample.png" \
      "render of the PLY; metrics on the PLY (hierarchy rebuilt from the face numbering)" >> "$M"
    for m in $METHODS; do run_case "$mesh/$t" "$m" "$R/img/${t}_sample.png" "--method $m" --mesh "$DATA/meshes/$mesh.obj" --faces "$FACES"; done
    for v in "${variants[@]}"; do
      run_case "$mesh/$t" "${v%%=*}" "$R/img/${t}_sample.png" "$(variant_flags "$v")" --mesh "$DATA/meshes/$mesh.obj" --faces "$FACES"
    done
  done
done

total=$(( $(date +%s) - t_start ))
{
  printf 'meta\tcommit\t%s\n' "$commit"
  printf 'meta\tdate\t%s\n' "$(date -u +%Y-%m-%dT%H:%MZ)"
  printf 'meta\tsettings\tseed %s, K = %s, planar %s x %s, meshes %s faces, samples at most %s px, eval --queries %s\n' \
    "$SEED" "$LEVELS" "$PLANE" "$PLANE" "$FACES" "$SAMPLE_MAX" "$QUERIES"
  printf 'meta\tmachine\t%s cores, %s runs in %s s (load average at the end: %s)\n' "$(nproc)" "$runs" "$total" \
    "$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)"
} > "$M.meta"
cat "$M.meta" "$M" > "$M.all" && mv "$M.all" "$M" && rm -f "$M.meta"
"$TOOL" html "$M" "$R"
echo "report: wrote $R/index.html ($runs runs, $total s)"
