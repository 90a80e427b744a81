// The exact search's traversal (search_exact.h): an unmasked query's depth-first descent of
// the kd-tree (or best-first, with a leaf limit), a masked query's leaves in increasing
// triangle bound, each leaf handed to the leaf scan (search_exact_scan.h).
#pragma once

#include "surftex/synth/search_exact_counts.h"
#include "surftex/synth/search_exact_query.h"
#include "surftex/synth/search_exact_scan.h"

namespace surftex::exact {

/// One query against the index: `best` becomes the best match found (the reference's with
/// max_leaves <= 0 and slack 1). Resets `s` first; its counters (evaluations, visits,
/// lanes_measured) then hold this query's. Returns whether max_leaves stopped it. The query
/// must have the index's dimension (checked by the caller).
bool run_query(const ExactIndex& ix, const CountTracker& tracker, const LeafScan& scan, const Query& q, const Penalty& p,
               int max_leaves, double slack, Scratch& s, Match& best);

}  // namespace surftex::exact
