#include "surftex/eval/result.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "surftex/core/error.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/raster.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/units.h"

namespace surftex {

std::vector<TriMesh> rebuild_levels(const TriMesh& finest, int levels, std::string* why_not) {
  auto fail = [&](const std::string& why) {
    if (why_not) *why_not = why;
    return std::vector<TriMesh>{};
  };
  if (levels < 1) throw InvalidArgument("levels must be at least 1 (got " + std::to_string(levels) + ")");
  std::vector<TriMesh> out(static_cast<std::size_t>(levels));
  out.back() = finest;
  for (int k = levels - 1; k >= 1; --k) {
    const TriMesh& fine = out[k];
    const std::string at = "level " + std::to_string(k) + " of " + std::to_string(levels);
    if (fine.num_faces() == 0 || fine.num_faces() % 4 != 0)
      return fail(at + ": " + std::to_string(fine.num_faces()) + " faces is not a multiple of 4");
    TriMesh coarse;
    const Index nc = fine.num_faces() / 4;
    coarse.faces.resize(static_cast<std::size_t>(nc));
    Index vmax = -1;
    for (Index f = 0; f < nc; ++f) {
      for (int i = 0; i < 3; ++i) {
        const Index v = fine.faces[static_cast<std::size_t>(4 * f + 1 + i)][0];
        coarse.faces[f][i] = v;
        vmax = std::max(vmax, v);
      }
      const auto& c = coarse.faces[f];
      if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2])
        return fail(at + ": coarse face " + std::to_string(f) + " would repeat a vertex");
    }
    if (vmax < 0 || vmax >= fine.num_vertices()) return fail(at + ": coarse vertex index out of range");
    coarse.positions.assign(fine.positions.begin(), fine.positions.begin() + (vmax + 1));
    TriMesh sub;
    try {
      const Connectivity conn(coarse);
      sub = subdivide(coarse, conn, SubdivisionRule::kMidpoint);
    } catch (const TopologyError& e) {
      return fail(at + ": the rebuilt coarse level is not a manifold (" + std::string(e.what()) + ")");
    }
    if (sub.faces != fine.faces || sub.num_vertices() != fine.num_vertices())
      return fail(at + ": the faces are not the 1-to-4 subdivision of a coarser level in surftex's numbering");
    out[k - 1] = std::move(coarse);
  }
  return out;
}

bool detect_subdivision_rule(const TriMesh& coarse, const TriMesh& fine, SubdivisionRule* rule) {
  Vec3 lo, hi;
  bounding_box(fine, lo, hi);
  const double tol = 1e-5 * std::max(distance(lo, hi), 1e-30);
  const Connectivity conn(coarse);
  for (SubdivisionRule r : {SubdivisionRule::kButterfly, SubdivisionRule::kMidpoint}) {
    const TriMesh s = subdivide(coarse, conn, r);
    if (s.num_vertices() != fine.num_vertices()) continue;
    bool ok = true;
    for (Index v = 0; v < s.num_vertices() && ok; ++v) ok = distance(s.positions[v], fine.positions[v]) <= tol;
    if (ok) {
      *rule = r;
      return true;
    }
  }
  return false;
}

ResultTexture result_from_mesh(const TriMesh& finest, const FaceSignal& colours, int levels) {
  if (levels < 1) throw InvalidArgument("levels must be at least 1 (got " + std::to_string(levels) + ")");
  if (colours.size() != static_cast<std::size_t>(finest.num_faces()))
    throw InvalidArgument("the result has " + std::to_string(colours.size()) + " colours for " +
                          std::to_string(finest.num_faces()) + " faces");
  ResultTexture r;
  r.source = "mesh";
  r.signals = {colours};
  std::string why;
  std::vector<TriMesh> lv = levels > 1 ? rebuild_levels(finest, levels, &why) : std::vector<TriMesh>{};
  SubdivisionRule rule = SubdivisionRule::kButterfly;
  if (!lv.empty() && !detect_subdivision_rule(lv[levels - 2], finest, &rule)) {
    // Neither rule: a surface result whose levels were displaced onto the input
    // (mesh/displace.h). The rebuilt levels carry the positions themselves.
    r.hierarchy = FaceHierarchy::from_levels(std::move(lv));
    r.multilevel = true;
    return r;
  }
  if (!lv.empty()) {
    r.hierarchy = FaceHierarchy::from_base(std::move(lv[0]), levels, rule);
    if (r.hierarchy.finest().mesh.faces != finest.faces)  // cannot happen after rebuild_levels
      throw InvalidArgument("the rebuilt hierarchy does not reproduce the result's faces");
    r.multilevel = true;
  } else {
    r.hierarchy = FaceHierarchy::from_base(finest, 1, SubdivisionRule::kButterfly);
    r.note = levels > 1 ? "finest level only: " + why : "finest level only: one level asked";
  }
  return r;
}

std::vector<std::uint8_t> faces_on_square(const HierarchyLevel& level, double m) {
  std::vector<std::uint8_t> on(static_cast<std::size_t>(level.num_faces()));
  for (Index f = 0; f < level.num_faces(); ++f) {
    const Vec3& c = level.centroid[f];
    on[f] = c.x >= 0.0 && c.x <= m && c.y >= 0.0 && c.y <= m;
  }
  return on;
}

ResultTexture result_from_image(const Image& img, int levels) {
  if (levels < 1) throw InvalidArgument("levels must be at least 1 (got " + std::to_string(levels) + ")");
  if (img.empty()) throw InvalidArgument("the result image is empty");
  const int unit = 1 << (levels - 1);
  const int side = std::min(img.width, img.height) / unit * unit;
  if (side < kMinBaseRows * unit)
    throw InvalidArgument("the result image (" + std::to_string(img.width) + " x " + std::to_string(img.height) +
                          ") is too small for " + std::to_string(levels) + " levels: it needs at least " +
                          std::to_string(kMinBaseRows * unit) + " px; use fewer --levels");
  Image sq(side, side);
  const int x0 = (img.width - side) / 2, y0 = (img.height - side) / 2;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) sq.at(x, y) = img.at(x0 + x, y0 + y);
  ResultTexture r;
  r.source = "image";
  // The sample's grid (exemplar.cpp): wider than the image by one base triangle on each side.
  const double side0 = 2.0 * unit / std::sqrt(3.0);
  r.hierarchy = FaceHierarchy::planar_grid(side / unit, -side0, 0.0, side + side0, side, levels);
  r.signals.push_back(sample_image_onto_level(sq, r.hierarchy.finest()));
  r.signals.push_back(sample_image_onto_level(rotate90(sq), r.hierarchy.finest()));
  for (int k = 0; k < levels; ++k) r.on_image.push_back(faces_on_square(r.hierarchy.level(k), side));
  r.multilevel = true;
  r.image = std::move(sq);
  return r;
}

ResultTexture load_result(const std::string& path, int levels, const InputLimits& limits) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (e == ".png" || e == ".jpg" || e == ".jpeg") return result_from_image(load_image(path, limits), levels);
  if (e != ".ply")
    throw FormatError("result '" + path + "': unknown type; give a PLY with face colours or a planar PNG");
  MeshData d = read_mesh_file(path, limits);
  if (d.face_colours.size() != static_cast<std::size_t>(d.mesh.num_faces()))
    throw FormatError("result '" + path + "' has no face colours; give a PLY written by surftex synth");
  // Metrics are unit-free: a result in absurd units is evaluated scaled by a power of two.
  scale_by_power_of_two(d.mesh, -unit_exponent(d.mesh));
  const FaceSignal colours = face_signal_from_8bit(d.face_colours);
  try {
    return result_from_mesh(d.mesh, colours, levels);
  } catch (const TopologyError& e) {
    throw TopologyError("result '" + path + "': " + e.what());
  }
}

}  // namespace surftex
