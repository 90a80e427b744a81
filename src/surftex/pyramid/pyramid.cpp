#include "surftex/pyramid/pyramid.h"

#include <cassert>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

#include "surftex/core/error.h"
#include "surftex/mesh/subdivide.h"

namespace surftex {

namespace {
// v.resize(n), with the storage advised for transparent huge pages before it is zero-filled:
// on virtual machines where a 4 KiB page fault is slow, filling the tens of millions of
// entries of a 1M-face level's kernel is dominated by page faults, and 2 MiB pages take most
// of them away.
template <class T>
void resize_huge_pages(std::vector<T>& v, std::size_t n) {
  v.reserve(n);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const std::uintptr_t page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  const std::uintptr_t b = (reinterpret_cast<std::uintptr_t>(v.data()) + page - 1) & ~(page - 1);
  const std::uintptr_t e = reinterpret_cast<std::uintptr_t>(v.data() + n) & ~(page - 1);
  if (e > b) madvise(reinterpret_cast<void*>(b), e - b, MADV_HUGEPAGE);  // advisory: failure is harmless
#endif
  v.resize(n);
}

// The largest double whose square root is <= r, so that sqrt(x) <= r exactly when x <= this
// (sqrt is correctly rounded, hence monotone); -1 for r < 0, NaN for NaN.
double max_square_within(double r) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  if (r < 0) return -1;
  double x = r * r;
  if (!(r < inf)) return x;
  while (std::sqrt(x) > r) x = std::nextafter(x, 0.0);
  while (std::sqrt(std::nextafter(x, inf)) <= r) x = std::nextafter(x, inf);
  return x;
}

// What a row's search reads of a face, in one record rather than three arrays.
struct KernelNode {
  Vec3 centroid;
  Index across[3];
};

std::vector<KernelNode> kernel_nodes(const HierarchyLevel& L) {
  const Index nf = L.num_faces();
  std::vector<KernelNode> node;
  resize_huge_pages(node, nf);
  #pragma omp parallel for schedule(static)
  for (Index f = 0; f < nf; ++f) {
    node[f].centroid = L.centroid[f];
    for (int e = 0; e < 3; ++e) node[f].across[e] = L.conn.across(3 * f + e);
  }
  return node;
}

// One thread's search for the rows of a level's kernel (Eq. 5-6): the faces reached from i
// through edge adjacency while d_ij <= radius, with their weights, in index order. Every row
// depends on its face only, so whoever asks for it (build_kernel's two passes, the streaming
// project) gets the same numbers in the same order on any thread count or schedule.
class RowSearch {
 public:
  RowSearch(const HierarchyLevel& L, const KernelNode* node, double support_sigmas)
      : node_(node),
        area_(L.area.data()),
        sigma_(L.sigma),
        r2_(max_square_within(support_sigmas * L.sigma)),  // d <= radius exactly when d^2 <= r2
        stamp_(L.num_faces(), kNone),
        queue_(64),
        dist2_(64) {}

  // The faces of row i in breadth-first order into queue_ and dist2_; returns their count.
  int gather(Index i) {
    Index* visited = stamp_.data();
    Index* qi = queue_.data();
    double* qd = dist2_.data();
    const Vec3 ci = node_[i].centroid;
    visited[i] = i;
    qi[0] = i;
    qd[0] = 0.0;  // the face itself
    std::size_t n = 1;
    for (std::size_t q = 0; q < n; ++q) {
      if (n + 3 + kLanes > queue_.size()) {  // room for this face's neighbours and the pad
        queue_.resize(2 * queue_.size());
        dist2_.resize(queue_.size());
        qi = queue_.data();
        qd = dist2_.data();
      }
      const KernelNode& a = node_[qi[q]];
      for (int e = 0; e < 3; ++e) {
        const Index g = a.across[e];
        if (g == kNone || visited[g] == i) continue;
        visited[g] = i;
        const Vec3 v = ci - node_[g].centroid;
        const double d2 = dot(v, v);
        qi[n] = g;  // stored always, kept by advancing n: no branch on the distance
        qd[n] = d2;
        n += d2 <= r2_;
      }
    }
    return static_cast<int>(n);
  }

  // Row i (gather's n faces, gathered just before) in index order into ri and rw.
  void write_row(int n, Index* ri, float* rw) {
    const Index* qi = queue_.data();
    weight_.resize(n);
    for (int t = 0; t < n; ++t) {
      const double d = std::sqrt(dist2_[t]) / sigma_;  // = distance(centroid[i], centroid[j]) / sigma
      weight_[t] = static_cast<float>(std::exp(-0.5 * d * d) * area_[qi[t]]);  // Eq. 5
    }
    // Indices are distinct, so an entry's rank (the number of smaller indices) is its place;
    // the quadratic count vectorises and beats a sort on the usual ~54 entries. Long rows
    // (small faces where sigma, the largest spacing, is large) are sorted.
    if (n <= 256) {
      // Padded to whole vectors with the largest index (the pad's own ranks are not used).
      const int m = (n + kLanes - 1) / kLanes * kLanes;
      std::fill(queue_.begin() + n, queue_.begin() + m, std::numeric_limits<Index>::max());
      rank_.assign(m, 0);
      int* rk = rank_.data();
      for (int b = 0; b < n; ++b) {
        const Index x = qi[b];
        for (int a = 0; a < m; ++a) rk[a] += x < qi[a];
      }
      for (int a = 0; a < n; ++a) {
        ri[rk[a]] = qi[a];
        rw[rk[a]] = weight_[a];
      }
    } else {
      packed_.resize(n);  // (index, position): sorts by index
      for (int t = 0; t < n; ++t) packed_[t] = static_cast<std::uint64_t>(qi[t]) << 32 | static_cast<std::uint32_t>(t);
      std::sort(packed_.begin(), packed_.end());
      for (int t = 0; t < n; ++t) {
        const int from = static_cast<int>(packed_[t] & 0xffffffffu);
        ri[t] = qi[from];
        rw[t] = weight_[from];
      }
    }
  }

  // Row i into the search's own buffers (index(), weight()); returns its length.
  int row(Index i) {
    const int n = gather(i);
    if (row_index_.size() < static_cast<std::size_t>(n)) {
      row_index_.resize(n);
      row_weight_.resize(n);
    }
    write_row(n, row_index_.data(), row_weight_.data());
    return n;
  }
  const Index* index() const { return row_index_.data(); }
  const float* weight() const { return row_weight_.data(); }

  // Forgets the faces seen, so that rows already searched can be searched again.
  void reset() { std::fill(stamp_.begin(), stamp_.end(), kNone); }

 private:
  static constexpr int kLanes = 16;  // the rank count pads a row to a multiple of this
  const KernelNode* node_;
  const double* area_;
  double sigma_, r2_;
  std::vector<Index> stamp_;  // stamp_[g] == i: face g seen by row i
  std::vector<Index> queue_;   // reached faces in breadth-first order
  std::vector<double> dist2_;  // their squared distance to the row's face
  std::vector<float> weight_;
  std::vector<int> rank_;
  std::vector<std::uint64_t> packed_;
  std::vector<Index> row_index_;
  std::vector<float> row_weight_;
};
}  // namespace

Kernel build_kernel(const HierarchyLevel& L, double support_sigmas) {
  const Index nf = L.num_faces();
  const std::vector<KernelNode> node = kernel_nodes(L);
  Kernel K;
  K.support_sigmas = support_sigmas;
  K.offset.assign(nf + 1, 0);
  // Two passes over the faces, the first counting the rows, the second writing each row in
  // place: no per-row or per-chunk buffers.
  #pragma omp parallel
  {
    RowSearch rows(L, node.data(), support_sigmas);
    #pragma omp for schedule(dynamic, 256)
    for (Index i = 0; i < nf; ++i) K.offset[i + 1] = rows.gather(i);
    #pragma omp single
    for (Index i = 0; i < nf; ++i) K.offset[i + 1] += K.offset[i];
    #pragma omp sections  // the two zero-fills side by side
    {
      #pragma omp section
      resize_huge_pages(K.index, K.offset[nf]);
      #pragma omp section
      resize_huge_pages(K.weight, K.offset[nf]);
    }
    rows.reset();  // the second pass sees the same face ids again
    #pragma omp for schedule(dynamic, 256)
    for (Index i = 0; i < nf; ++i) {
      const int n = rows.gather(i);
      rows.write_row(n, K.index.data() + K.offset[i], K.weight.data() + K.offset[i]);
    }
  }
  return K;
}

PyramidOps::PyramidOps(const FaceHierarchy& h, double support_sigmas)
    : h_(&h), support_(support_sigmas), kernels_(std::make_unique<LazyKernel[]>(h.num_levels())) {}

PyramidOps::~PyramidOps() = default;
PyramidOps::PyramidOps(PyramidOps&&) noexcept = default;

const Kernel& PyramidOps::kernel(int k) const {
  if (k < 1 || k >= num_levels()) throw InvalidArgument("kernel: no level " + std::to_string(k) + " with a kernel");
  LazyKernel& lk = kernels_[k];
  std::call_once(lk.once, [&] {
    lk.kernel = build_kernel(h_->level(k), support_);
    lk.built.store(true, std::memory_order_release);
  });
  return lk.kernel;
}

bool PyramidOps::has_kernel(int k) const {
  return k >= 1 && k < num_levels() && kernels_[k].built.load(std::memory_order_acquire);
}

namespace {
inline RGB weighted_mean(const Kernel& K, Index i, const FaceSignal& v) {
  double s[3] = {0, 0, 0}, wsum = 0;
  for (std::int64_t t = K.offset[i]; t < K.offset[i + 1]; ++t) {
    const double w = K.weight[t];
    const RGB& x = v[K.index[t]];
    s[0] += w * x[0];
    s[1] += w * x[1];
    s[2] += w * x[2];
    wsum += w;
  }
  return {static_cast<float>(s[0] / wsum), static_cast<float>(s[1] / wsum), static_cast<float>(s[2] / wsum)};
}

// project's value of face i from its kernel row (n entries in index order): the normalised
// convolution of the upsampled coarse signal, where only white children carry a value.
inline RGB projected(const HierarchyLevel& L, const FaceSignal& coarse, Index i, const Index* index, const float* weight,
                     std::int64_t n) {
  double s[3] = {0, 0, 0}, wsum = 0;
  for (std::int64_t t = 0; t < n; ++t) {
    const Index j = index[t];
    if (L.colour[j] != FaceColour::kWhite) continue;  // S(j) = 0: black children hold zero
    const double w = weight[t];
    const RGB& x = coarse[parent_of(j)];
    s[0] += w * x[0];
    s[1] += w * x[1];
    s[2] += w * x[2];
    wsum += w;
  }
  if (wsum > 0) return {static_cast<float>(s[0] / wsum), static_cast<float>(s[1] / wsum), static_cast<float>(s[2] / wsum)};
  // Decision: no white face within the support (possible only at colouring conflicts on a
  // tiny base): take the parent's value, which is what a constant signal needs.
  return coarse[parent_of(i)];
}
}  // namespace

FaceSignal PyramidOps::convolve(int k, const FaceSignal& v) const {
  assert(k >= 1 && k < num_levels());
  const Kernel& K = kernel(k);
  FaceSignal out(v.size());
  #pragma omp parallel for schedule(static)
  for (Index i = 0; i < K.num_rows(); ++i) out[i] = weighted_mean(K, i, v);
  return out;
}

FaceSignal PyramidOps::reduce(int k, const FaceSignal& fine) const {
  assert(k >= 1 && k < num_levels());
  const Kernel& K = kernel(k);
  const Index nc = h_->level(k - 1).num_faces();
  if (static_cast<Index>(fine.size()) != K.num_rows()) throw InvalidArgument("reduce: signal size does not match the level");
  FaceSignal out(nc);
  // Convolve only where the downsampling reads: the centre children.
  #pragma omp parallel for schedule(static)
  for (Index p = 0; p < nc; ++p) out[p] = weighted_mean(K, child_centre(p), fine);
  return out;
}

FaceSignal PyramidOps::project(int k, const FaceSignal& coarse) const {
  assert(k >= 1 && k < num_levels());
  const HierarchyLevel& L = h_->level(k);
  if (static_cast<Index>(coarse.size()) != h_->level(k - 1).num_faces())
    throw InvalidArgument("project: signal size does not match the level");
  const Index nf = L.num_faces();
  FaceSignal out(nf);
  if (has_kernel(k)) {
    const Kernel& K = kernels_[k].kernel;
    #pragma omp parallel for schedule(static)
    for (Index i = 0; i < nf; ++i)
      out[i] = projected(L, coarse, i, K.index.data() + K.offset[i], K.weight.data() + K.offset[i], K.offset[i + 1] - K.offset[i]);
    return out;
  }
  // Decision: without a stored kernel each row is searched as it is used and then dropped
  // (the same rows, so the same numbers, as the stored kernel's). A synthesis projects each
  // level once, and storing the rows first took longer (two searches per row, the arrays
  // zero-filled, written and read back) and held ~54 entries (8 bytes each) per face: 0.43 GB
  // for the 1M-face bunny's finest level. Who projects a level repeatedly calls kernel(k) once.
  const std::vector<KernelNode> node = kernel_nodes(L);
  #pragma omp parallel
  {
    RowSearch rows(L, node.data(), support_);
    #pragma omp for schedule(dynamic, 256)
    for (Index i = 0; i < nf; ++i) {
      const int n = rows.row(i);
      out[i] = projected(L, coarse, i, rows.index(), rows.weight(), n);
    }
  }
  return out;
}

LaplacianPyramid laplacian_analysis(const PyramidOps& ops, FaceSignal finest) {
  const int K = ops.num_levels();
  LaplacianPyramid P;
  P.G.resize(K);
  P.L.resize(K);
  P.G[K - 1] = std::move(finest);
  for (int k = K - 1; k >= 1; --k) P.G[k - 1] = ops.reduce(k, P.G[k]);
  for (int k = 1; k < K; ++k) {
    const FaceSignal up = ops.project(k, P.G[k - 1]);
    FaceSignal& l = P.L[k];
    l.resize(up.size());
    for (std::size_t i = 0; i < up.size(); ++i)
      for (int c = 0; c < 3; ++c) l[i][c] = P.G[k][i][c] - up[i][c];
  }
  return P;
}

FaceSignal laplacian_synthesis(const PyramidOps& ops, const FaceSignal& g0, const std::vector<FaceSignal>& L) {
  FaceSignal g = g0;
  for (int k = 1; k < ops.num_levels(); ++k) {
    FaceSignal up = ops.project(k, g);
    for (std::size_t i = 0; i < up.size(); ++i)
      for (int c = 0; c < 3; ++c) up[i][c] += L[k][i][c];
    g = std::move(up);
  }
  return g;
}

}  // namespace surftex
