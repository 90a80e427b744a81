#include "surftex/pyramid/pyramid.h"

#include <cassert>
#include <algorithm>
#include <cmath>

#include "surftex/core/error.h"
#include "surftex/mesh/subdivide.h"

namespace surftex {

Kernel build_kernel(const HierarchyLevel& L, double support_sigmas) {
  const Index nf = L.num_faces();
  const double sigma = L.sigma;
  const double radius = support_sigmas * sigma;
  Kernel K;
  K.support_sigmas = support_sigmas;
  K.offset.assign(nf + 1, 0);
  // Rows are gathered per thread, then concatenated in face order (deterministic).
  std::vector<std::vector<Index>> rows_i(nf);
  std::vector<std::vector<float>> rows_w(nf);
  #pragma omp parallel
  {
    std::vector<Index> stamp(nf, kNone);
    std::vector<Index> queue;
    #pragma omp for schedule(dynamic, 256)
    for (Index i = 0; i < nf; ++i) {
      queue.clear();
      queue.push_back(i);
      stamp[i] = i;
      for (std::size_t q = 0; q < queue.size(); ++q) {
        const Index f = queue[q];
        for (int e = 0; e < 3; ++e) {
          const Index g = L.conn.across(3 * f + e);
          if (g == kNone || stamp[g] == i) continue;
          stamp[g] = i;
          if (distance(L.centroid[i], L.centroid[g]) <= radius) queue.push_back(g);
        }
      }
      std::sort(queue.begin(), queue.end());
      auto& ri = rows_i[i];
      auto& rw = rows_w[i];
      ri = queue;
      rw.resize(ri.size());
      for (std::size_t t = 0; t < ri.size(); ++t) {
        const double d = distance(L.centroid[i], L.centroid[ri[t]]) / sigma;
        rw[t] = static_cast<float>(std::exp(-0.5 * d * d) * L.area[ri[t]]);
      }
    }
  }
  for (Index i = 0; i < nf; ++i) K.offset[i + 1] = K.offset[i] + static_cast<std::int64_t>(rows_i[i].size());
  K.index.resize(K.offset[nf]);
  K.weight.resize(K.offset[nf]);
  for (Index i = 0; i < nf; ++i) {
    std::copy(rows_i[i].begin(), rows_i[i].end(), K.index.begin() + K.offset[i]);
    std::copy(rows_w[i].begin(), rows_w[i].end(), K.weight.begin() + K.offset[i]);
    std::vector<Index>().swap(rows_i[i]);
    std::vector<float>().swap(rows_w[i]);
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
