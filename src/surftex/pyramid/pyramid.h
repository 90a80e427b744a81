// Gaussian and Laplacian pyramids of per-face signals on a FaceHierarchy (paper sections
// 4.1, 4.4, 4.5, 4.7; indexing as in docs/method.md "Pyramid indexing").
//
//   G[k-1] = reduce(G[k])        = downsample(convolve_k(G[k]))        (Eq. 3)
//   L[k]   = G[k] - project(G[k-1])                                    (Eq. 4, index fixed)
//   G[k]   = L[k] + project(G[k-1])                                    (Eq. 9, exact inverse)
//
// convolve_k uses the kernel of level k: W_ij = exp(-(d_ij / sigma_k)^2 / 2) * area_j over the
// faces j reached from i through edge adjacency while d_ij <= 3 sigma_k (Eq. 5-6).
// Downsampling keeps the value of each coarse face's centre child; upsampling gives each white
// child its parent's value and each black child 0; project divides by the weight of the faces
// that received a value (Eq. 7-8), so a constant stays constant.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <vector>

#include "surftex/core/types.h"
#include "surftex/hierarchy/face_hierarchy.h"

namespace surftex {

/// Sparse convolution weights of one level (rows in CSR form, weights not normalised).
struct Kernel {
  std::vector<std::int64_t> offset;  ///< row i spans [offset[i], offset[i+1])
  std::vector<Index> index;
  std::vector<float> weight;
  /// Support radius in units of sigma (3 in the paper).
  double support_sigmas = 3.0;

  Index num_rows() const { return offset.empty() ? 0 : static_cast<Index>(offset.size() - 1); }
  std::size_t num_entries() const { return index.size(); }
};

/// Builds the level's kernel from geometry only (centroids, areas, sigma).
Kernel build_kernel(const HierarchyLevel& level, double support_sigmas = 3.0);

/// The level-to-level operators of one hierarchy, applied to any signal. A level's kernel is
/// built the first time convolve, reduce or kernel asks for it (once, thread-safe) and kept;
/// project uses it when it is there and otherwise searches each row as it goes (the same
/// rows, so the same result, without holding them).
class PyramidOps {
 public:
  explicit PyramidOps(const FaceHierarchy& h, double support_sigmas = 3.0);
  ~PyramidOps();
  PyramidOps(PyramidOps&&) noexcept;

  const FaceHierarchy& hierarchy() const { return *h_; }
  int num_levels() const { return h_->num_levels(); }
  /// The kernel of level k >= 1, built now if it is not yet. Throws InvalidArgument for a
  /// level without one.
  const Kernel& kernel(int k) const;
  /// Whether level k's kernel has been built.
  bool has_kernel(int k) const;

  /// Normalised convolution at level k >= 1 (Eq. 6).
  FaceSignal convolve(int k, const FaceSignal& v) const;
  /// Level k (>= 1) to level k-1.
  FaceSignal reduce(int k, const FaceSignal& fine) const;
  /// Level k-1 to level k (k >= 1): upsample by colour, then normalised convolution (Eq. 7-8).
  FaceSignal project(int k, const FaceSignal& coarse) const;

 private:
  struct LazyKernel {
    std::once_flag once;
    std::atomic<bool> built{false};
    Kernel kernel;
  };
  const FaceHierarchy* h_;
  double support_;
  std::unique_ptr<LazyKernel[]> kernels_;  // [0] is never built: level 0 is never convolved
};

struct LaplacianPyramid {
  std::vector<FaceSignal> G;  ///< G[k], k = 0..K-1
  std::vector<FaceSignal> L;  ///< L[k], k = 1..K-1; L[0] is empty
};

/// The Laplacian pyramid transform of a signal on the finest level.
LaplacianPyramid laplacian_analysis(const PyramidOps& ops, FaceSignal finest);

/// Its inverse: rebuilds G[1..K-1] from G[0] and L[1..K-1]; returns the finest level.
FaceSignal laplacian_synthesis(const PyramidOps& ops, const FaceSignal& g0, const std::vector<FaceSignal>& L);

}  // namespace surftex
