#include "surftex/synth/search_exact.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <omp.h>
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include "surftex/core/error.h"

namespace surftex {

namespace {

constexpr int kLanes = 16;
// Safety margins of every pruning test (see the header): a bound b prunes a candidate of
// factor f only if sqrt(b) > sqrt(best / (f (1 - kRel))) + kAbs.
constexpr double kRel = 1e-4;
constexpr double kAbs = 1e-4;
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kInfD = std::numeric_limits<double>::infinity();

// One row of a block: 16 floats (GCC/Clang vector extension: one AVX-512, two AVX or four
// SSE registers, whatever the target has).
typedef float Lanes __attribute__((vector_size(64)));
typedef std::int32_t LaneInts __attribute__((vector_size(64)));
static_assert(sizeof(Lanes) == kLanes * sizeof(float));

inline Lanes load(const float* p) {
  Lanes v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline Lanes vmin(Lanes a, Lanes b) { return a < b ? a : b; }
inline Lanes vmax(Lanes a, Lanes b) { return a > b ? a : b; }
inline Lanes positive(Lanes a) { return vmax(a, Lanes{}); }
inline float hmin(Lanes v) {
  v = vmin(v, __builtin_shuffle(v, LaneInts{8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7}));
  v = vmin(v, __builtin_shuffle(v, LaneInts{4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11}));
  v = vmin(v, __builtin_shuffle(v, LaneInts{2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13}));
  v = vmin(v, __builtin_shuffle(v, LaneInts{1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14}));
  return v[0];
}
inline float hsum(Lanes v) {
  v += __builtin_shuffle(v, LaneInts{8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7});
  v += __builtin_shuffle(v, LaneInts{4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11});
  v += __builtin_shuffle(v, LaneInts{2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13});
  v += __builtin_shuffle(v, LaneInts{1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14});
  return v[0];
}
inline Lanes vsqrt(Lanes v) {
#if defined(__AVX512F__)
  __m512 x;
  std::memcpy(&x, &v, sizeof x);
  x = _mm512_maskz_sqrt_ps(static_cast<__mmask16>(0xFFFF), x);
  std::memcpy(&v, &x, sizeof x);
#elif defined(__AVX__)
  __m256 x[2];
  std::memcpy(x, &v, sizeof x);
  x[0] = _mm256_sqrt_ps(x[0]);
  x[1] = _mm256_sqrt_ps(x[1]);
  std::memcpy(&v, x, sizeof x);
#else
  for (int l = 0; l < kLanes; ++l) v[l] = std::sqrt(v[l]);
#endif
  return v;
}


// The largest raw bound that can still hold a candidate of factor f beating or tying `best`.
inline double threshold(double best, double f) {
  if (!(best < kInfD)) return kInfD;
  const double s = std::sqrt(best / (f * (1.0 - kRel))) + kAbs;
  return s * s;
}

// Same, as a float no smaller than the double.
inline float threshold_f(double best, double f) {
  const double t = threshold(best, f);
  if (!(t < 3e38)) return kInf;
  const float x = static_cast<float>(t);
  return static_cast<double>(x) >= t ? x : std::nextafter(x, kInf);
}

// The reference's order: lower penalised distance, then lower candidate index; a candidate
// is taken only with a finite penalised distance (BruteForceSearch starts from infinity).
inline void consider(Match& best, std::int64_t c, double pd, float d, int r) {
  if (pd < best.penalised || (pd == best.penalised && pd < kInfD && c < best.candidate)) {
    best.candidate = c;
    best.penalised = pd;
    best.raw = d;
    best.rotation = r;
  }
}

// Eigen-decomposition of a symmetric n x n matrix (row-major; destroyed) by cyclic Jacobi
// rotations: eigenvalues in w, eigenvectors in the columns of v (orthonormal to rounding).
void symmetric_eigen(std::vector<double>& a, int n, std::vector<double>& w, std::vector<double>& v) {
  v.assign(static_cast<std::size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i) v[i * n + i] = 1.0;
  double scale = 0;
  for (int i = 0; i < n; ++i) scale += a[i * n + i] * a[i * n + i];
  for (int sweep = 0; sweep < 60; ++sweep) {
    double off = 0;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) off += a[i * n + j] * a[i * n + j];
    if (off <= 1e-30 * scale || off == 0) break;
    for (int p = 0; p < n; ++p)
      for (int q = p + 1; q < n; ++q) {
        const double apq = a[p * n + q];
        if (std::abs(apq) < 1e-300) continue;
        const double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < n; ++k) {  // columns p, q
          const double akp = a[k * n + p], akq = a[k * n + q];
          a[k * n + p] = c * akp - s * akq;
          a[k * n + q] = s * akp + c * akq;
        }
        for (int k = 0; k < n; ++k) {  // rows p, q
          const double apk = a[p * n + k], aqk = a[q * n + k];
          a[p * n + k] = c * apk - s * aqk;
          a[q * n + k] = s * apk + c * aqk;
        }
        for (int k = 0; k < n; ++k) {
          const double vkp = v[k * n + p], vkq = v[k * n + q];
          v[k * n + p] = c * vkp - s * vkq;
          v[k * n + q] = s * vkp + c * vkq;
        }
      }
  }
  w.resize(n);
  for (int i = 0; i < n; ++i) w[i] = a[i * n + i];
}

}  // namespace

// Per-thread working memory of one query.
struct ExactSearch::Scratch {
  std::vector<float> y;   // 3 x dim: the rotations in the principal basis
  std::vector<float> yh;  // 3 x head stride: their first `dims` coordinates (zero padded)
  std::vector<float> yt;  // 3 x tail stride: their coordinates from dims2 on (zero padded)
  float res1[3] = {0, 0, 0}, res2[3] = {0, 0, 0};  // their norms beyond dims / dims2
  struct Survivor {
    std::size_t lane;
    float a[3];  // squared distance over coordinates [0, dims2) per rotation
  };
  std::vector<Survivor> survivors;
  struct Entry {
    float all;    // bound of every candidate below the node
    float low;    // bound of those with the tracked minimum count (tracked descents only)
    std::int32_t node;
    float key;    // the smaller of the two: nearer child first
  };
  std::vector<Entry> dfs;
  std::vector<std::pair<float, std::int32_t>> stack, order;
  std::vector<float> lb, dm;  // leaf bounds; masked distances to the leaf centroids (3 x leaves)
  std::vector<double> tmp;
  static constexpr std::size_t kThr = 8;
  float thr[kThr] = {};  // lane_thresholds' table, for best penalised distance thr_best
  alignas(64) float thr16[16] = {};  // the same, padded to 16 with its last entry
  double thr_best = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double>* thr_table = nullptr;
  double slack = 1;   // bounds are compared with slack * best (1: exact)
  double fmin = 1;    // smallest factor any candidate can have
  bool prune = true;  // false when the penalty table or the weights do not allow pruning
  bool lane_counts = false;  // lane_thresholds may read lane_count_ (a tracked descent)
  std::uint64_t exact = 0, visits = 0, lanes = 0;
};

ExactSearch::ExactSearch(const CandidateSet& C, const ExactSearchOptions& o) : c_(&C) {
  n_ = C.size();
  dim_ = C.dim;
  if (n_ == 0 || dim_ <= 0) throw InvalidArgument("exact search: the candidate set is empty");
  if (o.dims < 1 || o.dims2 < 0 || o.leaf_size < 1)
    throw InvalidArgument("exact search: dims and leaf size must be positive, dims2 not negative");
  if (n_ > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw InvalidArgument("exact search: too many candidates (at most 2^31 - 1)");
  if (C.features.size() != n_ * static_cast<std::size_t>(dim_))
    throw InvalidArgument("exact search: the candidate features are not candidates x dim floats");
  const int D = dim_;
  d1_ = std::min(o.dims, D);
  d2_ = std::clamp(o.dims2, d1_, D);
  hs_ = (d1_ + kLanes - 1) / kLanes * kLanes;
  ts_ = (D - d2_ + kLanes - 1) / kLanes * kLanes;
  const std::int64_t N = static_cast<std::int64_t>(n_);

  // --- PCA: mean over all candidates, covariance over an even stride of them, full basis.
  mean_.assign(D, 0.0);
  for (std::int64_t c = 0; c < N; ++c) {
    const float* x = C.feature(c);
    for (int t = 0; t < D; ++t) mean_[t] += x[t];
  }
  for (double& m : mean_) m /= static_cast<double>(N);
  const std::size_t S = std::min<std::size_t>(n_, std::max<std::size_t>(o.pca_sample, 1));
  std::vector<double> cov(static_cast<std::size_t>(D) * D, 0.0);
  #pragma omp parallel
  {
    std::vector<double> local(static_cast<std::size_t>(D) * D, 0.0), x(D);
    #pragma omp for schedule(static) nowait
    for (std::int64_t s = 0; s < static_cast<std::int64_t>(S); ++s) {
      const float* f = C.feature(static_cast<std::size_t>(s) * n_ / S);
      for (int t = 0; t < D; ++t) x[t] = f[t] - mean_[t];
      for (int i = 0; i < D; ++i) {
        const double xi = x[i];
        double* row = &local[static_cast<std::size_t>(i) * D];
        for (int j = i; j < D; ++j) row[j] += xi * x[j];
      }
    }
    // The basis need not be reproducible bit for bit (any orthonormal basis gives valid
    // bounds); the sum order only affects speed.
    #pragma omp critical(surftex_exact_cov)
    for (std::size_t i = 0; i < cov.size(); ++i) cov[i] += local[i];
  }
  for (int i = 0; i < D; ++i)
    for (int j = 0; j < i; ++j) cov[i * D + j] = cov[j * D + i];
  std::vector<double> w, v;
  symmetric_eigen(cov, D, w, v);
  std::vector<int> rank(D);
  std::iota(rank.begin(), rank.end(), 0);
  std::stable_sort(rank.begin(), rank.end(), [&](int a, int b) { return w[a] > w[b]; });
  basis_.assign(static_cast<std::size_t>(D) * D, 0.0);
  double total = 0, kept = 0;
  for (int i = 0; i < D; ++i) total += std::max(0.0, w[i]);
  for (int j = 0; j < D; ++j) {
    if (j < d1_) kept += std::max(0.0, w[rank[j]]);
    for (int t = 0; t < D; ++t) basis_[static_cast<std::size_t>(j) * D + t] = v[t * D + rank[j]];
  }
  explained_ = total > 0 ? kept / total : 1.0;

  // --- Every candidate in the principal basis (double, stored float) and its norms beyond
  // dims and dims2 (summed from the coordinates themselves: no cancellation).
  std::vector<float> pc(static_cast<std::size_t>(N) * D);
  std::vector<float> r1(N), r2(N);
  #pragma omp parallel
  {
    std::vector<double> x(D), y(D);
    #pragma omp for schedule(static)
    for (std::int64_t c = 0; c < N; ++c) {
      const float* f = C.feature(c);
      for (int t = 0; t < D; ++t) x[t] = f[t] - mean_[t];
      for (int j = 0; j < D; ++j) {
        const double* u = &basis_[static_cast<std::size_t>(j) * D];
        double s = 0;
        for (int t = 0; t < D; ++t) s += u[t] * x[t];
        y[j] = s;
        pc[static_cast<std::size_t>(c) * D + j] = static_cast<float>(s);
      }
      double tail = 0, t1 = 0, t2 = 0;
      for (int j = D - 1; j >= 0; --j) {
        tail += y[j] * y[j];
        if (j == d1_) t1 = tail;
        if (j == d2_) t2 = tail;
      }
      r1[c] = static_cast<float>(std::sqrt(t1));
      r2[c] = static_cast<float>(std::sqrt(t2));
    }
  }

  // --- kd-tree on the first `dims` coordinates: split the widest coordinate at its median
  // until a node holds at most leaf_size candidates. Nodes in depth-first order (the first
  // child follows its parent); each keeps the bounding box of its candidates' first `dims`
  // coordinates and the range of their norms beyond, rounded outwards.
  std::vector<std::int32_t> perm(N);
  std::iota(perm.begin(), perm.end(), 0);
  std::vector<std::vector<std::int32_t>> members;
  struct Work {
    std::int64_t lo, hi;
    std::int32_t parent;  // node whose second child this is (-1: first child or root)
  };
  std::vector<Work> work{{0, N, -1}};
  while (!work.empty()) {
    const Work wk = work.back();
    work.pop_back();
    const std::int32_t id = static_cast<std::int32_t>(nodes_.size());
    if (wk.parent >= 0) nodes_[wk.parent].second = id;
    nodes_.emplace_back();
    std::vector<float> lo(d1_, kInf), hi(d1_, -kInf);
    float rlo = kInf, rhi = 0;
    for (std::int64_t i = wk.lo; i < wk.hi; ++i) {
      const float* x = &pc[static_cast<std::size_t>(perm[i]) * D];
      for (int j = 0; j < d1_; ++j) {
        lo[j] = std::min(lo[j], x[j]);
        hi[j] = std::max(hi[j], x[j]);
      }
      rlo = std::min(rlo, r1[perm[i]]);
      rhi = std::max(rhi, r1[perm[i]]);
    }
    for (int j = 0; j < d1_; ++j) {
      box_.push_back(lo[j] - 1e-6f * std::abs(lo[j]) - 1e-7f);
      box_.push_back(hi[j] + 1e-6f * std::abs(hi[j]) + 1e-7f);
    }
    nodes_.back().res_lo = rlo * (1.f - 1e-6f);
    nodes_.back().res_hi = rhi * (1.f + 1e-6f);
    if (wk.hi - wk.lo <= o.leaf_size) {
      nodes_.back().leaf = static_cast<std::int32_t>(members.size());
      members.emplace_back(perm.begin() + wk.lo, perm.begin() + wk.hi);
      continue;
    }
    int split = 0;
    for (int j = 1; j < d1_; ++j)
      if (hi[j] - lo[j] > hi[split] - lo[split]) split = j;
    const std::int64_t mid = wk.lo + (wk.hi - wk.lo) / 2;
    std::nth_element(perm.begin() + wk.lo, perm.begin() + mid, perm.begin() + wk.hi, [&](std::int32_t a, std::int32_t b) {
      const float xa = pc[static_cast<std::size_t>(a) * D + split], xb = pc[static_cast<std::size_t>(b) * D + split];
      return xa < xb || (xa == xb && a < b);
    });
    work.push_back({mid, wk.hi, id});  // second child, built after the first
    work.push_back({wk.lo, mid, -1});
  }

  // --- Leaves: member blocks, and for queries with wild cards the full-space centroid and
  // radius of each leaf.
  const int m = static_cast<int>(members.size());
  mpad_ = (m + kLanes - 1) / kLanes * kLanes;
  clusters_.resize(m);
  mu_.assign(static_cast<std::size_t>(D) * mpad_, 0.f);
  mu_rad_.assign(mpad_, -1e30f);  // padding clusters: infinite bounds
  std::int64_t blocks = 0;
  for (int c = 0; c < m; ++c) {
    clusters_[c].first_block = static_cast<std::int32_t>(blocks);
    clusters_[c].num_blocks = static_cast<std::int32_t>((members[c].size() + kLanes - 1) / kLanes);
    blocks += clusters_[c].num_blocks;
  }
  const std::size_t lanes = static_cast<std::size_t>(blocks) * kLanes;
  // Padding lanes: far away in the first coordinates (never survive stage 1), id -1.
  head_.assign(lanes * d1_, 1e15f);
  mid_.assign(lanes * (d2_ - d1_), 0.f);
  tail_.assign(lanes * ts_, 0.f);
  feat_.assign(lanes * D, 0.f);
  res1_.assign(lanes, 0.f);
  res2_.assign(lanes, 0.f);
  mu_dist_.assign(lanes, 0.f);
  id_.assign(lanes, -1);
  constexpr double kUp = 1.0 + 1e-6;  // radii rounded up on top of the search's margins
  #pragma omp parallel for schedule(dynamic, 16)
  for (int c = 0; c < m; ++c) {
    const auto& mem = members[c];
    std::vector<double> mu(D, 0.0);
    for (std::int32_t a : mem) {
      const float* f = C.feature(a);
      for (int t = 0; t < D; ++t) mu[t] += f[t];
    }
    for (double& x : mu) x /= static_cast<double>(mem.size());
    for (int t = 0; t < D; ++t) mu_[static_cast<std::size_t>(t) * mpad_ + c] = static_cast<float>(mu[t]);
    double murad = 0;
    for (std::size_t i = 0; i < mem.size(); ++i) {
      const std::int32_t a = mem[i];
      const float* pa = &pc[static_cast<std::size_t>(a) * D];
      const float* f = C.feature(a);
      double sm = 0;
      for (int t = 0; t < D; ++t) {
        const double e = static_cast<double>(f[t]) - mu_[static_cast<std::size_t>(t) * mpad_ + c];
        sm += e * e;
      }
      murad = std::max(murad, std::sqrt(sm));
      const std::size_t lane = static_cast<std::size_t>(clusters_[c].first_block) * kLanes + i;
      const std::size_t b = lane / kLanes, l = lane % kLanes;
      for (int j = 0; j < d1_; ++j) head_[(b * d1_ + j) * kLanes + l] = pa[j];
      for (int j = d1_; j < d2_; ++j) mid_[(b * (d2_ - d1_) + (j - d1_)) * kLanes + l] = pa[j];
      std::copy(pa + d2_, pa + D, &tail_[lane * ts_]);
      for (int t = 0; t < D; ++t) feat_[(b * D + t) * kLanes + l] = f[t];
      res1_[lane] = r1[a];
      res2_[lane] = r2[a];
      mu_dist_[lane] = static_cast<float>(std::sqrt(sm) * kUp);
      id_[lane] = a;
    }
    mu_rad_[c] = static_cast<float>(murad * kUp);
  }
  // Node boxes padded to whole vectors (padding: (-inf, inf), which bounds nothing).
  std::vector<float> padded(nodes_.size() * 2 * hs_);
  for (std::size_t n = 0; n < nodes_.size(); ++n)
    for (int j = 0; j < hs_; ++j) {
      padded[n * 2 * hs_ + j] = j < d1_ ? box_[(n * d1_ + j) * 2] : -kInf;
      padded[n * 2 * hs_ + hs_ + j] = j < d1_ ? box_[(n * d1_ + j) * 2 + 1] : kInf;
    }
  box_.swap(padded);
}

SearchCounters ExactSearch::counters() const {
  SearchCounters s;
  s.queries = n_queries_.load();
  s.masked_queries = n_masked_.load();
  s.clusters_visited = n_clusters_.load();
  s.lanes_measured = n_lanes_.load();
  s.exact_evaluations = n_exact_.load();
  s.probe_limited = n_limited_.load();
  return s;
}

std::size_t ExactSearch::memory_bytes() const {
  const std::size_t floats = head_.size() + mid_.size() + tail_.size() + feat_.size() + res1_.size() + res2_.size() +
                             mu_dist_.size() +
                             mu_.size() + mu_rad_.size() + box_.size();
  return sizeof(float) * floats + sizeof(std::int32_t) * id_.size() + sizeof(double) * (basis_.size() + mean_.size()) +
         sizeof(Cluster) * clusters_.size() + sizeof(Node) * nodes_.size();
}

// The reference's own evaluation of lane `lane` (candidate id_[lane]) when its measured
// distance `dist` (within rounding of the true one) times its factor can still win or tie.
inline void ExactSearch::evaluate(std::size_t lane, float dist, const Query& q, const Penalty& p, Scratch& s,
                                  Match& best) const {
  const std::int64_t a = id_[lane];
  if (a < 0) return;
  const double f = p.factor(static_cast<std::size_t>(a));
  if (s.prune && static_cast<double>(dist) > threshold(s.slack * best.penalised, f)) return;
  float dd;
  int r;
  best_rotation(q, c_->feature(static_cast<std::size_t>(a)), dd, r);
  ++s.exact;
  consider(best, a, static_cast<double>(dd) * f, dd, r);
}

namespace {
// Adds the squared differences of coordinates [0, n) of three query rows to the per-lane
// accumulators of a block (coordinate-major, 16 lanes per coordinate).
inline void accumulate(const float* block, int n, const float* y0, const float* y1, const float* y2, Lanes& a0,
                       Lanes& a1, Lanes& a2) {
  // Two chains per rotation: the sums wait on half as many dependent additions.
  Lanes b0 = {}, b1 = {}, b2 = {};
  int j = 0;
  for (; j + 1 < n; j += 2) {
    const Lanes pj = load(block + static_cast<std::size_t>(j) * kLanes);
    const Lanes pk = load(block + static_cast<std::size_t>(j + 1) * kLanes);
    // p - y (not y - p): the scalar becomes an embedded broadcast operand of the subtraction
    // (one instruction instead of a broadcast and a subtraction); the square is the same bits.
    const Lanes e0 = pj - y0[j], e1 = pj - y1[j], e2 = pj - y2[j];
    const Lanes f0 = pk - y0[j + 1], f1 = pk - y1[j + 1], f2 = pk - y2[j + 1];
    a0 += e0 * e0;
    a1 += e1 * e1;
    a2 += e2 * e2;
    b0 += f0 * f0;
    b1 += f1 * f1;
    b2 += f2 * f2;
  }
  if (j < n) {
    const Lanes pj = load(block + static_cast<std::size_t>(j) * kLanes);
    const Lanes e0 = pj - y0[j], e1 = pj - y1[j], e2 = pj - y2[j];
    a0 += e0 * e0;
    a1 += e1 * e1;
    a2 += e2 * e2;
  }
  a0 += b0;
  a1 += b1;
  a2 += b2;
}

// Per-lane bound min_r (a_r + (q_r - res)^2).
inline Lanes stage_bound(Lanes a0, Lanes a1, Lanes a2, const float* q, const float* res) {
  const Lanes r = load(res);
  const Lanes g0 = q[0] - r, g1 = q[1] - r, g2 = q[2] - r;
  return vmin(a0 + g0 * g0, vmin(a1 + g1 * g1, a2 + g2 * g2));
}
}  // namespace

// Lower bound of every candidate below node n: min over rotations of the squared distance of
// the query's first coordinates to the node's box plus the gap of the trailing norms.
inline float ExactSearch::node_bound(std::int32_t n, const Scratch& s) const {
  return box_bound(&box_[static_cast<std::size_t>(n) * 2 * hs_], nodes_[n].res_lo, nodes_[n].res_hi, s);
}

inline float ExactSearch::box_bound(const float* b, float res_lo, float res_hi, const Scratch& s) const {
  float best = kInf;
  for (int r = 0; r < 3; ++r) {
    const float* y = &s.yh[static_cast<std::size_t>(r) * hs_];
    Lanes acc = {};
    for (int k = 0; k < hs_; k += kLanes) {
      const Lanes yk = load(y + k);
      const Lanes e = positive(vmax(load(b + k) - yk, yk - load(b + hs_ + k)));
      acc += e * e;
    }
    const float g = std::max(0.f, std::max(res_lo - s.res1[r], s.res1[r] - res_hi));
    best = std::min(best, hsum(acc) + g * g);
  }
  return best;
}

// Unmasked query, one leaf. For the 16 lanes of each block: stage 1 (coordinates [0, dims)
// plus the gap of the norms beyond), stage 2 (up to dims2) for blocks with a lane left; the
// lanes left are queued with a prefetch of their rows, then completed from their rows (the
// distance up to rounding) and evaluated with the reference's function if they can still win.
void ExactSearch::scan_cluster(int c, const Query& q, const Penalty& p, Scratch& s, Match& best) const {
  ++s.visits;
  const int D = dim_;
  const float* y0 = s.y.data();
  const float* y1 = y0 + D;
  const float* y2 = y1 + D;
  const Cluster& cl = clusters_[c];
  s.survivors.clear();
  const float t1 = s.prune ? threshold_f(s.slack * best.penalised, s.fmin) : kInf;
  const bool per_lane = s.prune && p.counts;
  for (std::int32_t b = cl.first_block; b < cl.first_block + cl.num_blocks; ++b) {
    const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
    Lanes a0 = {}, a1 = {}, a2 = {};
    accumulate(&head_[lb0 * d1_], d1_, y0, y1, y2, a0, a1, a2);
    const Lanes bound1 = stage_bound(a0, a1, a2, s.res1, &res1_[lb0]);
    if (!(hmin(bound1) <= t1)) continue;
    // Each lane's own threshold: its factor from its count (the penalty rules out most of
    // the candidates a pass has already used).
    Lanes tl;
    if (per_lane) {
      alignas(64) float th[kLanes];
      lane_thresholds(lb0, p, best, s, th);
      tl = load(th);
      if (!(hmin(tl - bound1) >= 0.f)) {
        const auto ok = bound1 <= tl;
        bool any = false;
        for (int l = 0; l < kLanes; ++l) any |= ok[l] != 0;
        if (!any) continue;
      }
    } else {
      tl = Lanes{} + t1;
    }
    accumulate(&mid_[lb0 * (d2_ - d1_)], d2_ - d1_, y0 + d1_, y1 + d1_, y2 + d1_, a0, a1, a2);
    const Lanes bound = stage_bound(a0, a1, a2, s.res2, &res2_[lb0]);
    if (!(hmin(bound - tl) <= 0.f)) continue;
    for (int l = 0; l < kLanes; ++l)
      if (bound[l] <= tl[l] && id_[lb0 + l] >= 0) {
        const std::size_t lane = lb0 + l;
        for (int k = 0; k < ts_; k += kLanes) __builtin_prefetch(&tail_[lane * ts_ + k]);
        s.survivors.push_back({lane, {a0[l], a1[l], a2[l]}});
      }
  }
  s.lanes += s.survivors.size();
  float t = t1;
  for (const Scratch::Survivor& sv : s.survivors) {
    const float* row = &tail_[sv.lane * ts_];
    Lanes u0 = {}, u1 = {}, u2 = {};
    for (int k = 0; k < ts_; k += kLanes) {
      const Lanes x = load(row + k);
      const Lanes e0 = load(&s.yt[k]) - x, e1 = load(&s.yt[ts_ + k]) - x, e2 = load(&s.yt[2 * ts_ + k]) - x;
      u0 += e0 * e0;
      u1 += e1 * e1;
      u2 += e2 * e2;
    }
    const float dist = std::min(sv.a[0] + hsum(u0), std::min(sv.a[1] + hsum(u1), sv.a[2] + hsum(u2)));
    if (!(dist <= t)) continue;
    const double before = best.penalised;
    evaluate(sv.lane, dist, q, p, s, best);
    if (s.prune && best.penalised != before) t = threshold_f(s.slack * best.penalised, s.fmin);
  }
}

// Refreshes s.thr (threshold by count - c_min, see lane_thresholds) for `best`; returns its size.
int ExactSearch::ensure_thresholds(const Penalty& p, const Match& best, Scratch& s) const {
  const std::vector<double>& table = *p.factor_sq;
  const int K = static_cast<int>(std::min<std::size_t>(table.size(), Scratch::kThr));
  if (s.thr_best != best.penalised || s.thr_table != &table) {
    for (int d = 0; d < K; ++d) {
      double f = table[d];
      if (d == K - 1)
        for (std::size_t e = d; e < table.size(); ++e) f = std::min(f, table[e]);
      s.thr[d] = threshold_f(s.slack * best.penalised, f);
    }
    for (int d = 0; d < kLanes; ++d) s.thr16[d] = s.thr[d < K ? d : K - 1];
    s.thr_best = best.penalised;
    s.thr_table = &table;
  }
  return K;
}

// Node i's smallest count m, and the box and trailing-norm range of its candidates whose count
// is m: for a leaf from its members' counts (copied to lane_count_), for an inner node the union
// of its children's with the same m.
void ExactSearch::track_node(std::size_t i, const std::uint32_t* counts) const {
  const std::size_t w = 2 * static_cast<std::size_t>(hs_);
  const Node& nd = nodes_[i];
  float* box = &low_box_[i * w];
  float& rlo = low_res_[2 * i];
  float& rhi = low_res_[2 * i + 1];
  std::fill(box, box + hs_, kInf);
  std::fill(box + hs_, box + w, -kInf);
  rlo = kInf;
  rhi = -kInf;
  if (nd.leaf < 0) {
    const std::uint32_t m = std::min(node_min_[i + 1], node_min_[nd.second]);
    node_min_[i] = m;
    for (const std::size_t c : {i + 1, static_cast<std::size_t>(nd.second)}) {
      if (node_min_[c] != m) continue;
      const float* cb = &low_box_[c * w];
      for (std::size_t j = 0; j < static_cast<std::size_t>(hs_); ++j) {
        box[j] = std::min(box[j], cb[j]);
        box[hs_ + j] = std::max(box[hs_ + j], cb[hs_ + j]);
      }
      rlo = std::min(rlo, low_res_[2 * c]);
      rhi = std::max(rhi, low_res_[2 * c + 1]);
    }
    return;
  }
  const Cluster& cl = clusters_[nd.leaf];
  const std::size_t l0 = static_cast<std::size_t>(cl.first_block) * kLanes;
  const std::size_t l1 = l0 + static_cast<std::size_t>(cl.num_blocks) * kLanes;
  std::uint32_t m = std::numeric_limits<std::uint32_t>::max();
  for (std::size_t l = l0; l < l1; ++l)
    if (id_[l] >= 0) m = std::min(m, lane_count_[l] = counts[id_[l]]);
  node_min_[i] = m;
  for (std::size_t l = l0; l < l1; ++l) {
    if (id_[l] < 0 || lane_count_[l] != m) continue;
    const std::size_t b = l / kLanes, ln = l % kLanes;
    for (int j = 0; j < d1_; ++j) {
      const float x = head_[(b * d1_ + j) * kLanes + ln];
      box[j] = std::min(box[j], x);
      box[hs_ + j] = std::max(box[hs_ + j], x);
    }
    rlo = std::min(rlo, res1_[l]);
    rhi = std::max(rhi, res1_[l]);
  }
  for (int j = 0; j < d1_; ++j) {  // rounded outwards like the node boxes
    box[j] -= 1e-6f * std::abs(box[j]) + 1e-7f;
    box[hs_ + j] += 1e-6f * std::abs(box[hs_ + j]) + 1e-7f;
  }
  for (int j = d1_; j < hs_; ++j) {  // padding bounds nothing
    box[j] = -kInf;
    box[hs_ + j] = kInf;
  }
  rlo *= 1.f - 1e-6f;
  rhi *= 1.f + 1e-6f;
}

void ExactSearch::track_counts(const std::uint32_t* counts) const {
  // Incremental when tracking the same array again (its counts only rose since): only the
  // leaves with a changed count and the nodes above them are recomputed, which gives the same
  // state as the full pass below (each node's state is a function of its candidates' counts).
  const bool again = counts && counts == tracked_;
  tracked_ = nullptr;
  if (!counts) return;
  const std::size_t nn = nodes_.size(), w = 2 * static_cast<std::size_t>(hs_);
  if (!again) {
    node_min_.resize(nn);
    lane_count_.assign(id_.size(), 0);  // padding lanes keep 0
    low_box_.resize(nn * w);
    low_res_.resize(nn * 2);
    for (std::size_t i = nn; i-- > 0;) track_node(i, counts);  // children follow their parent
    tracked_ = counts;
    return;
  }
  node_dirty_.assign(nn, 0);
  for (std::size_t i = nn; i-- > 0;) {
    const Node& nd = nodes_[i];
    bool changed;
    if (nd.leaf >= 0) {
      const Cluster& cl = clusters_[nd.leaf];
      const std::size_t l0 = static_cast<std::size_t>(cl.first_block) * kLanes;
      const std::size_t l1 = l0 + static_cast<std::size_t>(cl.num_blocks) * kLanes;
      changed = false;
      for (std::size_t l = l0; l < l1 && !changed; ++l) changed = id_[l] >= 0 && counts[id_[l]] != lane_count_[l];
    } else {
      changed = node_dirty_[i + 1] || node_dirty_[nd.second];
    }
    if (!changed) continue;
    track_node(i, counts);
    node_dirty_[i] = 1;
  }
  tracked_ = counts;
}

// Per-lane thresholds of block lanes [lane0, lane0 + 16): threshold(best, factor of the
// lane's candidate), from a small table by count - c_min refreshed when `best` changes; the
// last entry stands for every larger difference with the smallest of the remaining factors
// (a factor no larger than the lane's own, so the threshold is no smaller: conservative).
void ExactSearch::lane_thresholds(std::size_t lane0, const Penalty& p, const Match& best, Scratch& s,
                                  float* out) const {
  const int K = ensure_thresholds(p, best, s);
  const std::int32_t* ids = &id_[lane0];
#if defined(__AVX512F__)
  // The same, 16 lanes at once: gather the counts, clamp count - c_min to K - 1, permute the
  // table (padding lanes: -inf).
  static_assert(Scratch::kThr <= kLanes);
  const __m512i id = _mm512_loadu_si512(ids);
  const __mmask16 valid = _mm512_cmpge_epi32_mask(id, _mm512_setzero_si512());
  // Tracked descents read the counts from their lane-ordered copy (one load instead of a
  // gather); a copy older than the current counts holds lower ones, so count - c_min (at
  // least 0) is no larger, the factor no larger (the table is sorted when tracked) and the
  // threshold no smaller: conservative.
  const __m512i cnt = s.lane_counts ? _mm512_loadu_si512(&lane_count_[lane0])
                                    : _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), valid, id, p.counts, 4);
  // (maskz forms: GCC 12 warns about the undefined source of the plain ones.)
  const __mmask16 all = static_cast<__mmask16>(0xFFFF);
  const __m512i diff = _mm512_maskz_max_epi32(all, _mm512_sub_epi32(cnt, _mm512_set1_epi32(static_cast<int>(p.c_min))),
                                               _mm512_setzero_si512());
  const __m512i d = _mm512_maskz_min_epu32(all, diff, _mm512_set1_epi32(K - 1));
  const __m512 t = _mm512_maskz_permutexvar_ps(all, d, _mm512_load_ps(s.thr16));
  _mm512_storeu_ps(out, _mm512_mask_blend_ps(valid, _mm512_set1_ps(-kInf), t));
#else
  for (int l = 0; l < kLanes; ++l) {
    if (ids[l] < 0) {
      out[l] = -kInf;
      continue;
    }
    const std::uint32_t d = p.counts[ids[l]] - p.c_min;
    out[l] = s.thr[d < static_cast<std::uint32_t>(K - 1) ? d : K - 1];
  }
#endif
}

// The smallest penalty factor of the members of leaf c (stops early at `floor`).
double ExactSearch::min_factor(int c, const Penalty& p, double floor) const {
  const Cluster& cl = clusters_[c];
  const std::size_t l0 = static_cast<std::size_t>(cl.first_block) * kLanes;
  const std::size_t l1 = l0 + static_cast<std::size_t>(cl.num_blocks) * kLanes;
  double f = kInfD;
  for (std::size_t l = l0; l < l1 && f > floor; ++l)
    if (id_[l] >= 0) f = std::min(f, p.factor(static_cast<std::size_t>(id_[l])));
  return f;
}

// Asks for the stage-1 data of leaf c.
inline void ExactSearch::prefetch_leaf(int c) const {
  const Cluster& cl = clusters_[c];
  const float* base = &head_[static_cast<std::size_t>(cl.first_block) * d1_ * kLanes];
  const std::size_t lines = static_cast<std::size_t>(d1_) * cl.num_blocks;
  for (std::size_t i = 0; i < lines; ++i) __builtin_prefetch(base + i * kLanes);
}

// Unmasked query, exact: depth-first descent of the kd-tree, nearer child first, skipping
// every node that cannot hold a candidate whose bound times its factor is within the best
// penalised distance found. Untracked: a node's bound against the table's smallest factor.
// Tracked (track_counts, counts only rose since): the candidates of a node with its tracked
// minimum count m lie in its low box and have a factor of at least f(m), the others one of at
// least f(m + 1) (the table does not decrease); a node is out when neither part can win.
void ExactSearch::descend(const Query& q, const Penalty& p, Scratch& s, Match& best) const {
  const bool tracked = s.prune && p.counts && p.counts == tracked_ &&
                       std::is_sorted(p.factor_sq->begin(), p.factor_sq->end());
  s.lane_counts = tracked;
  auto& stack = s.dfs;
  stack.clear();
  stack.push_back({0.f, -kInf, 0, 0});
  // Whether entry e can still hold a winner: its full bound against the threshold of the
  // factor of its second part (untracked: the smallest factor), its low box against the
  // factor of its minimum.
  auto open = [&](const Scratch::Entry& e) {
    if (!s.prune) return true;
    if (!tracked) return static_cast<double>(e.all) <= threshold(s.slack * best.penalised, s.fmin);
    const int K = ensure_thresholds(p, best, s);
    // Differences to c_min, which may have risen past a stale m (0: the smallest factor).
    const std::uint32_t m = node_min_[e.node];
    const std::uint32_t d0 = m > p.c_min ? m - p.c_min : 0, d1 = m + 1 > p.c_min ? m + 1 - p.c_min : 0;
    return e.low <= s.thr[std::min<std::uint32_t>(d0, K - 1)] || e.all <= s.thr[std::min<std::uint32_t>(d1, K - 1)];
  };
  while (!stack.empty()) {
    const Scratch::Entry e = stack.back();
    stack.pop_back();
    if (e.node != 0 && !open(e)) continue;
    const Node& nd = nodes_[e.node];
    if (nd.leaf >= 0) {
      // The leaf's smallest factor can rule it out without looking at its members.
      if (s.prune && p.counts && !tracked &&
          static_cast<double>(e.all) > threshold(s.slack * best.penalised, min_factor(nd.leaf, p, s.fmin)))
        continue;
      scan_cluster(nd.leaf, q, p, s, best);
      continue;
    }
    Scratch::Entry ch[2];
    for (int i = 0; i < 2; ++i) {
      const std::int32_t c = i == 0 ? e.node + 1 : nd.second;
      ch[i] = {node_bound(c, s), kInf, c, 0.f};
      if (tracked)
        ch[i].low = box_bound(&low_box_[static_cast<std::size_t>(c) * 2 * hs_], low_res_[2 * c], low_res_[2 * c + 1], s);
      ch[i].key = std::min(ch[i].low, ch[i].all);
    }
    // Push the farther child first so that the nearer one is taken next; ask for the data
    // of a leaf about to be scanned.
    if (ch[1].key < ch[0].key) std::swap(ch[0], ch[1]);
    if (nodes_[ch[0].node].leaf >= 0) prefetch_leaf(nodes_[ch[0].node].leaf);
    for (int i = 1; i >= 0; --i)
      if (open(ch[i])) stack.push_back(ch[i]);
  }
}

// Unmasked query, limited: best-first descent of the kd-tree (a heap of nodes by bound; a
// child's box lies in its parent's, so its bound is no smaller and leaves come out in
// increasing bound), stopping when the smallest bound times the smallest factor exceeds the
// best found or after max_leaves leaves. The leaves counted are the max_leaves of smallest
// bound whether scanned or ruled out, a set that depends on the query alone, so the result is
// the best of their members: one more count on another candidate only makes that candidate
// worse, which the speculative pass relies on. Returns whether the limit stopped it.
bool ExactSearch::descend_limited(const Query& q, const Penalty& p, int max_leaves, Scratch& s, Match& best) const {
  auto& heap = s.stack;  // min-heap on the bound
  const auto later = [](const std::pair<float, std::int32_t>& a, const std::pair<float, std::int32_t>& b) {
    return a.first > b.first || (a.first == b.first && a.second > b.second);
  };
  heap.clear();
  heap.emplace_back(0.f, 0);
  int leaves = 0;
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), later);
    const auto [b, n] = heap.back();
    heap.pop_back();
    if (s.prune && static_cast<double>(b) > threshold(s.slack * best.penalised, s.fmin)) break;
    const Node& nd = nodes_[n];
    if (nd.leaf >= 0) {
      if (max_leaves > 0 && leaves >= max_leaves) return true;
      ++leaves;
      // The leaf's smallest factor can rule it out without looking at its members.
      if (s.prune && p.counts && static_cast<double>(b) > threshold(s.slack * best.penalised, min_factor(nd.leaf, p, s.fmin)))
        continue;
      scan_cluster(nd.leaf, q, p, s, best);
      continue;
    }
    const float t = s.prune ? threshold_f(s.slack * best.penalised, s.fmin) : kInf;
    for (const std::int32_t c : {n + 1, nd.second}) {
      const float bc = node_bound(c, s);
      if (bc > t) continue;
      if (nodes_[c].leaf >= 0) prefetch_leaf(nodes_[c].leaf);
      heap.emplace_back(bc, c);
      std::push_heap(heap.begin(), heap.end(), later);
    }
  }
  return false;
}

// Masked query, one leaf: per lane the triangle-inequality bound min_r (|q_r - mu|_w -
// |a - mu|)_+^2 against the lane's own threshold (its factor); the blocks with a lane left get
// the weighted distance of their members in the original coordinates, and the lanes that can
// still win the reference's evaluation.
void ExactSearch::scan_cluster_masked(int c, const Query& q, const Penalty& p, Scratch& s, Match& best) const {
  ++s.visits;
  const int D = dim_;
  const float* q0 = q.rotated.data();
  const float* q1 = q0 + D;
  const float* q2 = q1 + D;
  const float* w0 = q.weight.data();
  const float* w1 = w0 + D;
  const float* w2 = w1 + D;
  const float dm0 = s.dm[c], dm1 = s.dm[mpad_ + c], dm2 = s.dm[2 * static_cast<std::size_t>(mpad_) + c];
  const bool per_lane = s.prune && p.counts;
  const Cluster& cl = clusters_[c];
  for (std::int32_t b = cl.first_block; b < cl.first_block + cl.num_blocks; ++b) {
    const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
    Lanes tl;
    if (per_lane) {
      alignas(64) float th[kLanes];
      lane_thresholds(lb0, p, best, s, th);
      tl = load(th);
    } else {
      tl = Lanes{} + (s.prune ? threshold_f(s.slack * best.penalised, s.fmin) : kInf);
    }
    if (s.prune) {
      const Lanes md = load(&mu_dist_[lb0]);
      const Lanes e0 = positive(dm0 - md), e1 = positive(dm1 - md), e2 = positive(dm2 - md);
      const Lanes lb = vmin(e0 * e0, vmin(e1 * e1, e2 * e2));
      if (!(hmin(lb - tl) <= 0.f)) continue;
    }
    Lanes a0 = {}, a1 = {}, a2 = {};
    const float* fb = &feat_[lb0 * D];
    for (int t = 0; t < D; ++t) {
      const Lanes ft = load(fb + static_cast<std::size_t>(t) * kLanes);
      const Lanes e0 = q0[t] - ft, e1 = q1[t] - ft, e2 = q2[t] - ft;
      a0 += w0[t] * (e0 * e0);
      a1 += w1[t] * (e1 * e1);
      a2 += w2[t] * (e2 * e2);
    }
    const Lanes dist = vmin(a0, vmin(a1, a2));
    if (!(hmin(dist - tl) <= 0.f)) continue;
    s.lanes += kLanes;
    for (int l = 0; l < kLanes; ++l)
      if (dist[l] <= tl[l]) evaluate(lb0 + l, dist[l], q, p, s, best);
  }
}

// Masked query: bounds every leaf, (|q_r - mu|_w - radius)_+^2 with the masked distance to
// its centroid shrunk by the relative margin (float sums of non-negative terms are within
// 1e-5 of the exact sum), then visits the leaves in increasing bound, at most max_leaves of
// them. Returns whether the limit stopped it.
bool ExactSearch::scan_masked(const Query& q, const Penalty& p, int max_leaves, Scratch& s, Match& best) const {
  const int D = dim_;
  const int m = static_cast<int>(clusters_.size());
  // The triangle inequality needs |x|_w <= |x|: weights in [0, 1] (they are 0 or 1).
  for (float x : q.weight)
    if (!(x >= 0.f && x <= 1.f)) s.prune = false;
  s.lb.resize(mpad_);
  s.dm.resize(3 * static_cast<std::size_t>(mpad_));
  float* lb = s.lb.data();
  for (int g = 0; g < mpad_; g += kLanes) {
    const Lanes rad = load(&mu_rad_[g]);
    Lanes bound = {};
    for (int r = 0; r < 3; ++r) {
      const float* v = q.rotated.data() + static_cast<std::size_t>(r) * D;
      const float* w = q.weight.data() + static_cast<std::size_t>(r) * D;
      Lanes a = {};
      for (int t = 0; t < D; ++t) {
        if (w[t] == 0.f) continue;
        const Lanes e = v[t] - load(&mu_[static_cast<std::size_t>(t) * mpad_ + g]);
        a += w[t] * (e * e);
      }
      const Lanes dm = vsqrt(a * static_cast<float>(1.0 - kRel));
      std::memcpy(&s.dm[static_cast<std::size_t>(r) * mpad_ + g], &dm, sizeof dm);
      Lanes x = positive(dm - rad);
      x *= x;
      bound = r == 0 ? x : vmin(bound, x);
    }
    std::memcpy(lb + g, &bound, sizeof bound);
  }
  s.order.clear();
  for (int c = 0; c < m; ++c) s.order.emplace_back(lb[c], c);
  std::sort(s.order.begin(), s.order.end());
  int visits = 0;
  for (const auto& [b, c] : s.order) {
    if (s.prune && static_cast<double>(b) > threshold(s.slack * best.penalised, s.fmin)) break;
    if (max_leaves > 0 && visits >= max_leaves) return true;
    ++visits;  // counted even when ruled out below: the visited set depends on the query alone
    // The leaf's smallest factor can rule it out without measuring its members.
    if (s.prune && p.counts && static_cast<double>(b) > threshold(s.slack * best.penalised, min_factor(c, p, s.fmin))) continue;
    scan_cluster_masked(c, q, p, s, best);
  }
  return false;
}

Match ExactSearch::search(const Query& q, const Penalty& p, int max_leaves, double slack) const {
  if (!(slack > 0 && slack <= 1)) throw InvalidArgument("search: slack must be in (0, 1]");
  if (q.dim != dim_ || q.rotated.size() != 3 * static_cast<std::size_t>(dim_) ||
      (q.has_wildcards && q.weight.size() != 3 * static_cast<std::size_t>(dim_)))
    throw InvalidArgument("search: the query has " + std::to_string(q.dim) + " values, the candidates " +
                          std::to_string(dim_));
  thread_local Scratch s;
  const int D = dim_;
  s.exact = s.visits = s.lanes = 0;
  s.lane_counts = false;
  s.slack = slack;
  s.thr_best = std::numeric_limits<double>::quiet_NaN();  // never equal: refresh on first use
  // Smallest factor a candidate can have: the table's minimum (1 for penalty_table).
  s.fmin = 1.0;
  s.prune = true;
  if (p.counts) {
    if (!p.factor_sq || p.factor_sq->empty())
      throw InvalidArgument("search: a penalty with counts needs a factor table");
    s.fmin = *std::min_element(p.factor_sq->begin(), p.factor_sq->end());
    if (!(s.fmin > 0) || !std::isfinite(s.fmin)) s.prune = false;
  }
  Match best;
  bool limited = false;
  if (q.has_wildcards) {
    limited = scan_masked(q, p, max_leaves, s, best);
  } else {
    // The rotations in the principal basis (double, stored float), their first `dims`
    // coordinates and those from dims2 on as padded vectors, their norms beyond dims, dims2.
    s.y.resize(3 * static_cast<std::size_t>(D));
    s.yh.assign(3 * static_cast<std::size_t>(hs_), 0.f);
    s.yt.assign(3 * static_cast<std::size_t>(ts_), 0.f);
    s.tmp.resize(D);
    for (int r = 0; r < 3; ++r) {
      const float* v = q.rotated.data() + static_cast<std::size_t>(r) * D;
      for (int t = 0; t < D; ++t) s.tmp[t] = v[t] - mean_[t];
      double tail = 0, t1 = 0, t2 = 0;
      for (int j = D - 1; j >= 0; --j) {
        const double* u = &basis_[static_cast<std::size_t>(j) * D];
        double x = 0;
        #pragma omp simd reduction(+ : x)
        for (int t = 0; t < D; ++t) x += u[t] * s.tmp[t];
        const float xf = static_cast<float>(x);
        s.y[static_cast<std::size_t>(r) * D + j] = xf;
        if (j < d1_) s.yh[static_cast<std::size_t>(r) * hs_ + j] = xf;
        if (j >= d2_) s.yt[static_cast<std::size_t>(r) * ts_ + (j - d2_)] = xf;
        tail += x * x;
        if (j == d1_) t1 = tail;
        if (j == d2_) t2 = tail;
      }
      s.res1[r] = static_cast<float>(std::sqrt(t1));
      s.res2[r] = static_cast<float>(std::sqrt(t2));
    }
    if (max_leaves > 0)
      limited = descend_limited(q, p, max_leaves, s, best);
    else
      descend(q, p, s, best);
  }
  n_queries_.fetch_add(1, std::memory_order_relaxed);
  if (q.has_wildcards) n_masked_.fetch_add(1, std::memory_order_relaxed);
  n_clusters_.fetch_add(s.visits, std::memory_order_relaxed);
  n_lanes_.fetch_add(s.lanes, std::memory_order_relaxed);
  n_exact_.fetch_add(s.exact, std::memory_order_relaxed);
  if (limited) n_limited_.fetch_add(1, std::memory_order_relaxed);
  return best;
}

}  // namespace surftex
