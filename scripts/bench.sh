#!/usr/bin/env bash
# make bench: synthesis with the brute, exact and approximate searches (bench/bench_synthesis.cpp)
# on planar targets, seed 1: about 50k finest faces from 64, 128 and 256 px samples, and 50k,
# 200k and 1M faces from the 128 px one. Each benchmark runs in its own process (its peak memory is its own); the summaries
# go to $OUT (default BUILD/bench_results.json), which is compared with bench/baseline.json.
#
# The brute force runs only where it ends within a few minutes on 2 cores: targets up to
# BRUTE_MAX faces (default 50k) from samples up to BRUTE_MAX_PX px (default 128). The whole
# run takes about 15 minutes on a quiet 2-core machine. Environment overrides:
#   FILTER=regex      only the benchmarks whose name matches (e.g. FILTER=128/200k)
#   BRUTE_MAX=200k    also the 200k brute run of the 40x target (about 6 more minutes)
#   OUT=file          where the results go; UPDATE_BASELINE=1 also copies them to the baseline
#   REPEAT=n          runs every exact and approximate benchmark n times (each in its own
#                     process) and keeps the run of median synthesis time (the machine's speed
#                     drifts by 10-25% within minutes; the brute force runs once, its minutes
#                     average over the drift)
set -euo pipefail
BUILD=${1:-build}
cd "$(dirname "$0")/.."
BIN="$BUILD/bench/bench_synthesis"
[ -x "$BIN" ] || { echo "bench: $BIN is missing; run 'make build' first" >&2; exit 1; }
OUT=${OUT:-$BUILD/bench_results.json}
FILTER=${FILTER:-.}
BRUTE_MAX=${BRUTE_MAX:-50k}
BRUTE_MAX_PX=${BRUTE_MAX_PX:-128}
REPEAT=${REPEAT:-1}
case "$REPEAT" in '' | *[!0-9]* | 0) echo "bench: REPEAT must be a positive integer, not '$REPEAT'" >&2; exit 2 ;; esac

size_of() { case "$1" in 50k) echo 50000 ;; 200k) echo 200000 ;; 1M) echo 1000000 ;; *) echo 0 ;; esac; }
LINES=$(mktemp)
ONE=$(mktemp)
trap 'rm -f "$LINES" "$ONE"' EXIT
start=$(date +%s)
for name in $("$BIN" --benchmark_list_tests | grep -E "$FILTER"); do
  short=${name%%/iterations*}
  IFS=/ read -r _ sample target search <<<"$short"
  px=${sample//[!0-9]/}
  if [ "$search" = brute ] && { [ "$(size_of "$target")" -gt "$(size_of "$BRUTE_MAX")" ] || [ "$px" -gt "$BRUTE_MAX_PX" ]; }; then
    continue
  fi
  echo "bench: $short" >&2
  runs=$REPEAT
  [ "$search" = brute ] && runs=1
  : >"$ONE"
  for _ in $(seq "$runs"); do
    "$BIN" --summary="$ONE" --benchmark_filter="^${short}/" --benchmark_format=console >&2
  done
  # The run of median s_total (the middle line when sorted by it).
  sed -E 's/.*"s_total":([0-9.eE+-]+).*/\1 &/' "$ONE" | sort -g -k1,1 | sed -n "$(((runs + 1) / 2))p" | cut -d' ' -f2- >>"$LINES"
done
{
  echo '{"machine": "'"$(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"'",'
  echo ' "date": "'"$(date -u +%Y-%m-%dT%H:%M:%SZ)"'",'
  echo ' "commit": "'"$(git rev-parse --short HEAD 2>/dev/null || echo unknown)"'",'
  echo ' "runs": ['
  sed '$!s/$/,/' "$LINES"
  echo ' ]}'
} >"$OUT"
echo "bench: $(($(date +%s) - start)) s; results in $OUT" >&2
if [ -f bench/baseline.json ]; then
  "$BIN" --compare bench/baseline.json "$OUT"
fi
if [ "${UPDATE_BASELINE:-0}" = 1 ]; then
  cp "$OUT" bench/baseline.json
  echo "bench: bench/baseline.json updated" >&2
fi
