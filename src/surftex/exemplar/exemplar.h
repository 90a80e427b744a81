// The analysis side (paper sections 4.6 and 5.1): the sample resampled onto two triangular
// grids (the image as it is, and turned by 90 degrees), their Gaussian and Laplacian
// pyramids, and the candidate neighbourhood vectors of every level.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/hierarchy/neighbourhood.h"
#include "surftex/image/image.h"
#include "surftex/pyramid/pyramid.h"

namespace surftex {

/// The smallest number of base rows r for which level 0 of the sample grid still has faces
/// with a complete neighbourhood (docs/method.md: a 12 x 12 sample with K = 3 has r = 3).
inline constexpr int kMinBaseRows = 3;

/// Valid sample sizes are m = r * 2^(K-1) with r >= kMinBaseRows (section 4.6).
int smallest_valid_sample_size(int levels);

/// Makes any image a valid sample for K levels: centre-crops to a square and resamples to the
/// nearest valid m (docs/method.md: "crop or resample it to a valid size and say so"). Lowers
/// `levels` when the image is too small for it (down to `min_levels`); throws InvalidArgument
/// naming the smallest valid size when even that is not possible. Each change made is appended
/// to `warnings` as one line.
Image prepare_sample(const Image& img, int& levels, std::vector<std::string>& warnings, int min_levels = 1);

/// One candidate of the analysis side: face `face` of grid `grid` (0: as is, 1: turned 90).
struct CandidateRef {
  std::int32_t grid;
  Index face;
};

/// Candidates of one analysis level and their neighbourhood vectors.
struct CandidateSet {
  int neighbourhood = 0;  ///< faces per neighbourhood (12, 36 or 72)
  int dim = 0;            ///< 3 * neighbourhood floats per vector
  std::vector<CandidateRef> refs;
  std::vector<float> features;  ///< refs.size() x dim, row-major, sector-ordered as Neighbourhoods

  std::size_t size() const { return refs.size(); }
  const float* feature(std::size_t c) const { return features.data() + c * dim; }
};

struct ExemplarOptions {
  int levels = 4;
  /// Faces per neighbourhood at each level; empty: 12 at level 0 and 36 above (section 6).
  std::vector<int> neighbourhood_sizes;
  /// Use the image turned by 90 degrees as a second grid (section 4.6: "doubles the sample").
  bool rotated_grid = true;
  /// Oriented synthesis (docs/direction.md): when not empty, one grid per angle (degrees,
  /// counter-clockwise as seen in the image) holding the sample turned by that angle, in place
  /// of the two grids above (values by bicubic interpolation). A turned sample leaves the grid's corners undefined: only faces
  /// whose neighbourhood centroids all map back onto the sample are candidates.
  std::vector<double> grid_angles;
};

/// Neighbourhood sizes for K levels: the given ones, or the paper's default (12, 36, 36, ...).
std::vector<int> resolve_neighbourhood_sizes(const std::vector<int>& sizes, int levels);

class Exemplar {
 public:
  /// `sample` must be m x m with m = r 2^(K-1), r >= kMinBaseRows (see prepare_sample).
  Exemplar(const Image& sample, const ExemplarOptions& options);

  int num_levels() const { return grid_.num_levels(); }
  int size_px() const { return size_px_; }
  int num_grids() const { return static_cast<int>(pyramids_.size()); }
  const FaceHierarchy& grid() const { return grid_; }
  const PyramidOps& ops() const { return *ops_; }
  const LaplacianPyramid& pyramid(int g) const { return pyramids_[g]; }
  const Neighbourhoods& neighbourhoods(int k) const { return nbhd_[k]; }
  const CandidateSet& candidates(int k) const { return cands_[k]; }
  const std::vector<int>& neighbourhood_sizes() const { return sizes_; }
  /// The angle (degrees, counter-clockwise) by which grid g holds the sample turned: the
  /// sample's rightward axis points that way in the grid's plane. Grid 1 of the isotropic pair
  /// (rotate90) is 90.
  double grid_angle(int g) const { return angles_[g]; }

  /// The sample as given to the constructor.
  const Image& image() const { return image_; }

  /// G_A[k] of every face of both grids whose centroid lies on the image (the grid is wider
  /// than the image): the sample's own colour distribution at level k.
  std::vector<RGB> face_values(int k) const;

  /// G_A[k] of a candidate.
  const RGB& value(int k, const CandidateRef& c) const { return pyramids_[c.grid].G[k][c.face]; }

 private:
  int size_px_ = 0;
  Image image_;
  std::vector<int> sizes_;
  FaceHierarchy grid_;
  std::unique_ptr<PyramidOps> ops_;
  std::vector<LaplacianPyramid> pyramids_;
  std::vector<double> angles_;
  bool turned_ = false;  // grids from ExemplarOptions::grid_angles
  std::vector<Neighbourhoods> nbhd_;
  std::vector<CandidateSet> cands_;
};

}  // namespace surftex
