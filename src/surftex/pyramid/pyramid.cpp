#include "surftex/pyramid/pyramid.h"

#include <cassert>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

#include "surftex/core/error.h"
#include "surftex/mesh/subdivide.h"

namespace surftex {

namespace {
// v.resize(n), with the storage advised for transparent huge pages before it is zero-filled:
// where a 4 KiB page fault is slow (~10 us on our virtual machines) filling the 54M-entry
// arrays of a 1M-face level took 1.2 s; with 2 MiB pages 0.03 s, up to 0.6 s when the kernel
// must first assemble them.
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
}  // namespace

Kernel build_kernel(const HierarchyLevel& L, double support_sigmas) {
  const Index nf = L.num_faces();
  const double sigma = L.sigma;
  const double radius = support_sigmas * sigma;
  const double r2 = max_square_within(radius);  // d <= radius exactly when d^2 <= r2
  // What the search reads of a face, in one record rather than three arrays.
  struct Node {
    Vec3 centroid;
    Index across[3];
  };
  std::vector<Node> node;
  resize_huge_pages(node, nf);
  const double* area = L.area.data();
  Kernel K;
  K.support_sigmas = support_sigmas;
  K.offset.assign(nf + 1, 0);
  // Two passes over the faces, the first counting the rows, the second writing each row in
  // place: no per-row or per-chunk buffers, and every row depends on its face only, so the
  // result does not depend on the thread count or the schedule.
  #pragma omp parallel
  {
    #pragma omp for schedule(static)
    for (Index f = 0; f < nf; ++f) {
      node[f].centroid = L.centroid[f];
      for (int e = 0; e < 3; ++e) node[f].across[e] = L.conn.across(3 * f + e);
    }
    std::vector<Index> stamp(nf, kNone);
    constexpr int kLanes = 16;  // the rank count below pads a row to a multiple of this
    std::vector<Index> queue(64);   // reached faces in breadth-first order
    std::vector<double> dist2(64);  // their squared distance to the row's face
    std::vector<float> weight;
    std::vector<int> rank;
    // The faces reached from i through edge adjacency while d_ij <= radius (Eq. 5-6), in
    // breadth-first order into queue and dist2; returns their count.
    const auto gather = [&, r2](Index i) {
      Index* visited = stamp.data();
      const Node* nd = node.data();
      Index* qi = queue.data();
      double* qd = dist2.data();
      const Vec3 ci = nd[i].centroid;
      visited[i] = i;
      qi[0] = i;
      qd[0] = 0.0;  // the face itself
      std::size_t n = 1;
      for (std::size_t q = 0; q < n; ++q) {
        if (n + 3 + kLanes > queue.size()) {  // room for this face's neighbours and the pad
          queue.resize(2 * queue.size());
          dist2.resize(queue.size());
          qi = queue.data();
          qd = dist2.data();
        }
        const Node& a = nd[qi[q]];
        for (int e = 0; e < 3; ++e) {
          const Index g = a.across[e];
          if (g == kNone || visited[g] == i) continue;
          visited[g] = i;
          const Vec3 v = ci - nd[g].centroid;
          const double d2 = dot(v, v);
          qi[n] = g;  // stored always, kept by advancing n: no branch on the distance
          qd[n] = d2;
          n += d2 <= r2;
        }
      }
      return static_cast<int>(n);
    };
    #pragma omp for schedule(dynamic, 256)
    for (Index i = 0; i < nf; ++i) K.offset[i + 1] = gather(i);
    #pragma omp single
    for (Index i = 0; i < nf; ++i) K.offset[i + 1] += K.offset[i];
    #pragma omp sections  // the two zero-fills side by side
    {
      #pragma omp section
      resize_huge_pages(K.index, K.offset[nf]);
      #pragma omp section
      resize_huge_pages(K.weight, K.offset[nf]);
    }
    std::fill(stamp.begin(), stamp.end(), kNone);  // the second pass sees the same face ids again
    #pragma omp for schedule(dynamic, 256)
    for (Index i = 0; i < nf; ++i) {
      const int n = gather(i);
      const Index* qi = queue.data();
      weight.resize(n);
      for (int t = 0; t < n; ++t) {
        const double d = std::sqrt(dist2[t]) / sigma;  // = distance(centroid[i], centroid[j]) / sigma
        weight[t] = static_cast<float>(std::exp(-0.5 * d * d) * area[qi[t]]);  // Eq. 5
      }
      // Row in index order. Indices are distinct, so an entry's rank (the number of smaller
      // indices) is its place; the quadratic count vectorises and beats a sort on the usual ~54
      // entries. Long rows (small faces where sigma, the largest spacing, is large) are sorted.
      Index* ri = K.index.data() + K.offset[i];
      float* rw = K.weight.data() + K.offset[i];
      if (n <= 256) {
        // Padded to whole vectors with the largest index (the pad's own ranks are not used).
        const int m = (n + kLanes - 1) / kLanes * kLanes;
        std::fill(queue.begin() + n, queue.begin() + m, std::numeric_limits<Index>::max());
        rank.assign(m, 0);
        int* rk = rank.data();
        for (int b = 0; b < n; ++b) {
          const Index x = qi[b];
          for (int a = 0; a < m; ++a) rk[a] += x < qi[a];
        }
        for (int a = 0; a < n; ++a) {
          ri[rk[a]] = qi[a];
          rw[rk[a]] = weight[a];
        }
      } else {
        std::vector<std::uint64_t> packed(n);  // (index, position): sorts by index
        for (int t = 0; t < n; ++t) packed[t] = static_cast<std::uint64_t>(qi[t]) << 32 | static_cast<std::uint32_t>(t);
        std::sort(packed.begin(), packed.end());
        for (int t = 0; t < n; ++t) {
          const int from = static_cast<int>(packed[t] & 0xffffffffu);
          ri[t] = qi[from];
          rw[t] = weight[from];
        }
      }
    }
  }
  return K;
}

PyramidOps::PyramidOps(const FaceHierarchy& h, double support_sigmas) : h_(&h) {
  kernels_.resize(h.num_levels());
  for (int k = 1; k < h.num_levels(); ++k) kernels_[k] = build_kernel(h.level(k), support_sigmas);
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
}  // namespace

FaceSignal PyramidOps::convolve(int k, const FaceSignal& v) const {
  assert(k >= 1 && k < num_levels());
  const Kernel& K = kernels_[k];
  FaceSignal out(v.size());
  #pragma omp parallel for schedule(static)
  for (Index i = 0; i < K.num_rows(); ++i) out[i] = weighted_mean(K, i, v);
  return out;
}

FaceSignal PyramidOps::reduce(int k, const FaceSignal& fine) const {
  assert(k >= 1 && k < num_levels());
  const Kernel& K = kernels_[k];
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
  const Kernel& K = kernels_[k];
  const HierarchyLevel& L = h_->level(k);
  if (static_cast<Index>(coarse.size()) != h_->level(k - 1).num_faces())
    throw InvalidArgument("project: signal size does not match the level");
  const Index nf = L.num_faces();
  FaceSignal out(nf);
  #pragma omp parallel for schedule(static)
  for (Index i = 0; i < nf; ++i) {
    double s[3] = {0, 0, 0}, wsum = 0;
    for (std::int64_t t = K.offset[i]; t < K.offset[i + 1]; ++t) {
      const Index j = K.index[t];
      if (L.colour[j] != FaceColour::kWhite) continue;  // S(j) = 0: black children hold zero
      const double w = K.weight[t];
      const RGB& x = coarse[parent_of(j)];
      s[0] += w * x[0];
      s[1] += w * x[1];
      s[2] += w * x[2];
      wsum += w;
    }
    if (wsum > 0) {
      out[i] = {static_cast<float>(s[0] / wsum), static_cast<float>(s[1] / wsum), static_cast<float>(s[2] / wsum)};
    } else {
      // Decision: no white face within the support (possible only at colouring conflicts on a
      // tiny base): take the parent's value, which is what a constant signal needs.
      out[i] = coarse[parent_of(i)];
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
