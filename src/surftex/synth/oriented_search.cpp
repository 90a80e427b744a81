#include "surftex/synth/oriented_search.h"

#include <algorithm>
#include <cmath>

#include "surftex/core/error.h"
#include "surftex/synth/search_approx.h"
#include "surftex/synth/search_exact.h"

namespace surftex {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;
// Subsets smaller than this get the brute-force search whatever the kind (the same answers by
// contract; an index over a handful of rows is all overhead).
constexpr std::size_t kSmallSubset = 64;

double wrap_deg(double a, double period) {  // into [0, period)
  double x = std::fmod(a, period);
  return x < 0 ? x + period : x;
}
}  // namespace

OrientedCandidates::OrientedCandidates(const Exemplar& ex, int k, SearchKind kind) {
  const CandidateSet& C = ex.candidates(k);
  const HierarchyLevel& L = ex.grid().level(k);
  const int dim = C.dim, sector = dim / 3;
  // Frame class of every candidate: alpha mod 120 (its key) and its shift j. Candidates of all
  // grids whose keys agree (within 1e-3 degrees: the same orientation up to rounding) form one
  // subset: the union is what a face is allowed either way, and one search over the union costs
  // less than one per grid.
  std::vector<double> alpha_of(C.size()), key_of(C.size());
  for (std::size_t c = 0; c < C.size(); ++c) {
    const CandidateRef& r = C.refs[c];
    const double psi = ex.grid_angle(r.grid) / kDeg;
    alpha_of[c] = wrap_deg(angle_in_frame(L, r.face, Vec3{std::cos(psi), std::sin(psi), 0.0}) * kDeg, 360.0);
    key_of[c] = wrap_deg(alpha_of[c], 120.0);
    if (key_of[c] > 120.0 - 1e-3) key_of[c] = 0.0;
  }
  std::vector<std::size_t> order(C.size());
  for (std::size_t c = 0; c < C.size(); ++c) order[c] = c;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key_of[a] < key_of[b]; });
  std::vector<std::vector<std::size_t>> classes;
  std::vector<double> class_key;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const std::size_t c = order[i];
    if (classes.empty() || key_of[c] - key_of[order[i - 1]] > 1e-3) {
      classes.emplace_back();
      class_key.push_back(key_of[c]);
    }
    classes.back().push_back(c);
  }
  std::vector<std::uint8_t> j_of(C.size());
  for (std::size_t q = 0; q < classes.size(); ++q) {
    std::sort(classes[q].begin(), classes[q].end());  // members in candidate order
    for (std::size_t c : classes[q])
      j_of[c] = static_cast<std::uint8_t>(((std::llround((alpha_of[c] - class_key[q]) / 120.0) % 3) + 3) % 3);
  }
  all_.neighbourhood = C.neighbourhood;
  all_.dim = C.dim;
  subsets_.reserve(classes.size());
  for (std::size_t q = 0; q < classes.size(); ++q) {
    const std::vector<std::size_t>& members = classes[q];
    Subset& s = subsets_.emplace_back();
    s.key_deg = class_key[q];
    s.offset = all_.refs.size();
    s.set.neighbourhood = C.neighbourhood;
    s.set.dim = dim;
    s.set.features.resize(members.size() * dim);
    for (std::size_t i = 0; i < members.size(); ++i) {
      const std::size_t c = members[i];
      const int j = j_of[c];
      s.set.refs.push_back(C.refs[c]);
      all_.refs.push_back(C.refs[c]);
      shift_.push_back(static_cast<std::uint8_t>(j));
      // Described from halfedge j: shifted sector s' is the face's sector (s' + j) % 3.
      float* out = s.set.features.data() + i * dim;
      for (int sp = 0; sp < 3; ++sp)
        std::copy_n(C.feature(c) + ((sp + j) % 3) * sector, sector, out + sp * sector);
    }
  }
  for (Subset& s : subsets_)
    s.search = s.set.size() < kSmallSubset ? std::make_unique<BruteForceSearch>(s.set) : make_search(kind, s.set);
}

OrientedSearch::OrientedSearch(const OrientedCandidates& cands, const HierarchyLevel& L, const std::vector<float>& angle,
                               int symmetry, double slack_deg)
    : NeighbourSearch(all_), c_(&cands) {  // (the base keeps all_'s address; it is filled below)
  check_symmetry(symmetry);
  const Index nf = L.num_faces();
  if (static_cast<Index>(angle.size()) != nf) throw InvalidArgument("the direction field does not match the level");
  const auto& S = cands.subsets();
  if (S.size() > 65535) throw InvalidArgument("too many candidate subsets");
  const double period = 360.0 / symmetry;
  const int np = static_cast<int>(S.size()) * 3;
  std::vector<Pair> buf(static_cast<std::size_t>(nf) * np);
  std::vector<int> count(nf);
  std::vector<double> err_of(nf);
  #pragma omp parallel for schedule(static)
  for (Index f = 0; f < nf; ++f) {
    double phi[3];
    for (int r = 0; r < 3; ++r) {
      const auto& t = L.mesh.faces[f];
      const Vec3 mid = (L.mesh.positions[t[r]] + L.mesh.positions[t[(r + 1) % 3]]) * 0.5;
      phi[r] = angle_in_frame(L, f, mid - L.centroid[f]) * kDeg;
    }
    const float a = angle[f];
    std::vector<double> err(np);
    double best = 1e300;
    for (int s = 0; s < static_cast<int>(S.size()); ++s)
      for (int r = 0; r < 3; ++r) {
        double e = 0;
        if (!std::isnan(a)) {
          e = wrap_deg(phi[r] + S[s].key_deg - a * kDeg, period);
          e = std::min(e, period - e);
        }
        err[3 * s + r] = e;
        best = std::min(best, e);
      }
    int n = 0;
    double sum = 0;
    // Ordered by rotation, then subset: the dispatch copies each rotation's values once.
    for (int r = 0; r < 3; ++r)
      for (int s = 0; s < static_cast<int>(S.size()); ++s)
        if (err[3 * s + r] <= best + slack_deg) {
          buf[static_cast<std::size_t>(f) * np + n++] = {static_cast<std::uint16_t>(s), static_cast<std::uint8_t>(r)};
          sum += err[3 * s + r];
        }
    count[f] = n;
    err_of[f] = sum / n;
  }
  start_.assign(static_cast<std::size_t>(nf) + 1, 0);
  for (Index f = 0; f < nf; ++f) start_[f + 1] = start_[f] + count[f];
  pairs_.resize(static_cast<std::size_t>(start_[nf]));
  double total = 0;
  for (Index f = 0; f < nf; ++f) {
    std::copy_n(buf.data() + static_cast<std::size_t>(f) * np, count[f], pairs_.data() + start_[f]);
    total += err_of[f];
  }
  mean_error_ = nf ? total / nf : 0;
  // The level's candidates: the subsets some face uses.
  std::vector<char> used(S.size(), 0);
  for (const Pair& p : pairs_) used[p.subset] = 1;
  all_.neighbourhood = cands.all().neighbourhood;
  all_.dim = cands.all().dim;
  offset_.assign(S.size(), -1);
  for (std::size_t si = 0; si < S.size(); ++si) {
    if (!used[si]) continue;
    offset_[si] = static_cast<std::int64_t>(all_.refs.size());
    used_offset_.push_back(offset_[si]);
    used_subset_.push_back(static_cast<std::uint16_t>(si));
    for (std::size_t i = 0; i < S[si].set.size(); ++i) {
      all_.refs.push_back(S[si].set.refs[i]);
      shift_.push_back(static_cast<std::uint8_t>(cands.shift(S[si].offset + i)));
    }
  }
}

namespace {
// The exact index under a subset's search, nullptr for a brute-force one (nothing to track).
ExactSearch* exact_index(NeighbourSearch* s) {
  if (auto* e = dynamic_cast<ExactSearch*>(s)) return e;
  // ApproxSearch exposes its index const only; the index is its own non-const member, and
  // track_counts is the documented non-const pass call (no search runs during it).
  if (auto* a = dynamic_cast<ApproxSearch*>(s)) return const_cast<ExactSearch*>(&a->index());
  return nullptr;
}
}  // namespace

void OrientedSearch::begin_pass(const UsageCounter& usage) {
  const std::uint32_t* counts = usage.counts().data();
  for (std::size_t u = 0; u < used_subset_.size(); ++u)
    if (ExactSearch* e = exact_index(c_->subsets()[used_subset_[u]].search.get())) e->track_counts(counts + used_offset_[u]);
}

void OrientedSearch::count_raised(std::size_t candidate) {
  const auto it = std::upper_bound(used_offset_.begin(), used_offset_.end(), static_cast<std::int64_t>(candidate));
  if (it == used_offset_.begin()) return;
  const std::size_t u = static_cast<std::size_t>(it - used_offset_.begin()) - 1;
  if (ExactSearch* e = exact_index(c_->subsets()[used_subset_[u]].search.get()))
    e->count_raised(candidate - static_cast<std::size_t>(used_offset_[u]));
}

void OrientedSearch::end_pass() {
  for (std::uint16_t si : used_subset_)
    if (ExactSearch* e = exact_index(c_->subsets()[si].search.get())) e->track_counts(nullptr);
}

double OrientedSearch::mean_pairs() const {
  const std::size_t nf = start_.size() - 1;
  return nf ? static_cast<double>(pairs_.size()) / nf : 0;
}

Match OrientedSearch::find(const Query& q, const Penalty& p) const {
  const std::size_t d = static_cast<std::size_t>(q.dim);
  const Index f = q.face;
  if (f < 0 || f + 1 >= static_cast<Index>(start_.size())) throw InvalidArgument("oriented search: the query names no face of the level");
  int n = 0;
  const Pair* pr = pairs(f, n);
  // One rotation's values in all three slots: the subset's search then measures that rotation
  // alone (min over identical slots = slot 0, ties to slot 0).
  thread_local Query sub;
  sub.dim = q.dim;
  sub.has_wildcards = q.has_wildcards;
  sub.rotated.resize(3 * d);
  sub.weight.resize(3 * d);
  int loaded = -1;
  Match best;
  const auto& S = c_->subsets();
  for (int i = 0; i < n; ++i) {
    const int r = pr[i].rotation;
    if (r != loaded) {
      for (int slot = 0; slot < 3; ++slot) {
        std::copy_n(q.rotated.data() + r * d, d, sub.rotated.data() + slot * d);
        std::copy_n(q.weight.data() + r * d, d, sub.weight.data() + slot * d);
      }
      loaded = r;
    }
    const OrientedCandidates::Subset& s = S[pr[i].subset];
    const std::int64_t off = offset_[pr[i].subset];
    Penalty ps = p;
    if (ps.counts) ps.counts += off;
    Match m = s.search->find(sub, ps);
    if (m.candidate < 0) continue;
    m.candidate += off;
    m.rotation = (r - shift_[static_cast<std::size_t>(m.candidate)] + 3) % 3;
    if (best.candidate < 0 || m.penalised < best.penalised ||
        (m.penalised == best.penalised &&
         (m.candidate < best.candidate || (m.candidate == best.candidate && m.rotation < best.rotation))))
      best = m;
  }
  return best;
}

}  // namespace surftex
