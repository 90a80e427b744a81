#include "surftex/synth/coherence.h"

#include <algorithm>
#include <string>

#include "surftex/core/error.h"

namespace surftex {

CoherenceTable::CoherenceTable(const Exemplar& ex, int k) {
  if (k < 0 || k >= ex.num_levels())
    throw InvalidArgument("coherence: level " + std::to_string(k) + " is not one of the sample's " +
                          std::to_string(ex.num_levels()));
  const Neighbourhoods& NA = ex.neighbourhoods(k);
  const CandidateSet& C = ex.candidates(k);
  n_ = NA.size;
  p_ = n_ / 3;
  na_ = ex.grid().level(k).num_faces();
  if (NA.num_faces() != na_ || C.neighbourhood != n_)
    throw InvalidArgument("coherence: the candidates do not belong to this analysis level");
  inv_.assign(static_cast<std::size_t>(n_) * na_, kNone);
  for (Index b = 0; b < na_; ++b) {
    const Index* nb = NA.of(b);
    for (int t = 0; t < n_; ++t) {
      if (nb[t] == kNone) continue;
      Index& slot = inv_[static_cast<std::size_t>(t) * na_ + nb[t]];
      if (slot == kNone) slot = b;  // a regular grid has one; keep the first
    }
  }
  cand_.assign(static_cast<std::size_t>(ex.num_grids()) * na_, -1);
  for (std::size_t c = 0; c < C.size(); ++c)
    cand_[static_cast<std::size_t>(C.refs[c].grid) * na_ + C.refs[c].face] = static_cast<std::int32_t>(c);
}

void CoherenceTable::candidates(const Neighbourhoods& N, const std::vector<Source>& src, Index f,
                                std::vector<std::int64_t>& out) const {
  out.clear();
  if (N.size != n_) throw InvalidArgument("coherence: the synthesis neighbourhoods have another size");
  auto add = [&](std::int32_t grid, Index b) {
    if (grid < 0 || b == kNone) return;
    const std::int32_t c = cand_[static_cast<std::size_t>(grid) * na_ + b];
    if (c >= 0) out.push_back(c);
  };
  add(src[f].grid, src[f].face);
  const Index* nb = N.of(f);
  for (int t = 0; t < n_; ++t) {
    if (nb[t] == kNone) continue;
    const Source& a = src[nb[t]];
    if (a.grid < 0 || a.face == kNone) continue;
    const int sf = t / p_, i = t % p_;
    for (int r = 0; r < 3; ++r) {
      const int tb = ((sf - r + 3) % 3) * p_ + i;
      add(a.grid, inv_[static_cast<std::size_t>(tb) * na_ + a.face]);
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

}  // namespace surftex
