#include "surftex/synth/search_exact_counts.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace surftex::exact {

// Node i's smallest count m, and the box and trailing-norm range of its candidates whose count
// is m: for a leaf from its members' counts (copied to lane_count_), for an inner node the union
// of its children's with the same m.
void CountTracker::track_node(std::size_t i) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const QuantisedBlocks& Q = *blocks_;
  const int hs = tree_->head_stride, d1 = Q.head_dims;
  const std::uint32_t* counts = counts_;
  const std::size_t w = 2 * static_cast<std::size_t>(hs);
  const KdTree::Node& nd = tree_->nodes[i];
  float* box = &low_box_[i * w];
  float& rlo = low_trailing_[2 * i];
  float& rhi = low_trailing_[2 * i + 1];
  std::fill(box, box + hs, kInf);
  std::fill(box + hs, box + w, -kInf);
  rlo = kInf;
  rhi = -kInf;
  if (nd.leaf < 0) {
    const std::uint32_t m = std::min(node_min_[i + 1], node_min_[nd.second]);
    node_min_[i] = m;
    for (const std::size_t c : {i + 1, static_cast<std::size_t>(nd.second)}) {
      if (node_min_[c] != m) continue;
      const float* cb = &low_box_[c * w];
      for (std::size_t j = 0; j < static_cast<std::size_t>(hs); ++j) {
        box[j] = std::min(box[j], cb[j]);
        box[hs + j] = std::max(box[hs + j], cb[hs + j]);
      }
      rlo = std::min(rlo, low_trailing_[2 * c]);
      rhi = std::max(rhi, low_trailing_[2 * c + 1]);
    }
    return;
  }
  const QuantisedBlocks::Leaf& cl = Q.leaves[nd.leaf];
  const std::size_t l0 = static_cast<std::size_t>(cl.first_block) * kLanes;
  const std::size_t l1 = l0 + static_cast<std::size_t>(cl.num_blocks) * kLanes;
  const std::int32_t* id = Q.candidate.data();
  std::uint32_t m = std::numeric_limits<std::uint32_t>::max();
  for (std::size_t l = l0; l < l1; ++l)
    if (id[l] >= 0) m = std::min(m, lane_count_[l] = counts[id[l]]);
  node_min_[i] = m;
  std::uint32_t low = 0;
  for (std::size_t l = l0; l < l1; ++l) {
    if (id[l] < 0 || lane_count_[l] != m) continue;
    ++low;
    for (int j = 0; j < d1; ++j) {
      const float x = Q.head_coords[l * d1 + j];
      box[j] = std::min(box[j], x);
      box[hs + j] = std::max(box[hs + j], x);
    }
    rlo = std::min(rlo, Q.head_trailing[l]);
    rhi = std::max(rhi, Q.head_trailing[l]);
  }
  for (int j = 0; j < d1; ++j) {  // rounded outwards like the node boxes
    box[j] -= 1e-6f * std::abs(box[j]) + 1e-7f;
    box[hs + j] += 1e-6f * std::abs(box[hs + j]) + 1e-7f;
  }
  for (int j = d1; j < hs; ++j) {  // padding bounds nothing
    box[j] = -kInf;
    box[hs + j] = kInf;
  }
  rlo *= 1.f - 1e-6f;
  rhi *= 1.f + 1e-6f;
  low_members_[i] = low_members_then_[i] = low;
}

void CountTracker::track(const std::uint32_t* counts) {
  // Incremental when tracking the same array again (its counts only rose since): only the
  // leaves with a changed count and the nodes above them are recomputed, which gives the same
  // state as the full pass below (each node's state is a function of its candidates' counts).
  const bool again = counts && counts == counts_;
  counts_ = nullptr;
  if (!counts) return;
  const QuantisedBlocks& Q = *blocks_;
  const std::size_t nn = tree_->nodes.size(), w = 2 * static_cast<std::size_t>(tree_->head_stride);
  counts_ = counts;  // track_node reads it
  if (!again) {
    node_min_.resize(nn);
    lane_count_.assign(Q.candidate.size(), 0);  // padding lanes keep 0
    low_box_.resize(nn * w);
    low_trailing_.resize(nn * 2);
    low_members_.assign(nn, 0);
    low_members_then_.assign(nn, 0);
    for (std::size_t i = nn; i-- > 0;) track_node(i);  // children follow their parent
    return;
  }
  dirty_.assign(nn, 0);
  const std::int32_t* id = Q.candidate.data();
  for (std::size_t i = nn; i-- > 0;) {
    const KdTree::Node& nd = tree_->nodes[i];
    bool changed;
    if (nd.leaf >= 0) {
      const QuantisedBlocks::Leaf& cl = Q.leaves[nd.leaf];
      const std::size_t l0 = static_cast<std::size_t>(cl.first_block) * kLanes;
      const std::size_t l1 = l0 + static_cast<std::size_t>(cl.num_blocks) * kLanes;
      changed = false;
      for (std::size_t l = l0; l < l1 && !changed; ++l) changed = id[l] >= 0 && counts[id[l]] != lane_count_[l];
    } else {
      changed = dirty_[i + 1] || dirty_[nd.second];
    }
    if (!changed) continue;
    track_node(i);
    dirty_[i] = 1;
  }
}

void CountTracker::count_raised(std::size_t candidate) {
  if (!counts_ || candidate >= blocks_->candidate_lane.size()) return;
  const std::size_t lane = static_cast<std::size_t>(blocks_->candidate_lane[candidate]);
  const std::uint32_t before = lane_count_[lane];
  lane_count_[lane] = counts_[candidate];
  // Left alone, the state stays valid: the leaf's minimum is still a lower bound of its
  // members' counts, and its low box still holds every member at that minimum (a subset of
  // those it was computed from). Recomputed (with the nodes above, whose state is a function
  // of their children's) when the set of those members has halved or emptied, which tightens
  // it: a few thousand times a pass instead of once per batch and changed leaf.
  const std::size_t node = static_cast<std::size_t>(blocks_->block_node[lane / kLanes]);
  if (before != node_min_[node] || counts_[candidate] == before) return;
  if (--low_members_[node] > low_members_then_[node] / 2) return;
  track_node(node);
  for (std::int32_t a = tree_->parent[node]; a >= 0; a = tree_->parent[static_cast<std::size_t>(a)])
    track_node(static_cast<std::size_t>(a));
}

}  // namespace surftex::exact
