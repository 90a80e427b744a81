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
// The integer stages' coordinates lie in [-kQuant, kQuant] (see scan_cluster).
constexpr int kQuant = 4095;

// Sets the low (i = 0) or high (i = 1) 16 bits of a pair to x (|x| <= 2^15).
inline void put_half(std::int32_t& pair, int i, std::int32_t x) {
  const std::uint32_t h = static_cast<std::uint16_t>(static_cast<std::int16_t>(x));
  const std::uint32_t keep = i ? 0x0000FFFFu : 0xFFFF0000u;
  pair = static_cast<std::int32_t>((static_cast<std::uint32_t>(pair) & keep) | (i ? h << 16 : h));
}
inline std::int32_t half(std::int32_t pair, int i) {
  return static_cast<std::int16_t>(static_cast<std::uint32_t>(pair) >> (16 * i));
}

// A candidate's row in the threshold tables: count - c_min clamped to [0, K - 1] (a count
// below c_min, read from a stale copy, gets the smallest factor: conservative).
inline std::uint32_t count_level(std::uint32_t count, std::uint32_t c_min, int K) {
  return std::min<std::uint32_t>(count > c_min ? count - c_min : 0, static_cast<std::uint32_t>(K - 1));
}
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

// The leaf scans' order key of a survivor: its lower bound times its count level's factor
// (`table`, the penalty's factors when the scan has per-lane levels, else none: factor 1).
inline double order_key(double bound, const std::vector<double>* table, std::int32_t level) {
  return table ? bound * (*table)[static_cast<std::size_t>(level)] : bound;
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
  std::vector<float> y;   // 3 x row stride: the rotations in the principal basis (zero padded)
  std::vector<float> yh;  // 3 x head stride: their first `dims` coordinates (zero padded)
  float res1[3] = {0, 0, 0};  // their norms beyond dims
  // The rotations' integer coordinates (scan_cluster): qa/qb[r * pairs + k] coordinates 2 k and
  // 2 k + 1 of stage 1 / the rest of stage 2 times -2 as two 16-bit halves; their sums of
  // squares qh/qm, their norms beyond dims / dims2 q1/q2.
  std::vector<std::int32_t> qa, qb;
  std::uint32_t qh[3] = {0, 0, 0}, qm[3] = {0, 0, 0};
  std::int32_t q1[3] = {0, 0, 0}, q2[3] = {0, 0, 0};
  struct Survivor {
    std::uint32_t e2;     // its stage-2 bound (min over the rotations, integer steps squared)
    std::int32_t level;   // its count level in that stage (the thresholds' index)
    std::size_t lane;
  };
  std::vector<Survivor> survivors;  // lanes left after stage 2
  std::vector<std::int32_t> yq;        // the completion's rows (rp_ pairs of -2 x per rotation)
  std::uint32_t yn[3] = {0, 0, 0};     // and their sums of squares
  double yerr[3] = {0, 0, 0};          // and their rounding errors (row_bounds), in steps
  double yerr_up[3] = {0, 0, 0};       // the same before clamping (row_bounds' upper bounds)
  // Deferred evaluation (defer, finish_deferred): the lanes that may improve the best, with
  // their bounds, measured at the end of the descent.
  bool defer = false;
  // Whether the answer is the minimum over the candidates left whatever the order in which
  // they are measured (the exact search: no slack, no leaf limit); the leaf scans then measure
  // the nearest survivors first (scan_cluster, scan_cluster_masked).
  bool free_order = false;
  struct Contender {
    double key;  // lower bound of its penalised distance
    std::size_t lane;
    float dist[3];
  };
  std::vector<Contender> cont;
  double norm[3] = {0, 0, 0};           // |x_r - mean| of the rows (prepare_rows)
  // Masked queries (scan_masked): gm[r * gp_ + k] the groups 2 k, 2 k + 1 missing from rotation
  // r's filled row (1 in their 16-bit half); delta[r] the rows' rounding allowance; the lanes
  // left after stage 2 with their groups' deviations per rotation.
  std::vector<std::int32_t> gm;
  float delta[3] = {0, 0, 0};
  struct MaskedLane {
    std::size_t lane;
    float dev[3];
    std::int32_t level;  // its count level (0 without counts)
    float d[3];          // the completion's lower bounds of the masked distance per rotation
    double key;          // min over the rotations of d times the level's factor
  };
  std::vector<MaskedLane> msurv;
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
  float thr[kThr] = {};  // threshold by count_level, for best penalised distance thr_best
  // The same for the integer stages, padded to 16 with the last entry (a vector to permute).
  alignas(64) std::uint32_t e1thr16[16] = {}, e2thr16[16] = {};
  double thr_best = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double>* thr_table = nullptr;
  double slack = 1;   // bounds are compared with slack * best (1: exact)
  double fmin = 1;    // smallest factor any candidate can have
  bool prune = true;  // false when the penalty table or the weights do not allow pruning
  // Whether the leaf scans take their survivors nearest first (free_order, and thresholds to
  // rule the others out with).
  bool ordered() const { return free_order && prune; }
  bool lane_counts = false;  // levels may be read from lane_count_ (a tracked descent)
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
  // At most 63 coordinates in the integer stages: their squared distances stay below 2^32.
  d1_ = std::min({o.dims, D, 62});
  d2_ = std::clamp(o.dims2, d1_, std::min(D, 63));
  hs_ = (d1_ + kLanes - 1) / kLanes * kLanes;
  rs_ = (D + kLanes - 1) / kLanes * kLanes;
  ph_ = (d1_ + 1) / 2;
  pm_ = (d2_ - d1_ + 1) / 2;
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
  pd_ = (D + 31) / 32 * 32;
  basis_t_.assign(static_cast<std::size_t>(D) * pd_, 0.0);
  for (int j = 0; j < D; ++j)
    for (int t = 0; t < D; ++t) basis_t_[static_cast<std::size_t>(t) * pd_ + j] = basis_[static_cast<std::size_t>(j) * D + t];

  // --- Every candidate in the principal basis (double, stored float) and its norms beyond
  // dims and dims2 (summed from the coordinates themselves: no cancellation).
  std::vector<float> pc(static_cast<std::size_t>(N) * D);
  std::vector<float> r1(N), r2(N);
  #pragma omp parallel
  {
    std::vector<double> x(D), y(pd_);
    #pragma omp for schedule(static)
    for (std::int64_t c = 0; c < N; ++c) {
      const float* f = C.feature(c);
      for (int t = 0; t < D; ++t) x[t] = f[t] - mean_[t];
      project(x.data(), 1, y.data());
      for (int j = 0; j < D; ++j) pc[static_cast<std::size_t>(c) * D + j] = static_cast<float>(y[j]);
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
  // The step of the integer coordinates: the largest magnitude of the stages' coordinates and
  // norms maps to kQuant.
  double top = 0;
  for (std::int64_t c = 0; c < N; ++c) {
    const float* x = &pc[static_cast<std::size_t>(c) * D];
    for (int j = 0; j < d2_; ++j) top = std::max(top, static_cast<double>(std::abs(x[j])));
    top = std::max({top, static_cast<double>(r1[c]), static_cast<double>(r2[c])});
  }
  qs_ = top > 0 ? top / kQuant : 1.0;
  // Padding lanes: id -1 (masked out of every stage).
  // The completion's rows: all coordinates as 16-bit integers, their own step such that
  // D (2 kq)^2 < 2^32, two to a pair.
  {
    double all = 0;
    for (const float x : pc) all = std::max(all, static_cast<double>(std::abs(x)));
    rk_ = static_cast<int>(std::min(4095.0, std::floor(std::sqrt(4294967295.0 / D) / 2) - 1));
    // A hair above all / rk_, so that every member lies strictly inside the box of +-rk_ steps
    // (row_bounds: clamping the query is then a projection that keeps the members).
    rq_ = all > 0 ? all / rk_ * (1 + 1e-9) : 1.0;
  }
  rp_ = ((D + 1) / 2 + kLanes - 1) / kLanes * kLanes;
  rowq_.assign(lanes * rp_, 0);
  rn_.assign(lanes, RowNorm{});
  headf_.assign(lanes * d1_, 0.f);
  // For masked queries (scan_cluster_masked): per member and group of three consecutive
  // features (a face's colour), the squared deviation from the mean, rounded up to gs_ steps
  // (at most 32000 of them), two groups to a pair.
  ng_ = (D + 2) / 3;
  gp_ = (ng_ + 1) / 2;
  {
    double gmax = 0, umax = 0;
    for (std::int64_t c = 0; c < N; ++c) {
      const float* f = C.feature(c);
      double u = 0;
      for (int g = 0; g < ng_; ++g) {
        double e = 0;
        for (int t = 3 * g; t < std::min(D, 3 * g + 3); ++t) e += (f[t] - mean_[t]) * (f[t] - mean_[t]);
        gmax = std::max(gmax, e);
        u += e;
      }
      umax = std::max(umax, u);
    }
    gs_ = gmax > 0 ? gmax / 32000 : 1.0;
    umax_ = std::sqrt(umax);
  }
  gdev_.assign(static_cast<std::size_t>(blocks) * gp_ * kLanes, 0);
  res1_.assign(lanes, 0.f);
  st1_.assign(static_cast<std::size_t>(blocks) * (ph_ + 2) * kLanes, 0);
  st2_.assign(static_cast<std::size_t>(blocks) * (pm_ + 2) * kLanes, 0);
  valid_.assign(blocks, 0);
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
      std::copy(pa, pa + d1_, &headf_[lane * d1_]);
      std::uint32_t rn = 0;
      double err = 0;
      for (int j = 0; j < D; ++j) {
        const std::int32_t x = quantise_row(pa[j]);
        put_half(rowq_[lane * rp_ + j / 2], j % 2, x);
        rn += static_cast<std::uint32_t>(x * x);
        const double e = pa[j] / rq_ - x;
        err += e * e;
      }
      rn_[lane] = {rn, std::nextafter(static_cast<float>(std::sqrt(err) * (1 + 1e-9)), kInf)};
      for (int g = 0; g < ng_; ++g) {
        double e = 0;
        for (int t = 3 * g; t < std::min(D, 3 * g + 3); ++t) e += (f[t] - mean_[t]) * (f[t] - mean_[t]);
        put_half(gdev_[(b * gp_ + g / 2) * kLanes + l], g % 2, static_cast<std::int32_t>(std::min(32767.0, std::ceil(e / gs_))));
      }
      res1_[lane] = r1[a];
      // The integer stages' record of the lane (see the header).
      std::int32_t* s1 = &st1_[b * (ph_ + 2) * kLanes + l];
      std::int32_t* s2 = &st2_[b * (pm_ + 2) * kLanes + l];
      std::uint32_t hh = 0, mm = 0;
      for (int j = 0; j < d2_; ++j) {
        const std::int32_t x = quantise(pa[j]);
        const int jj = j < d1_ ? j : j - d1_;
        put_half((j < d1_ ? s1 : s2)[(jj / 2) * kLanes], jj % 2, x);
        (j < d1_ ? hh : mm) += static_cast<std::uint32_t>(x * x);
      }
      s1[ph_ * kLanes] = static_cast<std::int32_t>(hh);
      s1[(ph_ + 1) * kLanes] = quantise(r1[a]);
      s2[pm_ * kLanes] = static_cast<std::int32_t>(mm);
      s2[(pm_ + 1) * kLanes] = quantise(r2[a]);
      valid_[b] |= static_cast<std::uint16_t>(1u << l);  // the block is this leaf's alone
      mu_dist_[lane] = static_cast<float>(std::sqrt(sm) * kUp);
      id_[lane] = a;
    }
    mu_rad_[c] = static_cast<float>(murad * kUp);
  }
  // For count_raised: each candidate's lane, each block's leaf node, each node's parent.
  lane_of_.assign(n_, -1);
  for (std::size_t l = 0; l < lanes; ++l)
    if (id_[l] >= 0) lane_of_[static_cast<std::size_t>(id_[l])] = static_cast<std::int32_t>(l);
  parent_.assign(nodes_.size(), -1);
  block_node_.assign(static_cast<std::size_t>(blocks), -1);
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const Node& nd = nodes_[i];
    if (nd.leaf < 0) {
      parent_[i + 1] = parent_[static_cast<std::size_t>(nd.second)] = static_cast<std::int32_t>(i);
      continue;
    }
    const Cluster& cl = clusters_[nd.leaf];
    std::fill_n(block_node_.begin() + cl.first_block, cl.num_blocks, static_cast<std::int32_t>(i));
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

namespace {
// y_r = V x_r for R vectors x_r (x[r * D + t], mean already subtracted) with V^T given as
// basis_t (D rows of pd >= D doubles, a multiple of 32): their principal coordinates in double,
// y[r * pd + j] (zero padded). Each sum is taken over the entries in order; 32 coordinates of
// every row at a time, so that the accumulators stay in registers and each column of the
// basis is read once for all rows.
template <int R>
void project_rows(const double* basis_t, int D, int pd, const double* x, double* y) {
  typedef double Doubles __attribute__((vector_size(64)));  // 8 doubles
  constexpr int kChunk = 4;                                  // 32 coordinates at a time
  for (int j0 = 0; j0 < pd; j0 += 8 * kChunk) {
    Doubles acc[R][kChunk] = {};
    for (int t = 0; t < D; ++t) {
      Doubles c[kChunk];
      std::memcpy(c, &basis_t[static_cast<std::size_t>(t) * pd + j0], sizeof c);
      for (int r = 0; r < R; ++r) {
        const double xt = x[static_cast<std::size_t>(r) * D + t];
        for (int k = 0; k < kChunk; ++k) acc[r][k] += c[k] * xt;
      }
    }
    for (int r = 0; r < R; ++r) std::memcpy(&y[static_cast<std::size_t>(r) * pd + j0], acc[r], sizeof acc[r]);
  }
}
}  // namespace

void ExactSearch::project(const double* x, int rows, double* y) const {
  if (rows == 3) return project_rows<3>(basis_t_.data(), dim_, pd_, x, y);
  for (int r = 0; r < rows; ++r)
    project_rows<1>(basis_t_.data(), dim_, pd_, x + static_cast<std::size_t>(r) * dim_, y + static_cast<std::size_t>(r) * pd_);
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
  const std::size_t floats =
      headf_.size() + res1_.size() + mu_dist_.size() + mu_.size() + mu_rad_.size() + box_.size();
  return sizeof(float) * floats + 4 * (st1_.size() + st2_.size() + gdev_.size() + rowq_.size() + 2 * rn_.size() + id_.size()) +
         2 * valid_.size() +
         sizeof(double) * (basis_.size() + mean_.size()) + sizeof(Cluster) * clusters_.size() +
         sizeof(Node) * nodes_.size();
}

namespace {
// The integer threshold of float threshold t (see scan_cluster): a stage ruled out by it has
// sqrt(E) > sqrt(t) / step + sqrt(n), n the number of its quantised coordinates.
inline std::uint32_t integer_threshold(float t, double step, int n) {
  if (!(t < kInf)) return std::numeric_limits<std::uint32_t>::max();
  const double x = std::sqrt(std::max(0.0, static_cast<double>(t))) / step + std::sqrt(static_cast<double>(n));
  const double e = x * x * (1.0 + 1e-9) + 1.0;
  return e >= 4294967295.0 ? std::numeric_limits<std::uint32_t>::max() : static_cast<std::uint32_t>(e);
}
}  // namespace

// Refreshes s.thr (threshold by count_level) for `best` when it changed: threshold(best,
// factor of the level); the last entry stands for every larger difference with the smallest
// of the remaining factors (no larger than a candidate's own, so the threshold is no smaller:
// conservative);
// returns its size.
inline int ExactSearch::ensure_thresholds(const Penalty& p, const Match& best, Scratch& s) const {
  const std::vector<double>& table = *p.factor_sq;
  const int K = static_cast<int>(std::min<std::size_t>(table.size(), Scratch::kThr));
  if (s.thr_best == best.penalised && s.thr_table == &table) return K;
  for (int d = 0; d < K; ++d) {
    double f = table[d];
    if (d == K - 1)
      for (std::size_t e = d; e < table.size(); ++e) f = std::min(f, table[e]);
    s.thr[d] = threshold_f(s.slack * best.penalised, f);
  }
  for (int d = 0; d < kLanes; ++d) {
    s.e1thr16[d] = d < K ? integer_threshold(s.thr[d], qs_, d1_ + 1) : s.e1thr16[K - 1];
    s.e2thr16[d] = d < K ? integer_threshold(s.thr[d], qs_, d2_ + 1) : s.e2thr16[K - 1];
  }
  s.thr_best = best.penalised;
  s.thr_table = &table;
  return K;
}

// The reference's own evaluation of lane `lane` (candidate id_[lane]) when `dist`, a lower
// bound of its distance (a few integer steps below it), times its factor can still win or tie.
// `dist[r]` is a lower bound of the lane's raw distance at rotation r. Only the rotations whose
// bound is within the lane's threshold are measured: a rotation beyond it cannot win, and
// cannot tie with one within it, so the reference's choice (the lowest distance, the lowest
// rotation on ties) is unchanged whenever the candidate can win; when none is within, the
// candidate cannot win.
inline float ExactSearch::lane_threshold(std::int64_t a, double f, const Penalty& p, Scratch& s, const Match& best) const {
  if (!s.prune) return kInf;
  // The threshold of the lane's count from the table (no smaller than its own: see
  // ensure_thresholds), without counts the one of factor 1.
  if (p.counts) {
    const int K = ensure_thresholds(p, best, s);
    return s.thr[count_level(p.counts[a], p.c_min, K)];
  }
  return threshold_f(s.slack * best.penalised, f);
}

inline void ExactSearch::evaluate(std::size_t lane, const float dist[3], const Query& q, const Penalty& p, Scratch& s,
                                  Match& best) const {
  const std::int64_t a = id_[lane];
  if (a < 0) return;
  const double f = p.factor(static_cast<std::size_t>(a));
  measure_lane(a, f, lane_threshold(a, f, p, s, best), dist, q, s, best);
}

// evaluate's measurement of candidate a (factor f, threshold t: lane_threshold).
inline void ExactSearch::measure_lane(std::int64_t a, double f, float t, const float dist[3], const Query& q, Scratch& s,
                                      Match& best) const {
  const float* row = c_->feature(static_cast<std::size_t>(a));
  float dd = kInf;
  int r = -1;
  for (int rr = 0; rr < 3; ++rr) {
    if (!(dist[rr] <= t)) continue;
    const float x = raw_distance(q, rr, row);
    if (r < 0 || x < dd) {
      dd = x;
      r = rr;
    }
  }
  if (r < 0) return;
  ++s.exact;
  consider(best, a, static_cast<double>(dd) * f, dd, r);
}

// Deferred evaluation (descend, unmasked exact queries). Lane `lane` has a rotation whose
// lower bound dist[r] is within the threshold; evaluate measures it with the reference's
// function, whose cost is mostly the cache miss on its feature row. When its upper bound f
// (|U - V_r| rq_ + errors + delta)^2 (1 + 1e-4) (`upper`, row_bounds; delta and the factor
// cover the float rounding of the coordinates and of raw_distance, as in the masked bounds)
// is below the best so far, it is sure to improve the best: measured at once, which keeps the
// thresholds tight. Otherwise it may not (measured at the 200k planar target's finest level,
// 7 of the 16 evaluations per query did not): kept as a contender for finish_deferred, which
// measures the contenders once the best is final. Leaving the best where it is only leaves
// the thresholds higher than they could be, never too low, so no candidate that can win or tie
// is ruled out meanwhile.
inline void ExactSearch::defer(std::size_t lane, const float dist[3], const double upper[3], const Query& q, const Penalty& p,
                               Scratch& s, Match& best) const {
  const std::int64_t a = id_[lane];
  if (a < 0) return;
  const double f = p.factor(static_cast<std::size_t>(a));
  const float t = lane_threshold(a, f, p, s, best);
  float low = kInf;
  double up = kInfD;
  for (int r = 0; r < 3; ++r) {
    if (!(dist[r] <= t)) continue;
    low = std::min(low, dist[r]);
    const double u = upper[r] + 1e-4 * (umax_ + s.norm[r]) + 1e-4;
    up = std::min(up, u * u);
  }
  if (!(low <= t)) return;
  // An infinite factor (no replacement) gives no bound.
  const double pu = f == kInfD ? kInfD : up * f * (1 + 1e-4);
  if (pu < best.penalised)
    measure_lane(a, f, t, dist, q, s, best);
  else
    s.cont.push_back({static_cast<double>(low) * f, lane, {dist[0], dist[1], dist[2]}});
}

// The end of a deferred descent: the contenders measured with the reference's function in
// increasing lower bound, each only when it can still win or tie against the best so far
// (evaluate), their first feature rows asked for together. The reference's order (penalised
// distance, then index) does not depend on the order of evaluation.
void ExactSearch::finish_deferred(const Query& q, const Penalty& p, Scratch& s, Match& best) const {
  s.defer = false;
  std::sort(s.cont.begin(), s.cont.end(), [](const Scratch::Contender& x, const Scratch::Contender& y) {
    return x.key < y.key || (x.key == y.key && x.lane < y.lane);
  });
  for (std::size_t i = 0; i < s.cont.size() && i < 4; ++i) {
    const char* row = reinterpret_cast<const char*>(c_->feature(static_cast<std::size_t>(id_[s.cont[i].lane])));
    for (int k = 0; k < dim_ * static_cast<int>(sizeof(float)); k += 64) __builtin_prefetch(row + k);
  }
  // No early stop on the keys: only evaluate's thresholds carry the margins (an absolute one
  // among them) that make "cannot win or tie" safe near distance 0.
  for (const Scratch::Contender& c : s.cont) evaluate(c.lane, c.dist, q, p, s, best);
}

namespace {
// Integer stages. 16 lanes of 32 bits; a lane of a "pair" vector holds two 16-bit coordinates.
#if defined(__AVX512BW__)
// (maskz forms with every lane: GCC 12 warns about the undefined source of the plain ones.)
constexpr __mmask16 kAll = static_cast<__mmask16>(0xFFFF);

// acc + a.lo * b.lo + a.hi * b.hi per 32-bit lane (signed 16-bit halves, wrapping sums).
inline __m512i dot_pairs(__m512i acc, __m512i a, __m512i b) {
#if defined(__AVX512VNNI__)
  return _mm512_dpwssd_epi32(acc, a, b);
#else
  return _mm512_add_epi32(acc, _mm512_madd_epi16(a, b));
#endif
}

// Per lane, for each rotation r: init[r] + sum over the n pairs k of block[k] . query[r * n + k]
// (two chains per rotation: half as many dependent additions).
inline void dot_block(const std::int32_t* block, int n, const std::int32_t* query, const __m512i init[3],
                      __m512i out[3]) {
  __m512i a[3] = {init[0], init[1], init[2]}, b[3] = {_mm512_setzero_si512(), _mm512_setzero_si512(),
                                                      _mm512_setzero_si512()};
  int k = 0;
  for (; k + 1 < n; k += 2) {
    const __m512i u = _mm512_loadu_si512(block + static_cast<std::size_t>(k) * kLanes);
    const __m512i v = _mm512_loadu_si512(block + static_cast<std::size_t>(k + 1) * kLanes);
    for (int r = 0; r < 3; ++r) {
      a[r] = dot_pairs(a[r], u, _mm512_set1_epi32(query[r * n + k]));
      b[r] = dot_pairs(b[r], v, _mm512_set1_epi32(query[r * n + k + 1]));
    }
  }
  if (k < n) {
    const __m512i u = _mm512_loadu_si512(block + static_cast<std::size_t>(k) * kLanes);
    for (int r = 0; r < 3; ++r) a[r] = dot_pairs(a[r], u, _mm512_set1_epi32(query[r * n + k]));
  }
  for (int r = 0; r < 3; ++r) out[r] = _mm512_add_epi32(a[r], b[r]);
}

// The sum of the 16 lanes (wrapping).
inline std::uint32_t sum_lanes(__m512i a) {
  // (maskz extracts for both halves: GCC 12 warns about the cast, which it implements as one.)
  const __m256i h = _mm256_add_epi32(_mm512_maskz_extracti64x4_epi64(0xFF, a, 0), _mm512_maskz_extracti64x4_epi64(0xFF, a, 1));
  __m128i q = _mm_add_epi32(_mm256_castsi256_si128(h), _mm256_extracti128_si256(h, 1));
  q = _mm_add_epi32(q, _mm_shuffle_epi32(q, 0x4E));
  q = _mm_add_epi32(q, _mm_shuffle_epi32(q, 0xB1));
  return static_cast<std::uint32_t>(_mm_cvtsi128_si32(q));
}

// count_level of 16 lanes: the counts from `copy` (the tracked lane-ordered copy) when given,
// else gathered from `counts` by the candidate ids; lanes outside `valid` get 0.
inline __m512i count_levels(const std::uint32_t* copy, const std::int32_t* ids, const std::uint32_t* counts,
                            __mmask16 valid, std::uint32_t c_min, int K) {
  const __m512i cnt = copy ? _mm512_loadu_si512(copy)
                           : _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), valid, _mm512_loadu_si512(ids), counts, 4);
  const __m512i diff = _mm512_maskz_max_epi32(kAll, _mm512_sub_epi32(cnt, _mm512_set1_epi32(static_cast<int>(c_min))),
                                              _mm512_setzero_si512());
  return _mm512_maskz_min_epu32(kAll, diff, _mm512_set1_epi32(K - 1));
}

// Per lane and rotation r: e[r] + (norm - q[r])^2, the sum with the gap of the trailing norms.
inline void with_gaps(const __m512i e[3], __m512i norm, const std::int32_t q[3], __m512i out[3]) {
  for (int r = 0; r < 3; ++r) {
    const __m512i g = _mm512_sub_epi32(norm, _mm512_set1_epi32(q[r]));
    out[r] = _mm512_add_epi32(e[r], _mm512_mullo_epi32(g, g));
  }
}

// Per lane min over r of e[r] + (norm - q[r])^2 (unsigned).
inline __m512i min_with_gap(const __m512i e[3], __m512i norm, const std::int32_t q[3]) {
  __m512i g[3];
  with_gaps(e, norm, q, g);
  return _mm512_maskz_min_epu32(kAll, g[0], _mm512_maskz_min_epu32(kAll, g[1], g[2]));
}
#endif

}  // namespace

std::int32_t ExactSearch::quantise_row(double x) const {
  return static_cast<std::int32_t>(std::nearbyint(std::clamp(x / rq_, -static_cast<double>(rk_), static_cast<double>(rk_))));
}

std::int32_t ExactSearch::quantise(double x) const {
  return static_cast<std::int32_t>(std::nearbyint(std::clamp(x / qs_, -static_cast<double>(kQuant), static_cast<double>(kQuant))));
}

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

// descend's bounds of the children c[0], c[1] of a node: box_bound of their boxes (all) and,
// when tracked, of their low boxes (low; else +inf). With 16 coordinates under AVX-512 the
// twelve box-and-rotation sums are reduced together (three four-way reductions instead of
// twelve), a float sum in another order: a lower bound like box_bound's, within the margins.
void ExactSearch::child_bounds(const std::int32_t c[2], bool tracked, const Scratch& s, float all[2], float low[2]) const {
#if defined(__AVX512F__)
  if (hs_ == kLanes) {
    const float* box[4];
    float lo[4], hi[4];
    for (int i = 0; i < 2; ++i) {
      const std::size_t n = static_cast<std::size_t>(c[i]);
      box[i] = &box_[n * 2 * hs_];
      lo[i] = nodes_[n].res_lo;
      hi[i] = nodes_[n].res_hi;
      box[2 + i] = tracked ? &low_box_[n * 2 * hs_] : box[i];
      lo[2 + i] = tracked ? low_res_[2 * n] : lo[i];
      hi[2 + i] = tracked ? low_res_[2 * n + 1] : hi[i];
    }
    __m512 acc[12];
    for (int b = 0; b < 4; ++b) {
      const __m512 bl = _mm512_loadu_ps(box[b]), bh = _mm512_loadu_ps(box[b] + hs_);
      for (int r = 0; r < 3; ++r) {
        const __m512 y = _mm512_loadu_ps(&s.yh[static_cast<std::size_t>(r) * hs_]);
        // (maskz forms with every lane: GCC 12 warns about the undefined source of the plain one.)
        const __m512 e = _mm512_maskz_max_ps(0xFFFF, _mm512_maskz_max_ps(0xFFFF, _mm512_sub_ps(bl, y), _mm512_sub_ps(y, bh)),
                                             _mm512_setzero_ps());
        acc[3 * b + r] = _mm512_mul_ps(e, e);
      }
    }
    // Four sums at a time: halves of 256 bits, then of 128, then within each 128-bit lane.
    float sum[12];
    for (int k = 0; k < 12; k += 4) {
      const __m512 u = _mm512_add_ps(_mm512_maskz_shuffle_f32x4(0xFFFF, acc[k], acc[k + 1], 0x44),
                                     _mm512_maskz_shuffle_f32x4(0xFFFF, acc[k], acc[k + 1], 0xEE));
      const __m512 w = _mm512_add_ps(_mm512_maskz_shuffle_f32x4(0xFFFF, acc[k + 2], acc[k + 3], 0x44),
                                     _mm512_maskz_shuffle_f32x4(0xFFFF, acc[k + 2], acc[k + 3], 0xEE));
      __m512 x = _mm512_add_ps(_mm512_maskz_shuffle_f32x4(0xFFFF, u, w, 0x88),
                               _mm512_maskz_shuffle_f32x4(0xFFFF, u, w, 0xDD));
      x = _mm512_add_ps(x, _mm512_maskz_permute_ps(0xFFFF, x, 0x4E));
      x = _mm512_add_ps(x, _mm512_maskz_permute_ps(0xFFFF, x, 0xB1));
      alignas(64) float t[16];
      _mm512_store_ps(t, x);
      for (int i = 0; i < 4; ++i) sum[k + i] = t[4 * i];
    }
    float out[4];
    for (int b = 0; b < 4; ++b) {
      out[b] = kInf;
      for (int r = 0; r < 3; ++r) {
        const float g = std::max(0.f, std::max(lo[b] - s.res1[r], s.res1[r] - hi[b]));
        out[b] = std::min(out[b], sum[3 * b + r] + g * g);
      }
    }
    for (int i = 0; i < 2; ++i) {
      all[i] = out[i];
      low[i] = tracked ? out[2 + i] : kInf;
    }
    return;
  }
#endif
  for (int i = 0; i < 2; ++i) {
    const std::size_t n = static_cast<std::size_t>(c[i]);
    all[i] = node_bound(c[i], s);
    low[i] = tracked ? box_bound(&low_box_[n * 2 * hs_], low_res_[2 * n], low_res_[2 * n + 1], s) : kInf;
  }
}

// The scalar form of the integer stages (scan_cluster): lane l of block b at rotation r, the
// stage-1 sum with its gap (e1) and the stage-2 sum with its gap (e2), wrapping like the vectors.
void ExactSearch::lane_stages(std::int32_t b, int l, const Scratch& s, int r, std::uint32_t& e1, std::uint32_t& e2) const {
  const std::int32_t* s1 = &st1_[static_cast<std::size_t>(b) * (ph_ + 2) * kLanes + l];
  const std::int32_t* s2 = &st2_[static_cast<std::size_t>(b) * (pm_ + 2) * kLanes + l];
  std::uint32_t e = static_cast<std::uint32_t>(s1[ph_ * kLanes]) + s.qh[r];
  for (int k = 0; k < ph_; ++k)
    for (int i = 0; i < 2; ++i) e += static_cast<std::uint32_t>(half(s1[k * kLanes], i) * half(s.qa[r * ph_ + k], i));
  const std::int32_t g1 = s1[(ph_ + 1) * kLanes] - s.q1[r];
  e1 = e + static_cast<std::uint32_t>(g1 * g1);
  e += static_cast<std::uint32_t>(s2[pm_ * kLanes]) + s.qm[r];
  for (int k = 0; k < pm_; ++k)
    for (int i = 0; i < 2; ++i) e += static_cast<std::uint32_t>(half(s2[k * kLanes], i) * half(s.qb[r * pm_ + k], i));
  const std::int32_t g2 = s2[(pm_ + 1) * kLanes] - s.q2[r];
  e2 = e + static_cast<std::uint32_t>(g2 * g2);
}

// The completion (scan_cluster, scan_cluster_masked): per rotation r a lower bound of the
// distance |u - v_r| of lane `lane`'s coordinates u and the query row v_r. Their rows in steps
// of rq_, U = round(u / rq_) (u lies inside the box of +-rk_ steps) and V_r = round(c(v_r /
// rq_)), c the clamp to that box (a projection onto a convex set holding u / rq_, so it brings
// v_r no further from it), give by the triangle inequality
//     |u - v_r| / rq_ >= |u / rq_ - c(v_r / rq_)| >= |U - V_r| - |u / rq_ - U| - |c(v_r / rq_) - V_r|,
// the two rounding errors measured (the member's when the index is built, rounded up; the
// query's in prepare_rows), not their worst case sqrt(D) / 2 each: about sqrt(D / 12) each.
// |U - V_r|^2 = |U|^2 + |V_r|^2 - 2 U.V_r is summed exactly in integers (wrapping; it is below
// 2^32). Returns rq_ (|U - V_r| - errors)_+ per rotation, and when `upper` is given the upper
// bounds rq_ (|U - V_r| + errors), the query's error taken before clamping (defer).
void ExactSearch::row_bounds(std::size_t lane, const Scratch& s, double out[3], double* upper) const {
  std::uint32_t e[3];
  const std::int32_t* row = &rowq_[lane * rp_];
#if defined(__AVX512BW__)
  __m512i a[3] = {_mm512_setzero_si512(), _mm512_setzero_si512(), _mm512_setzero_si512()};
  for (int k = 0; k < rp_; k += kLanes) {
    const __m512i u = _mm512_loadu_si512(row + k);
    for (int r = 0; r < 3; ++r) a[r] = dot_pairs(a[r], u, _mm512_loadu_si512(&s.yq[static_cast<std::size_t>(r) * rp_ + k]));
  }
  for (int r = 0; r < 3; ++r) e[r] = rn_[lane].sq + s.yn[r] + sum_lanes(a[r]);
#else
  for (int r = 0; r < 3; ++r) {
    e[r] = rn_[lane].sq + s.yn[r];
    for (int k = 0; k < rp_; ++k)
      for (int i = 0; i < 2; ++i) e[r] += static_cast<std::uint32_t>(half(row[k], i) * half(s.yq[static_cast<std::size_t>(r) * rp_ + k], i));
  }
#endif
  const double err = rn_[lane].err;
  for (int r = 0; r < 3; ++r) {
    const double root = std::sqrt(static_cast<double>(e[r]));
    out[r] = rq_ * std::max(0.0, root - err - s.yerr[r]);
    // |u - v_r| / rq_ <= |U - V_r| + |u / rq_ - U| + |v_r / rq_ - V_r|.
    if (upper) upper[r] = rq_ * (root + err + s.yerr_up[r]) * (1 + 1e-9);
  }
}

// Unmasked query, one leaf, in integers first. Stage 1 bounds each member with its first
// `dims` coordinates plus the gap of the norms beyond (n1 = dims + 1 numbers), stage 2 with
// `dims2` plus the gap of the norms beyond those (n2 = dims2 + 1): for each, member u and query
// v (the float coordinates) are clamped to [-kQuant, kQuant] steps (a projection onto a box,
// which brings no two points further apart) and rounded to integers U, V, so |U - V| <=
// |u - v| / step + sqrt(n) and E = |U - V|^2, computed exactly as |U|^2 + |V|^2 - 2 U.V in
// wrapping 32-bit arithmetic (E < 2^32: n2 (2 kQuant)^2 < 2^32 for dims2 <= 63), rules the member
// out at float threshold t when sqrt(E) > sqrt(t) / step + sqrt(n) (integer_threshold). The
// members left are completed from their integer rows (all coordinates, row_bounds: the
// measured rounding errors instead of the worst case) and evaluated with the reference's
// function if they can still win.
void ExactSearch::scan_cluster(int c, const Query& q, const Penalty& p, Scratch& s, Match& best) const {
  ++s.visits;
  const Cluster& cl = clusters_[c];
  s.survivors.clear();
  const float t1 = s.prune ? threshold_f(s.slack * best.penalised, s.fmin) : kInf;
  const bool per_lane = s.prune && p.counts;
  const int K = per_lane ? ensure_thresholds(p, best, s) : 1;
  const std::uint32_t e1all = integer_threshold(t1, qs_, d1_ + 1), e2all = integer_threshold(t1, qs_, d2_ + 1);
#if defined(__AVX512BW__)
  const __m512i e1thr = per_lane ? _mm512_load_si512(s.e1thr16) : _mm512_set1_epi32(static_cast<int>(e1all));
  const __m512i e2thr = per_lane ? _mm512_load_si512(s.e2thr16) : _mm512_set1_epi32(static_cast<int>(e2all));
  __m512i init_h[3], init_m[3];
  for (int r = 0; r < 3; ++r) {
    init_h[r] = _mm512_set1_epi32(static_cast<int>(s.qh[r]));
    init_m[r] = _mm512_set1_epi32(static_cast<int>(s.qm[r]));
  }
  for (std::int32_t b = cl.first_block; b < cl.first_block + cl.num_blocks; ++b) {
    const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
    const __mmask16 valid = valid_[b];
    // Stage 1: E_head[r] = |U|^2 + |V_r|^2 - 2 U.V_r over the first coordinates, then the gap.
    const std::int32_t* rec = &st1_[static_cast<std::size_t>(b) * (ph_ + 2) * kLanes];
    const __m512i hh = _mm512_loadu_si512(rec + ph_ * kLanes);
    __m512i ih[3], eh[3];
    for (int r = 0; r < 3; ++r) ih[r] = _mm512_add_epi32(init_h[r], hh);
    dot_block(rec, ph_, s.qa.data(), ih, eh);
    const __m512i m1 = min_with_gap(eh, _mm512_loadu_si512(rec + (ph_ + 1) * kLanes), s.q1);
    __mmask16 keep = _mm512_mask_cmple_epu32_mask(valid, m1, _mm512_set1_epi32(static_cast<int>(e1all)));
    if (!keep) continue;
    // Each lane's own threshold: its factor from its count (the penalty rules out most of
    // the candidates a pass has already used).
    __m512i level = _mm512_setzero_si512();
    if (per_lane) {
      // Tracked descents read the counts from their lane-ordered copy (one load instead of a
      // gather); a copy older than the current counts holds lower ones, so count - c_min (at
      // least 0) is no larger, the factor no larger (the table is sorted when tracked) and the
      // threshold no smaller: conservative.
      level = count_levels(s.lane_counts ? &lane_count_[lb0] : nullptr, &id_[lb0], p.counts, valid, p.c_min, K);
      keep = _mm512_mask_cmple_epu32_mask(keep, m1, _mm512_maskz_permutexvar_epi32(kAll, level, e1thr));
      if (!keep) continue;
    }
    // Stage 2: the next coordinates on top of E_head, then the gap beyond them.
    const std::int32_t* rec2 = &st2_[static_cast<std::size_t>(b) * (pm_ + 2) * kLanes];
    const __m512i mm = _mm512_loadu_si512(rec2 + pm_ * kLanes);
    __m512i im[3], e2[3];
    for (int r = 0; r < 3; ++r) im[r] = _mm512_add_epi32(_mm512_add_epi32(eh[r], init_m[r]), mm);
    dot_block(rec2, pm_, s.qb.data(), im, e2);
    const __m512i m2 = min_with_gap(e2, _mm512_loadu_si512(rec2 + (pm_ + 1) * kLanes), s.q2);
    keep = _mm512_mask_cmple_epu32_mask(keep, m2, per_lane ? _mm512_maskz_permutexvar_epi32(kAll, level, e2thr) : e2thr);
    if (!keep) continue;
    alignas(64) std::uint32_t m2s[kLanes];
    alignas(64) std::int32_t lvs[kLanes];
    _mm512_store_si512(m2s, m2);
    _mm512_store_si512(lvs, level);
    for (unsigned bits = keep; bits; bits &= bits - 1) {
      const int l = __builtin_ctz(bits);
      const std::size_t lane = lb0 + static_cast<std::size_t>(l);
      for (int k = 0; k < rp_; k += kLanes) __builtin_prefetch(&rowq_[lane * rp_ + k]);
      s.survivors.push_back({m2s[l], lvs[l], lane});
    }
  }
#else
  // The same, one lane at a time.
  for (std::int32_t b = cl.first_block; b < cl.first_block + cl.num_blocks; ++b)
    for (int l = 0; l < kLanes; ++l) {
      const std::size_t lane = static_cast<std::size_t>(b) * kLanes + l;
      if (id_[lane] < 0) continue;
      std::uint32_t thr1 = e1all, thr2 = e2all, d = 0;
      if (per_lane) {
        d = count_level(s.lane_counts ? lane_count_[lane] : p.counts[id_[lane]], p.c_min, K);
        thr1 = s.e1thr16[d];
        thr2 = s.e2thr16[d];
      }
      std::uint32_t m1 = std::numeric_limits<std::uint32_t>::max(), m2 = m1;
      for (int r = 0; r < 3; ++r) {
        std::uint32_t e1, e2;
        lane_stages(b, l, s, r, e1, e2);
        m1 = std::min(m1, e1);
        m2 = std::min(m2, e2);
      }
      if (m1 <= thr1 && m2 <= thr2) s.survivors.push_back({m2, static_cast<std::int32_t>(d), lane});
    }
#endif
  // The survivors' whole distances from their integer rows (all D coordinates, row_bounds).
  // An exact search takes first the survivor of smallest stage-2 bound times its level's
  // factor, then the others in lane order, each tested again against stage 2's threshold at
  // the current best if the best has improved since the blocks were scanned. In the first
  // leaf, with no best yet, every member survives: the nearest one, measured first, rules out
  // most of the others before their rows are read (the bunny at 250k faces: rows completed
  // per finest query 284 -> 84, reference evaluations 7.7 -> 3.4; a full sort by stage-2
  // bound alone cost more than it saved). Only speed depends on
  // this order: the answer is the minimum of (penalised distance, candidate, rotation)
  // whatever the order, and the test again is stage 2's own at a best that has only fallen.
  const bool ordered = s.ordered();
  if (ordered && s.survivors.size() > 1) {
    const std::vector<double>* tab = per_lane ? p.factor_sq : nullptr;
    auto m = std::min_element(s.survivors.begin(), s.survivors.end(), [tab](const Scratch::Survivor& a, const Scratch::Survivor& b) {
      return order_key(a.e2, tab, a.level) < order_key(b.e2, tab, b.level);
    });
    std::iter_swap(s.survivors.begin(), m);
  }
  float t = t1;
  bool improved = false;        // whether the best fell since the blocks were scanned
  std::uint32_t e2now = e2all;  // without per-lane levels, stage 2's threshold at the current best
  for (const Scratch::Survivor& sv : s.survivors) {
    const std::size_t lane = sv.lane;
    // (With per-lane levels, s.e2thr16 is refreshed below whenever the best falls.)
    if (ordered && improved && sv.e2 > (per_lane ? s.e2thr16[sv.level] : e2now)) continue;
    ++s.lanes;
    double root[3], upper[3];
    row_bounds(lane, s, root, s.defer ? upper : nullptr);
    float dist[3];
    for (int r = 0; r < 3; ++r) dist[r] = static_cast<float>(root[r] * root[r] * (1.0 - 1e-6));
    if (!(std::min({dist[0], dist[1], dist[2]}) <= t)) continue;
    const double before = best.penalised;
    if (s.defer)
      defer(lane, dist, upper, q, p, s, best);
    else
      evaluate(lane, dist, q, p, s, best);
    if (s.prune && best.penalised != before) {
      improved = true;
      t = threshold_f(s.slack * best.penalised, s.fmin);
      e2now = integer_threshold(t, qs_, d2_ + 1);
      if (per_lane) ensure_thresholds(p, best, s);
    }
  }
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
  std::uint32_t low = 0;
  for (std::size_t l = l0; l < l1; ++l) {
    if (id_[l] < 0 || lane_count_[l] != m) continue;
    ++low;
    for (int j = 0; j < d1_; ++j) {
      const float x = headf_[l * d1_ + j];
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
  low_n_[i] = low_n0_[i] = low;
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
    low_n_.assign(nn, 0);
    low_n0_.assign(nn, 0);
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

void ExactSearch::count_raised(std::size_t candidate) const {
  if (!tracked_ || candidate >= n_) return;
  const std::size_t lane = static_cast<std::size_t>(lane_of_[candidate]);
  const std::uint32_t before = lane_count_[lane];
  lane_count_[lane] = tracked_[candidate];
  // Left alone, the state stays valid: the leaf's minimum is still a lower bound of its
  // members' counts, and its low box still holds every member at that minimum (a subset of
  // those it was computed from). Recomputed (with the nodes above, whose state is a function
  // of their children's) when the set of those members has halved or emptied, which tightens
  // it: a few thousand times a pass instead of once per batch and changed leaf.
  const std::size_t node = static_cast<std::size_t>(block_node_[lane / kLanes]);
  if (before != node_min_[node] || tracked_[candidate] == before) return;
  if (--low_n_[node] > low_n0_[node] / 2) return;
  track_node(node, tracked_);
  for (std::int32_t a = parent_[node]; a >= 0; a = parent_[static_cast<std::size_t>(a)])
    track_node(static_cast<std::size_t>(a), tracked_);
}

// count_level of the candidates of block b's lanes (0 for padding lanes), counted as the
// tracked copy has them in a tracked descent (s.lane_counts; a copy older than the current
// counts holds lower ones, so the level is no larger, the factor no larger (the table is sorted
// when tracked) and the threshold no smaller: conservative).
void ExactSearch::lane_levels(std::int32_t b, const Penalty& p, const Scratch& s, int K, std::int32_t* level) const {
  const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
#if defined(__AVX512BW__)
  _mm512_storeu_si512(level, count_levels(s.lane_counts ? &lane_count_[lb0] : nullptr, &id_[lb0], p.counts, valid_[b],
                                          p.c_min, K));
#else
  for (int l = 0; l < kLanes; ++l)
    level[l] = id_[lb0 + l] < 0 ? 0
                                : static_cast<std::int32_t>(count_level(
                                      s.lane_counts ? lane_count_[lb0 + l] : p.counts[id_[lb0 + l]], p.c_min, K));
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
  const std::int32_t* base = &st1_[static_cast<std::size_t>(cl.first_block) * (ph_ + 2) * kLanes];
  const std::size_t lines = static_cast<std::size_t>(ph_ + 2) * cl.num_blocks;  // 64 bytes each
  for (std::size_t i = 0; i < lines; ++i) __builtin_prefetch(base + i * kLanes);
}

// Asks for the data of leaf c that scan_cluster_masked reads first: its stage-1 records
// (prefetch_leaf), triangle-bound distances and group deviations.
inline void ExactSearch::prefetch_masked(int c) const {
  prefetch_leaf(c);
  const Cluster& cl = clusters_[c];
  const std::size_t b0 = static_cast<std::size_t>(cl.first_block), nb = static_cast<std::size_t>(cl.num_blocks);
  for (std::size_t i = 0; i < nb; ++i) __builtin_prefetch(&mu_dist_[(b0 + i) * kLanes]);
  const std::int32_t* g = &gdev_[b0 * gp_ * kLanes];
  for (std::size_t i = 0; i < static_cast<std::size_t>(gp_) * nb; ++i) __builtin_prefetch(g + i * kLanes);
}

// Whether a search with penalty p may use the tracked counts (track_counts): pruning, the
// tracked array, and a table that does not decrease (so a lower count bounds the factor).
inline bool ExactSearch::uses_tracking(const Penalty& p, const Scratch& s) const {
  return s.prune && p.counts && p.counts == tracked_ && std::is_sorted(p.factor_sq->begin(), p.factor_sq->end());
}

// Unmasked query, exact: depth-first descent of the kd-tree, nearer child first, skipping
// every node that cannot hold a candidate whose bound times its factor is within the best
// penalised distance found. Untracked: a node's bound against the table's smallest factor.
// Tracked (track_counts, counts only rose since): the candidates of a node with its tracked
// minimum count m lie in its low box and have a factor of at least f(m), the others one of at
// least f(m + 1) (the table does not decrease); a node is out when neither part can win.
void ExactSearch::descend(const Query& q, const Penalty& p, Scratch& s, Match& best) const {
  const bool tracked = uses_tracking(p, s);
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
    return e.low <= s.thr[count_level(m, p.c_min, K)] || e.all <= s.thr[count_level(m + 1, p.c_min, K)];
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
    const std::int32_t cs[2] = {e.node + 1, nd.second};
    float all[2], low[2];
    child_bounds(cs, tracked, s, all, low);
    for (int i = 0; i < 2; ++i) ch[i] = {all[i], low[i], cs[i], std::min(all[i], low[i])};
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

// Masked query, one leaf. Rotation r's filled row x_r holds the query where a whole group of
// three features (a face's colour) has weight 1 and the mean elsewhere (the missing groups
// M_r), so that for every member a
//     |q_r - a|_w^2 >= sum over the groups not in M_r of |q_r - a|^2 = |x_r - a|^2 - dev_r(a),
// dev_r(a) = sum over the groups g in M_r of |a_g - mean_g|^2 (weights in [0, 1], at least
// the kept ones 1), an identity for the second step. |x_r - a| is bounded below like an
// unmasked query's (stage 1, stage 2, the completion, from the same integer records) and
// dev_r from above (gdev_, rounded up); delta_r takes the float rounding of the coordinates
// (relative 2^-24 of |x_r - mean| + |a - mean|) with a factor of a thousand to spare. A lane is
// ruled out when for every rotation its bound exceeds sqrt(its threshold + dev_r). Before,
// the triangle-inequality bound min_r (|q_r - mu|_w - |a - mu|)_+^2 rules out whole blocks.
void ExactSearch::scan_cluster_masked(int c, const Query& q, const Penalty& p, Scratch& s, Match& best) const {
  ++s.visits;
  const float dm0 = s.dm[c], dm1 = s.dm[mpad_ + c], dm2 = s.dm[2 * static_cast<std::size_t>(mpad_) + c];
  const bool per_lane = s.prune && p.counts;
  const int K = per_lane ? ensure_thresholds(p, best, s) : 1;
  const float t1 = s.prune ? threshold_f(s.slack * best.penalised, s.fmin) : kInf;
  const float root1 = static_cast<float>(std::sqrt(d1_ + 1.0)), root2 = static_cast<float>(std::sqrt(d2_ + 1.0));
  const float step = static_cast<float>(qs_), gstep = static_cast<float>(gs_ * (1 + 1e-5));
  constexpr float kUp = 1.f + 1e-5f;
  s.msurv.clear();
  const Cluster& cl = clusters_[c];
  for (std::int32_t b = cl.first_block; b < cl.first_block + cl.num_blocks; ++b) {
    const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
    Lanes tl;
    std::int32_t level[kLanes] = {};
    if (per_lane) {
      lane_levels(b, p, s, K, level);
      alignas(64) float th[kLanes];
      for (int l = 0; l < kLanes; ++l) th[l] = id_[lb0 + l] < 0 ? -kInf : s.thr[level[l]];
      tl = load(th);
    } else {
      tl = Lanes{} + t1;
    }
    if (s.prune) {
      const Lanes md = load(&mu_dist_[lb0]);
      const Lanes e0 = positive(dm0 - md), e1 = positive(dm1 - md), e2 = positive(dm2 - md);
      const Lanes lb = vmin(e0 * e0, vmin(e1 * e1, e2 * e2));
      if (!(hmin(lb - tl) <= 0.f)) continue;
    }
    const std::int32_t* gd = &gdev_[static_cast<std::size_t>(b) * gp_ * kLanes];
    alignas(64) float dev[3][kLanes];
#if defined(__AVX512BW__)
    const std::int32_t* rec = &st1_[static_cast<std::size_t>(b) * (ph_ + 2) * kLanes];
    const std::int32_t* rec2 = &st2_[static_cast<std::size_t>(b) * (pm_ + 2) * kLanes];
    // The groups' deviations per rotation (exact integer sums, then rounded up in float).
    __m512i di[3] = {_mm512_setzero_si512(), _mm512_setzero_si512(), _mm512_setzero_si512()};
    for (int k = 0; k < gp_; ++k) {
      const __m512i u = _mm512_loadu_si512(gd + static_cast<std::size_t>(k) * kLanes);
      for (int r = 0; r < 3; ++r) {
        const std::int32_t m = s.gm[static_cast<std::size_t>(r) * gp_ + k];
        if (m) di[r] = dot_pairs(di[r], u, _mm512_set1_epi32(m));
      }
    }
    __m512 rhs[3];
    const __m512 thv = _mm512_loadu_ps(reinterpret_cast<const float*>(&tl));
    for (int r = 0; r < 3; ++r) {
      const __m512 dv = _mm512_mul_ps(_mm512_maskz_cvtepi32_ps(kAll, di[r]), _mm512_set1_ps(gstep));
      _mm512_store_ps(dev[r], dv);
      rhs[r] = _mm512_maskz_sqrt_ps(kAll, _mm512_mul_ps(_mm512_add_ps(thv, dv), _mm512_set1_ps(kUp)));
    }
    // Whether some rotation's bound step (sqrt(E_r) - root) - delta_r is within rhs_r.
    const auto within = [&](const __m512i e[3], float root) {
      __mmask16 k = 0;
      for (int r = 0; r < 3; ++r) {
        const __m512 d = _mm512_sub_ps(_mm512_mul_ps(_mm512_set1_ps(step), _mm512_sub_ps(_mm512_maskz_sqrt_ps(kAll, _mm512_maskz_cvtepu32_ps(kAll, e[r])),
                                                                                         _mm512_set1_ps(root))),
                                       _mm512_set1_ps(s.delta[r]));
        k |= _mm512_cmp_ps_mask(d, rhs[r], _CMP_LE_OQ);
      }
      return k;
    };
    // Stage 1, per rotation with its gap.
    const __m512i hh = _mm512_loadu_si512(rec + ph_ * kLanes);
    __m512i ih[3], eh[3], e1[3];
    for (int r = 0; r < 3; ++r) ih[r] = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(s.qh[r])), hh);
    dot_block(rec, ph_, s.qa.data(), ih, eh);
    with_gaps(eh, _mm512_loadu_si512(rec + (ph_ + 1) * kLanes), s.q1, e1);
    __mmask16 keep = static_cast<__mmask16>(valid_[b]) & within(e1, root1);
    if (!keep) continue;
    // Stage 2.
    const __m512i mm = _mm512_loadu_si512(rec2 + pm_ * kLanes);
    __m512i im[3], e2[3];
    for (int r = 0; r < 3; ++r) im[r] = _mm512_add_epi32(_mm512_add_epi32(eh[r], _mm512_set1_epi32(static_cast<int>(s.qm[r]))), mm);
    dot_block(rec2, pm_, s.qb.data(), im, e2);
    with_gaps(e2, _mm512_loadu_si512(rec2 + (pm_ + 1) * kLanes), s.q2, e2);
    keep &= within(e2, root2);
    for (unsigned bits = keep; bits; bits &= bits - 1) {
      const int l = __builtin_ctz(bits);
      const std::size_t lane = lb0 + static_cast<std::size_t>(l);
      for (int k = 0; k < rp_; k += kLanes) __builtin_prefetch(&rowq_[lane * rp_ + k]);
      s.msurv.push_back({lane, {dev[0][l], dev[1][l], dev[2][l]}, level[l], {}, 0});
    }
#else
    // The same, one lane at a time.
    for (int l = 0; l < kLanes; ++l) {
      const std::size_t lane = lb0 + static_cast<std::size_t>(l);
      if (id_[lane] < 0) continue;
      bool in1 = false, in2 = false;
      for (int r = 0; r < 3; ++r) {
        std::uint32_t di = 0;
        for (int k = 0; k < gp_; ++k)
          for (int i = 0; i < 2; ++i)
            di += static_cast<std::uint32_t>(half(gd[static_cast<std::size_t>(k) * kLanes + l], i) *
                                             half(s.gm[static_cast<std::size_t>(r) * gp_ + k], i));
        dev[r][l] = static_cast<float>(di) * gstep;
        const float rhs = std::sqrt((tl[l] + dev[r][l]) * kUp);
        std::uint32_t m1, m2;
        lane_stages(b, l, s, r, m1, m2);
        in1 = in1 || step * (std::sqrt(static_cast<float>(m1)) - root1) - s.delta[r] <= rhs;
        in2 = in2 || step * (std::sqrt(static_cast<float>(m2)) - root2) - s.delta[r] <= rhs;
      }
      if (in1 && in2) s.msurv.push_back({lane, {dev[0][l], dev[1][l], dev[2][l]}, level[l], {}, 0});
    }
#endif
  }
  s.lanes += s.msurv.size();
  // The survivors' |x_r - a| from their integer rows (all coordinates), less dev_r: a lower
  // bound of the masked distance for the reference's evaluation.
  const std::vector<double>* tab = per_lane ? p.factor_sq : nullptr;
  for (Scratch::MaskedLane& m : s.msurv) {
    double root[3];
    row_bounds(m.lane, s, root, nullptr);
    for (int r = 0; r < 3; ++r) {
      const double x = std::max(0.0, root[r] - s.delta[r]);
      m.d[r] = static_cast<float>(std::max(0.0, x * x - static_cast<double>(m.dev[r]) * (1 + 1e-6)) * (1.0 - 1e-6));
    }
    m.key = order_key(std::min({m.d[0], m.d[1], m.d[2]}), tab, m.level);
  }
  // An exact search evaluates them in increasing lower bound of their penalised distance (in
  // the first leaf, with no best yet, all of them are sorted; later the smallest is taken
  // first): the nearest ones, measured first, rule out most of the others. Only speed depends
  // on this order (see scan_cluster).
  if (s.ordered() && s.msurv.size() > 1) {
    const auto less = [](const Scratch::MaskedLane& a, const Scratch::MaskedLane& b) {
      return a.key < b.key || (a.key == b.key && a.lane < b.lane);
    };
    if (t1 < kInf)
      std::iter_swap(s.msurv.begin(), std::min_element(s.msurv.begin(), s.msurv.end(), less));
    else
      std::sort(s.msurv.begin(), s.msurv.end(), less);
  }
  float t = t1;
  for (const Scratch::MaskedLane& m : s.msurv) {
    if (!(std::min({m.d[0], m.d[1], m.d[2]}) <= t)) continue;
    const double before = best.penalised;
    evaluate(m.lane, m.d, q, p, s, best);
    if (s.prune && best.penalised != before) t = threshold_f(s.slack * best.penalised, s.fmin);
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
  // The filled rows of scan_cluster_masked: the groups of weight 1 (all three features) as
  // they are, the others at the mean, in the principal basis like an unmasked query's; the
  // missing groups' masks; the rows' rounding allowance.
  s.tmp.resize(3 * static_cast<std::size_t>(D + pd_));
  s.gm.assign(3 * static_cast<std::size_t>(gp_), 0);
  for (int r = 0; r < 3; ++r) {
    const float* v = q.rotated.data() + static_cast<std::size_t>(r) * D;
    const float* w = q.weight.data() + static_cast<std::size_t>(r) * D;
    double* x = s.tmp.data() + static_cast<std::size_t>(r) * D;
    for (int g = 0; g < ng_; ++g) {
      const int t0 = 3 * g, t1 = std::min(D, 3 * g + 3);
      bool kept = true;
      for (int t = t0; t < t1; ++t) kept = kept && w[t] >= 1.f;
      for (int t = t0; t < t1; ++t) x[t] = kept ? v[t] - mean_[t] : 0.0;
      if (!kept) put_half(s.gm[static_cast<std::size_t>(r) * gp_ + g / 2], g % 2, 1);
    }
  }
  prepare_rows(s);
  for (int r = 0; r < 3; ++r) s.delta[r] = static_cast<float>(1e-4 * (umax_ + s.norm[r]) + 1e-4);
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
  // Tracked counts (see descend): the lanes' levels from the tracked copy, a leaf's smallest
  // factor from its tracked minimum.
  const bool tracked = uses_tracking(p, s);
  s.lane_counts = tracked;
  for (std::size_t i = 0; i < s.order.size(); ++i) {
    const auto [b, c] = s.order[i];
    if (s.prune && static_cast<double>(b) > threshold(s.slack * best.penalised, s.fmin)) break;
    if (max_leaves > 0 && visits >= max_leaves) return true;
    ++visits;  // counted even when ruled out below: the visited set depends on the query alone
    if (i + 1 < s.order.size()) prefetch_masked(s.order[i + 1].second);
    // The leaf's smallest factor can rule it out without measuring its members.
    if (s.prune && p.counts) {
      double f;
      if (tracked) {
        const std::vector<double>& table = *p.factor_sq;
        const std::uint32_t m = node_min_[static_cast<std::size_t>(block_node_[clusters_[c].first_block])];
        f = table[std::min<std::size_t>(m > p.c_min ? m - p.c_min : 0, table.size() - 1)];
      } else {
        f = min_factor(c, p, s.fmin);
      }
      if (static_cast<double>(b) > threshold(s.slack * best.penalised, f)) continue;
    }
    scan_cluster_masked(c, q, p, s, best);
  }
  return false;
}

// The query rows x_r - mean (s.tmp, 3 x dim) in the principal basis (double, stored float):
// their first `dims` coordinates and all of them as padded vectors, their norms beyond dims
// and dims2, their integer forms for the stages and the completion, their norms.
void ExactSearch::prepare_rows(Scratch& s) const {
  const int D = dim_;
  s.y.assign(3 * static_cast<std::size_t>(rs_), 0.f);
  s.yh.assign(3 * static_cast<std::size_t>(hs_), 0.f);
  s.qa.assign(3 * static_cast<std::size_t>(ph_), 0);
  s.qb.assign(3 * static_cast<std::size_t>(pm_), 0);
  s.yq.assign(3 * static_cast<std::size_t>(rp_), 0);
  double* ys = s.tmp.data() + 3 * static_cast<std::size_t>(D);
  project(s.tmp.data(), 3, ys);
  for (int r = 0; r < 3; ++r) {
    const double* y = ys + static_cast<std::size_t>(r) * pd_;
    double tail = 0, t1 = 0, t2 = 0;
    for (int j = D - 1; j >= 0; --j) {
      const double x = y[j];
      const float xf = static_cast<float>(x);
      s.y[static_cast<std::size_t>(r) * rs_ + j] = xf;
      if (j < d1_) s.yh[static_cast<std::size_t>(r) * hs_ + j] = xf;
      tail += x * x;
      if (j == d1_) t1 = tail;
      if (j == d2_) t2 = tail;
    }
    s.res1[r] = static_cast<float>(std::sqrt(t1));
    s.norm[r] = std::sqrt(tail);
    // The integer coordinates, quantised from the stored floats like the members'.
    s.qh[r] = s.qm[r] = 0;
    for (int j = 0; j < d2_; ++j) {
      const std::int32_t x = quantise(s.y[static_cast<std::size_t>(r) * rs_ + j]);
      const int jj = j < d1_ ? j : j - d1_;
      // -2 x as the low (even coordinate) or high (odd) 16 bits.
      put_half(j < d1_ ? s.qa[static_cast<std::size_t>(r) * ph_ + jj / 2] : s.qb[static_cast<std::size_t>(r) * pm_ + jj / 2],
               jj % 2, -2 * x);
      (j < d1_ ? s.qh[r] : s.qm[r]) += static_cast<std::uint32_t>(x * x);
    }
    s.q1[r] = quantise(static_cast<float>(std::sqrt(t1)));
    s.q2[r] = quantise(static_cast<float>(std::sqrt(t2)));
    // The completion's integer row: -2 x per coordinate, two to a pair, and |x|^2.
    s.yn[r] = 0;
    double err = 0, err_up = 0;
    for (int j = 0; j < D; ++j) {
      const double y = s.y[static_cast<std::size_t>(r) * rs_ + j];
      const std::int32_t x = quantise_row(y);
      put_half(s.yq[static_cast<std::size_t>(r) * rp_ + j / 2], j % 2, -2 * x);
      s.yn[r] += static_cast<std::uint32_t>(x * x);
      const double e = std::clamp(y / rq_, -static_cast<double>(rk_), static_cast<double>(rk_)) - x;
      err += e * e;
      err_up += (y / rq_ - x) * (y / rq_ - x);
    }
    s.yerr[r] = std::sqrt(err) * (1 + 1e-9);
    s.yerr_up[r] = std::sqrt(err_up) * (1 + 1e-9);
  }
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
  s.defer = false;
  s.free_order = slack == 1 && max_leaves <= 0;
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
    s.tmp.resize(3 * static_cast<std::size_t>(D + pd_));
    for (int r = 0; r < 3; ++r)
      for (int t = 0; t < D; ++t) s.tmp[static_cast<std::size_t>(r) * D + t] = q.rotated[static_cast<std::size_t>(r) * D + t] - mean_[t];
    prepare_rows(s);
    if (max_leaves > 0) {
      limited = descend_limited(q, p, max_leaves, s, best);
    } else {
      // Deferred evaluation (defer) for the exact answer only: with slack < 1 (approximate) the
      // answer depends on the order in which the best improves, which deferral changes.
      s.defer = s.prune && slack == 1;
      s.cont.clear();
      descend(q, p, s, best);
      if (s.defer) finish_deferred(q, p, s, best);
    }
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
