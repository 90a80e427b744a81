#include "surftex/mesh/uv.h"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <string>

#include "surftex/core/error.h"

namespace surftex {
namespace {

using PosKey = std::array<std::uint64_t, 3>;

PosKey pos_key(const Vec3& p) {
  // -0 and +0 weld as one vertex (repair.h), so they must compare equal here too.
  auto bits = [](double d) { return std::bit_cast<std::uint64_t>(d == 0.0 ? 0.0 : d); };
  return {bits(p.x), bits(p.y), bits(p.z)};
}

using FaceKey = std::array<PosKey, 3>;

FaceKey face_key(const TriMesh& m, Index f) {
  FaceKey k{pos_key(m.positions[m.faces[f][0]]), pos_key(m.positions[m.faces[f][1]]),
            pos_key(m.positions[m.faces[f][2]])};
  std::sort(k.begin(), k.end());
  return k;
}

}  // namespace

CornerUVs carry_corner_uvs(const TriMesh& raw, const CornerUVs& raw_uvs, const TriMesh& repaired) {
  if (raw_uvs.size() != raw.faces.size())
    throw InvalidArgument("carry_corner_uvs: " + std::to_string(raw_uvs.size()) + " UV triples for " +
                          std::to_string(raw.faces.size()) + " faces");
  std::vector<std::pair<FaceKey, Index>> index(raw.faces.size());
  for (Index f = 0; f < raw.num_faces(); ++f) index[f] = {face_key(raw, f), f};
  // Stable: among equal keys the first raw face comes first (repair_mesh keeps the first duplicate).
  std::stable_sort(index.begin(), index.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  CornerUVs out(repaired.faces.size());
  for (Index f = 0; f < repaired.num_faces(); ++f) {
    const FaceKey k = face_key(repaired, f);
    const auto it = std::lower_bound(index.begin(), index.end(), k, [](const auto& a, const FaceKey& b) { return a.first < b; });
    if (it == index.end() || it->first != k)
      throw InvalidArgument("carry_corner_uvs: repaired face " + std::to_string(f) + " matches no face as read");
    const Index r = it->second;
    for (int i = 0; i < 3; ++i) {
      const PosKey p = pos_key(repaired.positions[repaired.faces[f][i]]);
      int j = 0;
      while (j < 3 && pos_key(raw.positions[raw.faces[r][j]]) != p) ++j;
      out[f][i] = raw_uvs[r][j < 3 ? j : i];
    }
  }
  return out;
}

}  // namespace surftex
