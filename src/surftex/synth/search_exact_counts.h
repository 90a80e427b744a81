// Count tracking of the exact search (ExactSearch::track_counts, search_exact.h): while a
// pass runs, the counts only rise, so every tree node can keep the smallest count m of its
// candidates and the box (and trailing-norm range) of those whose count is m; the traversal
// then bounds a node's candidates at m by that box with factor f(m), and the others with
// f(m + 1). The state is written only between searches (track, count_raised) and read by
// them (const).
#pragma once

#include <cstdint>
#include <vector>

#include "surftex/synth/search_exact_blocks.h"
#include "surftex/synth/search_exact_tree.h"

namespace surftex::exact {

class CountTracker {
 public:
  CountTracker(const KdTree& tree, const QuantisedBlocks& blocks) : tree_(&tree), blocks_(&blocks) {}

  /// Starts (or refreshes) tracking `counts`, one per candidate, which must only rise until
  /// the next call; nullptr ends it. A call with the array of the previous call updates only
  /// what the changed counts touch (the same state as a full pass).
  void track(const std::uint32_t* counts);
  /// The count of `candidate` in the tracked array rose (without tracking: nothing to do).
  void count_raised(std::size_t candidate);

  /// The tracked array, nullptr when not tracking.
  const std::uint32_t* tracked() const { return counts_; }
  /// Per node: the smallest count of its candidates when last tracked.
  std::uint32_t node_min(std::size_t node) const { return node_min_[node]; }
  /// Per node: the box (as KdTree::boxes) and trailing-norm range of its candidates at node_min.
  const float* low_box(std::size_t node) const { return &low_box_[node * 2 * static_cast<std::size_t>(tree_->head_stride)]; }
  float low_trailing_lo(std::size_t node) const { return low_trailing_[2 * node]; }
  float low_trailing_hi(std::size_t node) const { return low_trailing_[2 * node + 1]; }
  /// Per lane: the count when last tracked (0 for padding lanes), no higher than the current one.
  const std::uint32_t* lane_counts() const { return lane_count_.data(); }

 private:
  void track_node(std::size_t node);

  const KdTree* tree_;
  const QuantisedBlocks* blocks_;
  const std::uint32_t* counts_ = nullptr;
  std::vector<std::uint32_t> node_min_;
  std::vector<std::uint32_t> lane_count_;
  std::vector<float> low_box_, low_trailing_;
  std::vector<char> dirty_;
  // Per leaf node, the members at the minimum count now and at the last recomputation.
  std::vector<std::uint32_t> low_members_, low_members_then_;
};

}  // namespace surftex::exact
