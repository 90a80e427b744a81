#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) with clang + AddressSanitizer in build-fuzz/, writes their
# seed corpora (fuzz/make_seed_corpus.cpp, from data/), and fuzzes each target in turn, one job
# at a time, for SECONDS seconds each (default 60). Prints executions and rates per target.
# Usage: scripts/fuzz.sh [SECONDS] [extra libFuzzer flags...]
#   FUZZ_TARGETS="mesh_obj image_png" limits the targets (default: all of them).
#   FUZZ_RUNS=N stops each target after N executions (whichever of time and runs comes first).
# Seeds also include tests/regress/<target>/ (inputs that once crashed: test_untrusted replays
# them). Corpora, crash artifacts and logs go to a fresh /tmp/surftex-fuzz-run-* directory.
set -euo pipefail
seconds=${1:-60}
shift || true
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=$root/build-fuzz
all="mesh_obj mesh_ply mesh_off mesh_stl mesh_gltf mesh_glb image_png image_jpeg eval_result"
targets=${FUZZ_TARGETS:-$all}

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
  -DSURFTEX_BUILD_FUZZ=ON -DSURFTEX_BUILD_TESTS=OFF -DSURFTEX_BUILD_BENCH=OFF -DSURFTEX_NATIVE=OFF >/dev/null
build_targets=(make_seed_corpus)
for t in $targets; do build_targets+=("fuzz_$t"); done
cmake --build "$build" -j2 --target "${build_targets[@]}"

work=$(mktemp -d /tmp/surftex-fuzz-run-XXXXXX)
ASAN_OPTIONS=detect_leaks=0 "$build/fuzz/make_seed_corpus" "$work/seeds" \
  "$root/data/meshes/teapot_unclean.obj" "$root/data/meshes/sphere.obj" \
  "$root/data/textures/granite.png" "$root/data/textures/bricks.png"

# allocator_may_return_null: a huge allocation becomes std::bad_alloc (which the readers turn
# into FormatError) instead of an ASan abort; -rss_limit_mb still catches real memory blow-ups.
# fuzz/lsan.supp: a leak inside assimp's STL importer (see there).
# quarantine_size_mb=16 (default 256): freed memory waits in ASan's quarantine before reuse, and
# cycling inputs through 256 MiB of it meant fresh pages (page faults, allocator refills) for
# most allocations: the OBJ target ran at 214 executions per second with it, 500 with 16 MiB.
# A use after free is still caught while the freed block is among the last 16 MiB freed, which
# covers the whole of one small input's allocations.
export ASAN_OPTIONS=allocator_may_return_null=1:detect_leaks=1:quarantine_size_mb=16
export LSAN_OPTIONS=suppressions=$root/fuzz/lsan.supp
runs=()
if [ -n "${FUZZ_RUNS:-}" ]; then runs=(-runs="$FUZZ_RUNS"); fi
summary=$work/summary.txt
printf '%-12s %12s %10s %8s %6s\n' target executions exec/s seconds crashes >"$summary"
for t in $targets; do
  mkdir -p "$work/corpus/$t" "$work/artifacts/$t"
  seeds=("$work/seeds/$t")
  if [ -d "$root/tests/regress/$t" ]; then seeds+=("$root/tests/regress/$t"); fi
  # assimp 5.2.5's STL importer leaks when it throws (fuzz/lsan.supp): libFuzzer then runs a full
  # leak scan after most inputs, which held this target at ~30 executions per second.
  leaks=()
  if [ "$t" = mesh_stl ]; then leaks=(-detect_leaks=0); fi
  log=$work/$t.log
  start=$(date +%s)
  "$build/fuzz/fuzz_$t" "$work/corpus/$t" "${seeds[@]}" -max_total_time="$seconds" "${runs[@]}" \
    -max_len=32768 -timeout=10 -rss_limit_mb=2560 -artifact_prefix="$work/artifacts/$t/" -print_final_stats=1 \
    "${leaks[@]}" "$@" >"$log" 2>&1 || true
  elapsed=$(( $(date +%s) - start ))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  crashes=$(find "$work/artifacts/$t" -type f | wc -l)
  printf '%-12s %12s %10s %8s %6s\n' "$t" "${execs:-?}" "${rate:-?}" "$elapsed" "$crashes" | tee -a "$summary"
done
echo "fuzz.sh: logs, corpora and artifacts in $work" >&2
cat "$summary"
