#include "surftex/synth/search_exact_blocks.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <omp.h>

namespace surftex::exact {

QuantisedBlocks QuantisedBlocks::build(const CandidateSet& C, const PrincipalBasis& basis, const KdTree& tree,
                                       const std::vector<float>& pc, const std::vector<float>& r1,
                                       const std::vector<float>& r2, int d2) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  QuantisedBlocks Q;
  const int D = C.dim;
  const int d1 = tree.head_dims;
  const std::int64_t N = static_cast<std::int64_t>(C.size());
  const std::vector<double>& mean = basis.mean;
  const auto& members = tree.leaf_members;
  Q.dim = D;
  Q.head_dims = d1;
  Q.stage2_dims = d2;
  Q.head_pairs = (d1 + 1) / 2;
  Q.mid_pairs = (d2 - d1 + 1) / 2;
  const int ph = Q.head_pairs, pm = Q.mid_pairs;

  const int m = static_cast<int>(members.size());
  Q.leaf_stride = (m + kLanes - 1) / kLanes * kLanes;
  const int mpad = Q.leaf_stride;
  Q.leaves.resize(m);
  Q.centroid.assign(static_cast<std::size_t>(D) * mpad, 0.f);
  Q.radius.assign(mpad, -1e30f);  // padding leaves: infinite bounds
  std::int64_t blocks = 0;
  for (int c = 0; c < m; ++c) {
    Q.leaves[c].first_block = static_cast<std::int32_t>(blocks);
    Q.leaves[c].num_blocks = static_cast<std::int32_t>((members[c].size() + kLanes - 1) / kLanes);
    blocks += Q.leaves[c].num_blocks;
  }
  const std::size_t lanes = static_cast<std::size_t>(blocks) * kLanes;
  // The step of the integer coordinates: the largest magnitude of the stages' coordinates and
  // norms maps to kQuant.
  double top = 0;
  for (std::int64_t c = 0; c < N; ++c) {
    const float* x = &pc[static_cast<std::size_t>(c) * D];
    for (int j = 0; j < d2; ++j) top = std::max(top, static_cast<double>(std::abs(x[j])));
    top = std::max({top, static_cast<double>(r1[c]), static_cast<double>(r2[c])});
  }
  Q.stage_step = top > 0 ? top / kQuant : 1.0;
  // Padding lanes: candidate -1 (masked out of every stage).
  // The completion's rows: all coordinates as 16-bit integers, their own step such that
  // D (2 kq)^2 < 2^32, two to a pair.
  {
    double all = 0;
    for (const float x : pc) all = std::max(all, static_cast<double>(std::abs(x)));
    Q.row_limit = static_cast<int>(std::min(4095.0, std::floor(std::sqrt(4294967295.0 / D) / 2) - 1));
    // A hair above all / row_limit, so that every member lies strictly inside the box of
    // +-row_limit steps (row_bounds: clamping the query is then a projection that keeps the members).
    Q.row_step = all > 0 ? all / Q.row_limit * (1 + 1e-9) : 1.0;
  }
  Q.row_pairs = ((D + 1) / 2 + kLanes - 1) / kLanes * kLanes;
  const int rp = Q.row_pairs;
  Q.rows.assign(lanes * rp, 0);
  Q.row_norms.assign(lanes, RowNorm{});
  Q.head_coords.assign(lanes * d1, 0.f);
  // For masked queries (the masked leaf scan): per member and group of three consecutive
  // features (a face's colour), the squared deviation from the mean, rounded up to group_step
  // steps (at most 32000 of them), two groups to a pair.
  Q.groups = (D + 2) / 3;
  Q.group_pairs = (Q.groups + 1) / 2;
  const int ng = Q.groups, gp = Q.group_pairs;
  {
    double gmax = 0, umax = 0;
    for (std::int64_t c = 0; c < N; ++c) {
      const float* f = C.feature(c);
      double u = 0;
      for (int g = 0; g < ng; ++g) {
        double e = 0;
        for (int t = 3 * g; t < std::min(D, 3 * g + 3); ++t) e += (f[t] - mean[t]) * (f[t] - mean[t]);
        gmax = std::max(gmax, e);
        u += e;
      }
      umax = std::max(umax, u);
    }
    Q.group_step = gmax > 0 ? gmax / 32000 : 1.0;
    Q.max_radius = std::sqrt(umax);
  }
  Q.group_dev.assign(static_cast<std::size_t>(blocks) * gp * kLanes, 0);
  Q.head_trailing.assign(lanes, 0.f);
  Q.stage1.assign(static_cast<std::size_t>(blocks) * (ph + 2) * kLanes, 0);
  Q.stage2.assign(static_cast<std::size_t>(blocks) * (pm + 2) * kLanes, 0);
  Q.valid.assign(blocks, 0);
  Q.centroid_dist.assign(lanes, 0.f);
  Q.candidate.assign(lanes, -1);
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
    for (int t = 0; t < D; ++t) Q.centroid[static_cast<std::size_t>(t) * mpad + c] = static_cast<float>(mu[t]);
    double murad = 0;
    for (std::size_t i = 0; i < mem.size(); ++i) {
      const std::int32_t a = mem[i];
      const float* pa = &pc[static_cast<std::size_t>(a) * D];
      const float* f = C.feature(a);
      double sm = 0;
      for (int t = 0; t < D; ++t) {
        const double e = static_cast<double>(f[t]) - Q.centroid[static_cast<std::size_t>(t) * mpad + c];
        sm += e * e;
      }
      murad = std::max(murad, std::sqrt(sm));
      const std::size_t lane = static_cast<std::size_t>(Q.leaves[c].first_block) * kLanes + i;
      const std::size_t b = lane / kLanes, l = lane % kLanes;
      std::copy(pa, pa + d1, &Q.head_coords[lane * d1]);
      std::uint32_t rn = 0;
      double err = 0;
      for (int j = 0; j < D; ++j) {
        const std::int32_t x = Q.quantise_row(pa[j]);
        put_half(Q.rows[lane * rp + j / 2], j % 2, x);
        rn += static_cast<std::uint32_t>(x * x);
        const double e = pa[j] / Q.row_step - x;
        err += e * e;
      }
      Q.row_norms[lane] = {rn, std::nextafter(static_cast<float>(std::sqrt(err) * (1 + 1e-9)), kInf)};
      for (int g = 0; g < ng; ++g) {
        double e = 0;
        for (int t = 3 * g; t < std::min(D, 3 * g + 3); ++t) e += (f[t] - mean[t]) * (f[t] - mean[t]);
        put_half(Q.group_dev[(b * gp + g / 2) * kLanes + l], g % 2,
                 static_cast<std::int32_t>(std::min(32767.0, std::ceil(e / Q.group_step))));
      }
      Q.head_trailing[lane] = r1[a];
      // The lane's stage records (see the header).
      std::int32_t* s1 = &Q.stage1[b * (ph + 2) * kLanes + l];
      std::int32_t* s2 = &Q.stage2[b * (pm + 2) * kLanes + l];
      std::uint32_t hh = 0, mm = 0;
      for (int j = 0; j < d2; ++j) {
        const std::int32_t x = Q.quantise(pa[j]);
        const int jj = j < d1 ? j : j - d1;
        put_half((j < d1 ? s1 : s2)[(jj / 2) * kLanes], jj % 2, x);
        (j < d1 ? hh : mm) += static_cast<std::uint32_t>(x * x);
      }
      s1[ph * kLanes] = static_cast<std::int32_t>(hh);
      s1[(ph + 1) * kLanes] = Q.quantise(r1[a]);
      s2[pm * kLanes] = static_cast<std::int32_t>(mm);
      s2[(pm + 1) * kLanes] = Q.quantise(r2[a]);
      Q.valid[b] |= static_cast<std::uint16_t>(1u << l);  // the block is this leaf's alone
      Q.centroid_dist[lane] = static_cast<float>(std::sqrt(sm) * kUp);
      Q.candidate[lane] = a;
    }
    Q.radius[c] = static_cast<float>(murad * kUp);
  }
  // For count tracking: each candidate's lane, each block's leaf node.
  Q.candidate_lane.assign(C.size(), -1);
  for (std::size_t l = 0; l < lanes; ++l)
    if (Q.candidate[l] >= 0) Q.candidate_lane[static_cast<std::size_t>(Q.candidate[l])] = static_cast<std::int32_t>(l);
  Q.block_node.assign(static_cast<std::size_t>(blocks), -1);
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
    const KdTree::Node& nd = tree.nodes[i];
    if (nd.leaf < 0) continue;
    const Leaf& cl = Q.leaves[nd.leaf];
    std::fill_n(Q.block_node.begin() + cl.first_block, cl.num_blocks, static_cast<std::int32_t>(i));
  }
  return Q;
}

std::size_t QuantisedBlocks::memory_bytes() const {
  const std::size_t floats = head_coords.size() + head_trailing.size() + centroid_dist.size() + centroid.size() + radius.size();
  return sizeof(float) * floats +
         4 * (stage1.size() + stage2.size() + group_dev.size() + rows.size() + 2 * row_norms.size() + candidate.size()) +
         2 * valid.size() + sizeof(Leaf) * leaves.size();
}

}  // namespace surftex::exact
