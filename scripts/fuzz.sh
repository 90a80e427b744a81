#!/usr/bin/env bash
# Builds the libFuzzer target for the mesh readers (fuzz/) with clang + AddressSanitizer in
# build-fuzz/, makes a seed corpus from the small meshes of data/ converted to every
# format, and fuzzes for the given number of seconds (default 60).
# Usage: scripts/fuzz.sh [SECONDS] [extra libFuzzer flags...]
# The corpus, the crash artifacts and the log go to a fresh /tmp/surftex-fuzz-run-* directory.
set -euo pipefail
seconds=${1:-60}
shift || true
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
data=$(cd "$root/data/meshes" && pwd)
build=$root/build-fuzz

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
  -DSURFTEX_BUILD_FUZZ=ON -DSURFTEX_BUILD_TESTS=OFF -DSURFTEX_BUILD_BENCH=OFF -DSURFTEX_NATIVE=OFF >/dev/null
cmake --build "$build" -j2 --target fuzz_mesh_reader make_seed_corpus

work=$(mktemp -d /tmp/surftex-fuzz-run-XXXXXX)
mkdir -p "$work/corpus" "$work/artifacts"
"$build/fuzz/make_seed_corpus" "$work/seeds" "$data/teapot_unclean.obj" "$data/sphere.obj"
echo "fuzz.sh: $(ls "$work/seeds" | wc -l) seeds in $work/seeds; artifacts in $work/artifacts" >&2

# allocator_may_return_null: a huge allocation becomes std::bad_alloc (which the readers turn
# into FormatError) instead of an ASan abort; -rss_limit_mb still catches real memory blow-ups.
# fuzz/lsan.supp: a leak inside assimp's STL importer (see there).
ASAN_OPTIONS=allocator_may_return_null=1:detect_leaks=1 LSAN_OPTIONS=suppressions=$root/fuzz/lsan.supp \
  "$build/fuzz/fuzz_mesh_reader" "$work/corpus" "$work/seeds" \
  -max_total_time="$seconds" -max_len=32768 -timeout=20 -rss_limit_mb=2560 \
  -artifact_prefix="$work/artifacts/" -print_final_stats=1 "$@" 2>&1 | tee "$work/fuzz.log" | grep -v '^#[0-9]*.*\(NEW\|REDUCE\|pulse\)' || true
echo "fuzz.sh: log $work/fuzz.log; crashes: $(ls "$work/artifacts" | wc -l)" >&2
