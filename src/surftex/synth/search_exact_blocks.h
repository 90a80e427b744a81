// The quantised member blocks of the exact search's index (search_exact.h): each leaf's
// members in blocks of 16 lanes (lane = block * 16 + l), as 16-bit integers for the leaf
// scans' integer stages (search_exact_scan.h):
//  - stage records: the first `stage2_dims` principal coordinates and the two trailing norms
//    in steps of `stage_step`, in [-kQuant, kQuant];
//  - rows: all coordinates in steps of `row_step`, for the completion (row_bounds);
//  - group deviations: per group of three features (a face's colour) the squared deviation
//    from the mean, for queries with wild cards;
// and per leaf its full-space centroid and radius (the masked queries' triangle bound).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "surftex/exemplar/exemplar.h"
#include "surftex/synth/search_exact_basis.h"
#include "surftex/synth/search_exact_tree.h"

namespace surftex::exact {

constexpr int kLanes = 16;
/// The integer stages' coordinates lie in [-kQuant, kQuant].
constexpr int kQuant = 4095;

/// Sets the low (i = 0) or high (i = 1) 16 bits of a pair to x (|x| <= 2^15).
inline void put_half(std::int32_t& pair, int i, std::int32_t x) {
  const std::uint32_t h = static_cast<std::uint16_t>(static_cast<std::int16_t>(x));
  const std::uint32_t keep = i ? 0x0000FFFFu : 0xFFFF0000u;
  pair = static_cast<std::int32_t>((static_cast<std::uint32_t>(pair) & keep) | (i ? h << 16 : h));
}
/// The signed 16-bit half i of a pair.
inline std::int32_t half(std::int32_t pair, int i) {
  return static_cast<std::int16_t>(static_cast<std::uint32_t>(pair) >> (16 * i));
}

struct QuantisedBlocks {
  struct Leaf {
    std::int32_t first_block = 0, num_blocks = 0;
  };
  /// A member's row norm: its sum of squares and rounding error.
  struct RowNorm {
    std::uint32_t sq = 0;  ///< the row's sum of squares
    float err = 0;         ///< |u / row_step - U|, the row's rounding error in steps, rounded up
  };

  int dim = 0;          ///< feature dimension
  int head_dims = 0;    ///< tree and stage 1 coordinates
  int stage2_dims = 0;  ///< stage 2 coordinates (head_dims and the next ones)
  int head_pairs = 0;   ///< pairs of 16-bit coordinates per block record in stage 1
  int mid_pairs = 0;    ///< the same for the rest of stage 2
  double stage_step = 1;  ///< quantisation step of the stage records

  std::vector<Leaf> leaves;
  int leaf_stride = 0;              ///< leaves rounded up to 16 (leaf arrays are padded)
  std::vector<float> centroid;      ///< centroid[t * leaf_stride + c]: leaf c's full-space centroid
  std::vector<float> radius;        ///< per leaf: largest distance of a member to the centroid

  // Per lane.
  std::vector<std::int32_t> candidate;  ///< candidate index, -1 for padding
  std::vector<float> head_coords;       ///< head_coords[lane * head_dims + j]: the first coordinates
  std::vector<float> head_trailing;     ///< the norm beyond head_dims
  std::vector<float> centroid_dist;     ///< distance of the features to the leaf's centroid
  std::vector<RowNorm> row_norms;
  /// rows[lane * row_pairs + k]: coordinates 2 k, 2 k + 1 (quantise_row) as the low and high halves.
  std::vector<std::int32_t> rows;
  int row_pairs = 0;   ///< pairs per row (padded to 16)
  int row_limit = 0;   ///< largest integer magnitude of a row coordinate
  double row_step = 1;

  /// Stage records, one of 16-lane rows per block: stage1[(b * (head_pairs + 2) + k) * 16 + l]
  /// for k < head_pairs coordinates 2 k and 2 k + 1 (< head_dims, else 0) as the low and high
  /// halves, then the row of their sums of squares and the row of the norms beyond head_dims;
  /// stage2 the same for coordinates head_dims + 2 k (+ 1) < stage2_dims (mid_pairs pairs) and
  /// the norms beyond stage2_dims.
  std::vector<std::int32_t> stage1, stage2;
  std::vector<std::uint16_t> valid;  ///< per block: the lanes holding a candidate, one bit each

  /// group_dev[(b * group_pairs + g / 2) * 16 + l]: the squared deviation of group g (features
  /// 3 g, 3 g + 1, 3 g + 2) from the mean, in group_step steps rounded up, two groups to a pair.
  std::vector<std::int32_t> group_dev;
  int groups = 0, group_pairs = 0;
  double group_step = 1;
  double max_radius = 0;  ///< the largest distance of a candidate to the mean

  std::vector<std::int32_t> candidate_lane;  ///< per candidate: its lane
  std::vector<std::int32_t> block_node;      ///< per block: its leaf's tree node

  std::int32_t quantise(double x) const;      ///< a stage coordinate
  std::int32_t quantise_row(double x) const;  ///< a row coordinate

  /// `pc`: every candidate's principal coordinates (n rows of dim floats), `trailing1`,
  /// `trailing2` its norms beyond head_dims and stage2_dims.
  static QuantisedBlocks build(const CandidateSet& C, const PrincipalBasis& basis, const KdTree& tree,
                               const std::vector<float>& pc, const std::vector<float>& trailing1,
                               const std::vector<float>& trailing2, int stage2_dims);
  std::size_t memory_bytes() const;
};

inline std::int32_t QuantisedBlocks::quantise_row(double x) const {
  return static_cast<std::int32_t>(
      std::nearbyint(std::clamp(x / row_step, -static_cast<double>(row_limit), static_cast<double>(row_limit))));
}

inline std::int32_t QuantisedBlocks::quantise(double x) const {
  return static_cast<std::int32_t>(
      std::nearbyint(std::clamp(x / stage_step, -static_cast<double>(kQuant), static_cast<double>(kQuant))));
}

}  // namespace surftex::exact
