// One pass of neighbourhood matching over the faces of a level, in a given order
// (paper section 5.1: "each face is visited in random order and its value is updated").
//
// The pass is defined sequentially: face order[n] is matched against the values left by
// faces order[0..n-1] and the counts they added. An implementation may run queries in
// parallel only if the result is the same as this sequential definition, whatever the number
// of threads.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "surftex/hierarchy/neighbourhood.h"
#include "surftex/synth/search.h"

namespace surftex {

struct MatchingPass {
  /// The faces whose values a query of face f reads at this level (N.of(f)); a commit of face g
  /// changes the value of g only.
  const Neighbourhoods* reads = nullptr;
  /// Builds the query of face f from the current values. Must be safe to call concurrently.
  std::function<void(Index f, Query& q)> build_query;
  /// When set, replaces `among` with the candidates the query of face f chooses from
  /// (NeighbourSearch::find_among; empty: all), read from the same state as build_query's
  /// values; called right after build_query. Must be safe to call concurrently.
  std::function<void(Index f, std::vector<std::int64_t>& among)> candidates_of;
  /// > 1: the coherence bias (NeighbourSearch::find_coherent with this factor on squared
  /// distances) between the best of candidates_of's list and the best overall; 1: find_among.
  double coherence_factor = 1.0;
  /// Applies the match of face f (writes the value of f and anything no query reads).
  std::function<void(Index f, const Match& m)> commit;
  /// Called with the number of faces done, every `progress_every` faces.
  std::function<void(std::int64_t done)> progress;
  std::int64_t progress_every = 2048;
  /// Largest speculative batch; 0: speculative_batch_size(n). (The exact searches' output does
  /// not depend on it; tests set it to make small levels adapt their batches.)
  std::int64_t max_batch = 0;
};

/// What a pass did (for benchmarks and tests).
struct PassStats {
  std::int64_t faces = 0;
  std::int64_t researched = 0;  ///< speculative results found invalid and searched again
  std::int64_t ahead = 0;       ///< of those, searched ahead of their turn (with an earlier face's)
  std::int64_t ahead_kept = 0;  ///< results searched ahead that passed the checks at their turn
  std::int64_t batches = 0;     ///< speculative batches
  std::int64_t min_batch = 0;   ///< the smallest batch size used (the last batch aside)
};

/// Runs the pass over `order`, using `search` and adding every choice to `usage`. The pass
/// calls the search's pass hooks: begin_pass(usage) first, count_raised after every choice
/// is added, end_pass at the end (also when an exception leaves the pass).
///
/// With `reads` set and a non-decreasing penalty table the pass is speculative, on all OpenMP
/// threads: batches of up to speculative_batch_size(n) faces are searched in parallel against the
/// state at the start of the batch and committed in order, and a face whose result could differ
/// from the sequential one is searched again at its turn, together with the next such faces of
/// the batch, which are then checked again at theirs (see matching_pass.cpp for the proof).
/// With an exact search (brute, exact) the output is the sequential definition's; with the
/// approximate one it is a function of the batches and groups (of n and the checks' outcomes);
/// either way it does not depend on the number of threads. `search.find_among`, `build_query`
/// and `candidates_of` are called concurrently; `commit`, `progress` and the hooks only from
/// the calling thread, in order.
void run_matching_pass(const MatchingPass& pass, const std::vector<std::int32_t>& order,
                       NeighbourSearch& search, UsageCounter& usage, PassStats* stats = nullptr);

/// The largest number of faces per speculative batch for a pass over `faces` faces (a function
/// of the size alone); the pass halves and doubles its batches within that by the share of
/// their results that fail the checks.
std::int64_t speculative_batch_size(std::int64_t faces);

}  // namespace surftex
