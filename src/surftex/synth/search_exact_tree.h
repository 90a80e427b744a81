// The kd-tree of the exact search's index (search_exact.h), on the candidates' first
// `head_dims` principal coordinates: the widest coordinate split at its median until a node
// holds at most leaf_size candidates. Every node keeps the bounding box of its candidates
// there and the range of their norms beyond (the trailing norms), both rounded outwards.
#pragma once

#include <cstdint>
#include <vector>

namespace surftex::exact {

struct KdTree {
  struct Node {
    std::int32_t second = -1;  ///< second child (the first is the next node); -1 for a leaf
    std::int32_t leaf = -1;    ///< leaf index, -1 for an inner node
    float trailing_lo = 0, trailing_hi = 0;  ///< range of the norms beyond head_dims
  };
  int head_dims = 0;    ///< coordinates of the tree
  int head_stride = 0;  ///< head_dims rounded up to 16 (the boxes' vectors)
  std::vector<Node> nodes;            ///< depth-first order (a first child follows its parent), root 0
  std::vector<float> boxes;           ///< per node: head_stride lower bounds, then head_stride upper
                                      ///< (padding: -inf, inf, which bounds nothing)
  std::vector<std::int32_t> parent;   ///< per node, -1 for the root
  std::vector<std::vector<std::int32_t>> leaf_members;  ///< candidates per leaf (kept for the build)

  const float* box(std::size_t node) const { return &boxes[node * 2 * static_cast<std::size_t>(head_stride)]; }

  /// `coords`: n rows of `stride` floats, the principal coordinates; `trailing`: each
  /// candidate's norm beyond head_dims. Deterministic.
  static KdTree build(const std::vector<float>& coords, int stride, const std::vector<float>& trailing, int head_dims,
                      int leaf_size);
};

}  // namespace surftex::exact
