#include "surftex/synth/matching_pass.h"

#include <algorithm>
#include <limits>
#include <omp.h>

#include "surftex/synth/search_approx.h"
#include "surftex/synth/search_exact.h"

namespace surftex {

namespace {

// The exact search can bound subtrees by their smallest count when told the counts only rise
// (ExactSearch::track_counts), which holds during a pass: tracked from the start of the pass,
// told of every rise (count_raised) as it is committed.
struct Tracking {
  const ExactSearch* exact;
  Tracking(const NeighbourSearch& s, const UsageCounter& u) : exact(dynamic_cast<const ExactSearch*>(&s)) {
    if (const auto* a = dynamic_cast<const ApproxSearch*>(&s)) exact = &a->index();
    if (exact) exact->track_counts(u.counts().data());
  }
  // Adds a choice to the counts and tells the search.
  void add(UsageCounter& u, std::int64_t candidate) const {
    u.add(static_cast<std::size_t>(candidate));
    if (exact) exact->count_raised(static_cast<std::size_t>(candidate));
  }
  ~Tracking() {
    if (exact) exact->track_counts(nullptr);
  }
};

void run_sequential(const MatchingPass& pass, const std::vector<std::int32_t>& order, std::int64_t from,
                    const NeighbourSearch& search, UsageCounter& usage) {
  Query q;
  const Tracking tracking(search, usage);
  const std::int64_t n = static_cast<std::int64_t>(order.size());
  for (std::int64_t i = from; i < n; ++i) {
    const Index f = order[i];
    pass.build_query(f, q);
    const Match m = search.find(q, usage.penalty());
    tracking.add(usage, m.candidate);
    pass.commit(f, m);
    if (pass.progress && (i + 1) % pass.progress_every == 0) pass.progress(i + 1);
  }
}

}  // namespace

std::int64_t speculative_batch_size(std::int64_t faces) {
  // About 36 * B / (2 * faces) of a batch conflicts with an earlier face of the same batch
  // (0.9% at faces / 2048); small levels still get batches big enough to share out. Measured
  // on the 200k planar target (faces searched again at commit time, serially: 4.6% at / 1024,
  // 2.4% at / 2048, 1.2% at / 4096, where the batches' ends start to cost as much).
  return std::clamp<std::int64_t>(faces / 2048, 32, 512);
}

void run_matching_pass(const MatchingPass& pass, const std::vector<std::int32_t>& order,
                       const NeighbourSearch& search, UsageCounter& usage, PassStats* stats) {
  const std::int64_t n = static_cast<std::int64_t>(order.size());
  PassStats local;
  local.faces = n;
  // The speculation below needs factors that never fall when a count rises (a non-decreasing
  // table: penalty_table with base >= 1), and the read sets of the faces.
  const std::vector<double>* table = usage.penalty().factor_sq;
  const bool monotone = table && std::is_sorted(table->begin(), table->end());
  // Batched whatever the number of threads (one thread too): for the exact searches batches
  // give the sequential result (below); for the approximate one, whose answer may depend on
  // other candidates' counts, they make the result a function of the batch size alone.
  if (omp_in_parallel() || !pass.reads || !monotone || n < 2) {
    run_sequential(pass, order, 0, search, usage);
    if (stats) *stats = local;
    return;
  }

  // Speculative batches. Faces order[s..e) are searched in parallel against the state left by
  // order[0..s), then committed in order. The result of face f = order[i] stays the sequential
  // one when
  //   (a) no face committed earlier in the batch is in f's read set, so f's query is the one
  //       the sequential pass builds (a commit of g changes the value of g only);
  //   (b) c_min is the one the batch started with; and
  //   (c) the count of f's chosen candidate j was not raised earlier in the batch.
  // Proof that (a)-(c) suffice: the speculative choice j minimised (penalised, index) over all
  // candidates with the counts at the start of the batch. Since then only counts of candidates
  // other than j rose (c), and with c_min unchanged (b) a higher count means the same or a
  // larger factor (the table is non-decreasing), so every other candidate's penalised
  // distance, its raw distance being unchanged (a), stayed or grew, while j's stayed the same.
  // j is still the strict minimum of (penalised, index): the sequential pass chooses it too,
  // at the same rotation (the rotation depends on the query alone). Faces that fail a check
  // are searched again at commit time against the current state, which is then exactly the
  // sequential one. With an exact search (brute, exact) the output therefore depends neither
  // on the batch size nor on the number of threads. The approximate search's answer is not a
  // minimum over all candidates, so the proof does not hold for it; the output is then defined
  // by these batches, whose size depends on n alone and whose checks do not depend on the
  // threads: it still does not depend on their number.
  const std::int64_t B = speculative_batch_size(n);
  const Index nf = pass.reads->num_faces();
  std::vector<std::int64_t> face_batch(static_cast<std::size_t>(nf), -1);  // batch that committed the face
  std::vector<std::int64_t> cand_batch(usage.counts().size(), -1);         // batch that raised the count
  std::vector<Query> queries(static_cast<std::size_t>(B));
  std::vector<Match> found(static_cast<std::size_t>(B));
  std::vector<std::pair<float, std::int32_t>> key(static_cast<std::size_t>(B));
  Query q;
  const int size = pass.reads->size;
  const Tracking tracking(search, usage);
  for (std::int64_t s = 0, batch = 0; s < n; s += B, ++batch) {
    const std::int64_t e = std::min(n, s + B);
    const Penalty p0 = usage.penalty();
    const std::uint32_t c_min0 = usage.c_min();
    const std::int64_t nb = e - s;
    #pragma omp parallel for schedule(static)
    for (std::int64_t i = 0; i < nb; ++i) {
      Query& qi = queries[static_cast<std::size_t>(i)];
      pass.build_query(order[s + i], qi);
      float sum = 0;
      for (int t = 0; t < qi.dim; ++t) sum += qi.rotated[t];
      key[static_cast<std::size_t>(i)] = {qi.has_wildcards ? -std::numeric_limits<float>::infinity() : sum,
                                          static_cast<std::int32_t>(i)};
    }
    // The queries with wild cards first (several times the work of the others: taken last,
    // one of them kept the other thread waiting), then similar queries (by their mean value,
    // roughly the first principal coordinate) one after the other, which read much of the same
    // index data; handed out one at a time. Only speed depends on this order, not results.
    std::sort(key.begin(), key.begin() + nb);
    #pragma omp parallel for schedule(dynamic, 1)
    for (std::int64_t j = 0; j < nb; ++j) {
      const std::size_t i = static_cast<std::size_t>(key[static_cast<std::size_t>(j)].second);
      found[i] = search.find(queries[i], p0);
    }
    for (std::int64_t i = s; i < e; ++i) {
      const Index f = order[i];
      Match m = found[static_cast<std::size_t>(i - s)];
      bool valid = usage.c_min() == c_min0 && m.candidate >= 0 &&
                   cand_batch[static_cast<std::size_t>(m.candidate)] != batch;
      if (valid) {
        const Index* nb = pass.reads->of(f);
        for (int t = 0; t < size && valid; ++t) valid = nb[t] == kNone || face_batch[nb[t]] != batch;
      }
      if (!valid) {
        pass.build_query(f, q);
        m = search.find(q, usage.penalty());
        ++local.researched;
      }
      tracking.add(usage, m.candidate);
      cand_batch[static_cast<std::size_t>(m.candidate)] = batch;
      face_batch[f] = batch;
      pass.commit(f, m);
      if (pass.progress && (i + 1) % pass.progress_every == 0) pass.progress(i + 1);
    }
  }
  if (stats) *stats = local;
}

}  // namespace surftex
