#include "surftex/synth/matching_pass.h"

#include <algorithm>
#include <limits>
#include <omp.h>

namespace surftex {

namespace {

// The search's pass hooks (NeighbourSearch::begin_pass ...): the counts only rise during a
// pass, and the search is told of every rise as it is committed (the exact search bounds
// subtrees by their smallest count with that).
class PassHooks {
 public:
  PassHooks(NeighbourSearch& search, UsageCounter& usage) : search_(search), usage_(usage) { search_.begin_pass(usage_); }
  ~PassHooks() { search_.end_pass(); }
  PassHooks(const PassHooks&) = delete;
  PassHooks& operator=(const PassHooks&) = delete;
  // Adds a choice to the counts and tells the search.
  void add(std::int64_t candidate) {
    usage_.add(static_cast<std::size_t>(candidate));
    search_.count_raised(static_cast<std::size_t>(candidate));
  }

 private:
  NeighbourSearch& search_;
  UsageCounter& usage_;
};

// The match of a prepared query: find_among, or the coherence bias between that list's best and
// the best overall.
Match choose(const MatchingPass& pass, const NeighbourSearch& search, const Query& q, const Penalty& p,
             const std::vector<std::int64_t>& among) {
  return pass.coherence_factor > 1.0 ? search.find_coherent(q, p, among, pass.coherence_factor)
                                     : search.find_among(q, p, among);
}

// The query of face f and the candidates it chooses from.
void prepare(const MatchingPass& pass, Index f, Query& q, std::vector<std::int64_t>& among) {
  pass.build_query(f, q);
  if (pass.candidates_of) pass.candidates_of(f, among);
}

void run_sequential(const MatchingPass& pass, const std::vector<std::int32_t>& order, std::int64_t from,
                    NeighbourSearch& search, UsageCounter& usage) {
  Query q;
  std::vector<std::int64_t> among;
  PassHooks hooks(search, usage);
  const std::int64_t n = static_cast<std::int64_t>(order.size());
  for (std::int64_t i = from; i < n; ++i) {
    const Index f = order[i];
    prepare(pass, f, q, among);
    const Match m = choose(pass, search, q, usage.penalty(), among);
    hooks.add(m.candidate);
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
                       NeighbourSearch& search, UsageCounter& usage, PassStats* stats) {
  const std::int64_t n = static_cast<std::int64_t>(order.size());
  PassStats local;
  local.faces = n;
  // The speculation below needs factors that never fall when a count rises (a non-decreasing
  // table: penalty_table with base >= 1), and the read sets of the faces.
  const std::vector<double>* table = usage.penalty().factor_sq;
  const bool monotone = table && std::is_sorted(table->begin(), table->end());
  // Batched whatever the number of threads (one thread too): for the exact searches batches
  // give the sequential result (below); for the approximate one, whose answer may depend on
  // other candidates' counts, they make the result a function of the batches (of n and of
  // the checks' outcomes, below).
  if (omp_in_parallel() || !pass.reads || !monotone || n < 2) {
    run_sequential(pass, order, 0, search, usage);
    if (stats) *stats = local;
    return;
  }

  // Speculative batches. Positions in `order` are the pass's clock: a result has snapshot t
  // when it was searched against the state left by order[0..t). Faces order[s..e) are searched
  // in parallel against the state left by order[0..s) (snapshot s), then committed in order.
  // The result of face f = order[i], snapshot t, stays the sequential one when
  //   (a) no face committed at a position >= t is in f's read set, so f's query is the one
  //       the sequential pass builds (a commit of g changes the value of g only);
  //   (b) c_min did not change at a position >= t; and
  //   (c) the count of f's chosen candidate j was not raised at a position >= t.
  // Proof that (a)-(c) suffice: the speculative choice j minimised (penalised, index) over all
  // candidates with the counts at snapshot t. Since then only counts of candidates other than
  // j rose (c), and with c_min unchanged (b) a higher count means the same or a larger factor
  // (the table is non-decreasing), so every other candidate's penalised distance, its raw
  // distance being unchanged (a), stayed or grew, while j's stayed the same. j is still the
  // strict minimum of (penalised, index): the sequential pass chooses it too, at the same
  // rotation (the rotation depends on the query alone).
  //
  // A face that fails a check is searched again at its turn, against the current state
  // (snapshot i: then exactly the sequential answer). So that the other threads do not wait,
  // the next faces of the batch whose results have already failed a check (a failed check
  // stays failed; each of them would be searched again at its turn anyway) are searched with
  // it, kResearchGroup in all, against the same state; their new results have snapshot i and
  // are checked again at their turn like any other (measured on the 1M-face bunny: 98% pass).
  // Faces that read a face of the group are left out of it: the earlier one's commit would
  // fail their check for sure.
  //
  // With an exact search (brute, exact) the output therefore depends neither on the batch
  // size nor on the group size nor on the number of threads. The approximate search's answer
  // is not a minimum over all candidates, so the proof does not hold for it; the output is
  // then defined by these batches and groups, whose sizes depend on n and on the outcomes of
  // the checks, neither of which depends on the threads: it still does not depend on their
  // number.
  //
  // Decision: groups of 8 (4 searches per thread on this 2-core machine). On the 1M-face
  // bunny's finest level 9.3% of the faces failed a check in batches of 483 (mostly (c): late
  // in a round of the counts many faces of a batch want the same few least-used candidates);
  // searched one at a time, on one thread, they took 10 s of its 55 s.
  //
  // The batch size adapts to the share of the last batch's results that failed a check (a
  // function of the state, not of the threads): halved above 2 kTargetFailures, doubled below
  // kTargetFailures / 2, within [min(32, B), B], B = speculative_batch_size(n). With batches
  // of 483 throughout, 21-25% of the 1M bunny's faces fail while 1,000-8,000 candidates are
  // left at c_min; adapted, 3-4% fail everywhere, and the finest level searches 1,033,097
  // times instead of 1,087,816.
  constexpr int kResearchGroup = 8;
  constexpr std::int64_t kAhead = 8;  // positions between a commit's prefetches and its checks
  constexpr double kTargetFailures = 0.03;
  const std::int64_t B = pass.max_batch > 0 ? pass.max_batch : speculative_batch_size(n);
  const std::int64_t B_min = std::min<std::int64_t>(32, B);
  const Index nf = pass.reads->num_faces();
  std::vector<std::int64_t> face_time(static_cast<std::size_t>(nf), -1);  // position of the face's commit
  std::vector<std::int64_t> cand_time(usage.counts().size(), -1);        // position of the count's last rise
  std::int64_t cmin_time = -1;                                            // position of c_min's last rise
  std::vector<Query> queries(static_cast<std::size_t>(B));
  std::vector<std::vector<std::int64_t>> among(static_cast<std::size_t>(B));
  std::vector<Match> found(static_cast<std::size_t>(B));
  std::vector<std::int64_t> snapshot(static_cast<std::size_t>(B));
  std::vector<std::pair<float, std::int32_t>> key(static_cast<std::size_t>(B));
  std::vector<std::int64_t> group;
  const int size = pass.reads->size;
  PassHooks hooks(search, usage);
  std::int64_t batch = B, failed = 0;  // the batch size and its results that failed a check
  for (std::int64_t s = 0; s < n; s += batch) {
    if (s > 0) {
      if (failed > 2 * kTargetFailures * batch) batch = std::max(B_min, batch / 2);
      else if (failed < kTargetFailures / 2 * batch) batch = std::min(B, batch * 2);
    }
    failed = 0;
    const std::int64_t e = std::min(n, s + batch);
    ++local.batches;
    if (e < n) local.min_batch = local.batches == 1 ? batch : std::min(local.min_batch, batch);
    const Penalty p0 = usage.penalty();
    const std::int64_t nb = e - s;
    #pragma omp parallel for schedule(static)
    for (std::int64_t i = 0; i < nb; ++i) {
      Query& qi = queries[static_cast<std::size_t>(i)];
      prepare(pass, order[s + i], qi, among[static_cast<std::size_t>(i)]);
      float sum = 0;
      for (int t = 0; t < qi.dim; ++t) sum += qi.rotated[t];
      key[static_cast<std::size_t>(i)] = {qi.has_wildcards ? -std::numeric_limits<float>::infinity() : sum,
                                          static_cast<std::int32_t>(i)};
      snapshot[static_cast<std::size_t>(i)] = s;
    }
    // The queries with wild cards first (several times the work of the others: taken last,
    // one of them kept the other thread waiting), then similar queries (by their mean value,
    // roughly the first principal coordinate) one after the other, which read much of the same
    // index data; handed out one at a time. Only speed depends on this order, not results.
    std::sort(key.begin(), key.begin() + nb);
    #pragma omp parallel for schedule(dynamic, 1)
    for (std::int64_t j = 0; j < nb; ++j) {
      const std::size_t i = static_cast<std::size_t>(key[static_cast<std::size_t>(j)].second);
      found[i] = choose(pass, search, queries[i], p0, among[i]);
    }
    // Checks (a)-(c) for the result of position i.
    auto still_valid = [&](std::int64_t i) {
      const std::int64_t t0 = snapshot[static_cast<std::size_t>(i - s)];
      const Match& m = found[static_cast<std::size_t>(i - s)];
      if (cmin_time >= t0 || m.candidate < 0 || cand_time[static_cast<std::size_t>(m.candidate)] >= t0) return false;
      const Index* rd = pass.reads->of(order[i]);
      for (int t = 0; t < size; ++t)
        if (rd[t] != kNone && face_time[rd[t]] >= t0) return false;
      return true;
    };
    auto reads_group = [&](std::int64_t j) {
      const Index* rd = pass.reads->of(order[j]);
      for (int t = 0; t < size; ++t)
        for (std::int64_t g : group)
          if (rd[t] == order[g]) return true;
      return false;
    };
    for (std::int64_t i = s; i < e; ++i) {
      // This loop runs on one thread and waits for memory (the checks read the commit
      // positions of 36 faces anywhere in the level): ask for a later position's data now.
      if (i + 2 * kAhead < e) __builtin_prefetch(pass.reads->of(order[i + 2 * kAhead]));
      if (i + kAhead < e) {
        const Index* rd = pass.reads->of(order[i + kAhead]);
        for (int t = 0; t < size; ++t)
          if (rd[t] != kNone) __builtin_prefetch(&face_time[rd[t]]);
        const std::int64_t c = found[static_cast<std::size_t>(i + kAhead - s)].candidate;
        if (c >= 0) __builtin_prefetch(&cand_time[static_cast<std::size_t>(c)]);
      }
      if (!still_valid(i)) {
        group.assign(1, i);
        for (std::int64_t j = i + 1; j < e && static_cast<int>(group.size()) < kResearchGroup; ++j)
          if (!still_valid(j) && !reads_group(j)) group.push_back(j);
        const std::int64_t ng = static_cast<std::int64_t>(group.size());
        for (std::int64_t g : group) failed += snapshot[static_cast<std::size_t>(g - s)] == s;
        const Penalty pi = usage.penalty();
        #pragma omp parallel for schedule(dynamic, 1) if (ng > 1)
        for (std::int64_t g = 0; g < ng; ++g) {
          const std::int64_t k = group[static_cast<std::size_t>(g)];
          const std::size_t r = static_cast<std::size_t>(k - s);
          prepare(pass, order[k], queries[r], among[r]);
          found[r] = choose(pass, search, queries[r], pi, among[r]);
          snapshot[r] = i;
        }
        local.researched += ng;
        local.ahead += ng - 1;
      } else if (snapshot[static_cast<std::size_t>(i - s)] != s) {
        ++local.ahead_kept;
      }
      const Index f = order[i];
      const Match& m = found[static_cast<std::size_t>(i - s)];
      const std::uint32_t c_min = usage.c_min();
      hooks.add(m.candidate);
      if (usage.c_min() != c_min) cmin_time = i;
      cand_time[static_cast<std::size_t>(m.candidate)] = i;
      face_time[f] = i;
      pass.commit(f, m);
      if (pass.progress && (i + 1) % pass.progress_every == 0) pass.progress(i + 1);
    }
  }
  if (stats) *stats = local;
}

}  // namespace surftex
