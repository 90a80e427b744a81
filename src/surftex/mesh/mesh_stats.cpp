#include "surftex/mesh/mesh_stats.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_set>

#include <nlohmann/json.hpp>

#include "surftex/core/error.h"

namespace surftex {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Angle at corner a of triangle (a, b, c), degrees; 0 for a degenerate corner.
double corner_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = b - a, v = c - a;
  const double s = norm(cross(u, v)), d = dot(u, v);
  if (s == 0 && d == 0) return 0;
  return std::atan2(s, d) * 180.0 / kPi;
}

struct MeanVar {
  double sum = 0, sum2 = 0;
  std::int64_t n = 0;
  void add(double x) { sum += x; sum2 += x * x; ++n; }
  double mean() const { return n ? sum / static_cast<double>(n) : 0; }
  double cv() const {
    if (n == 0) return 0;
    const double m = mean();
    if (m <= 0) return 0;
    const double var = std::max(0.0, sum2 / static_cast<double>(n) - m * m);
    return std::sqrt(var) / m;
  }
};

nlohmann::ordered_json to_json(const MeshStats& s) {
  nlohmann::ordered_json j;
  auto maybe = [](auto v) { return v < 0 ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(v); };
  j["vertices"] = s.vertices;
  j["faces"] = s.faces;
  j["components"] = maybe(s.components);
  j["boundary_loops"] = maybe(s.boundary_loops);
  j["genus"] = s.manifold ? nlohmann::ordered_json(s.genus) : nlohmann::ordered_json(nullptr);
  j["manifold"] = s.manifold;
  nlohmann::ordered_json hist = nlohmann::ordered_json::object();
  for (const auto& [valence, count] : s.valence_histogram) hist[std::to_string(valence)] = count;
  j["valence_histogram"] = hist;
  j["interior_vertices"] = s.interior_vertices;
  j["valence6_fraction"] = s.valence6_fraction;
  j["odd_valence"] = s.odd_valence;
  j["coloring_conflicts"] = maybe(s.coloring_conflicts);
  j["min_angle_deg"] = s.min_angle_deg;
  j["max_angle_deg"] = s.max_angle_deg;
  j["edge_length_cv"] = s.edge_length_cv;
  j["area_cv"] = s.area_cv;
  j["mean_edge_length"] = s.mean_edge_length;
  j["total_area"] = s.total_area;
  j["seconds"] = s.seconds;
  return j;
}

nlohmann::ordered_json to_json(const SurfaceFit& f) {
  nlohmann::ordered_json j;
  j["faces"] = f.faces;
  j["min_angle_deg"] = f.min_angle_deg;
  j["flipped_faces"] = f.flipped_faces;
  j["fidelity"] = {{"mean_pct", f.fidelity.mean_pct},
                   {"max_pct", f.fidelity.max_pct},
                   {"input_to_result_max_pct", f.fidelity.input_to_result_max_pct},
                   {"result_to_input_max_pct", f.fidelity.result_to_input_max_pct}};
  j["seconds"] = f.seconds;
  return j;
}

}  // namespace

MeshStats compute_mesh_stats(const TriMesh& mesh) {
  MeshStats s;
  s.faces = mesh.num_faces();
  std::vector<char> used(mesh.num_vertices(), 0);
  for (const auto& f : mesh.faces)
    for (Index v : f)
      if (v >= 0 && v < mesh.num_vertices()) used[v] = 1;
  s.vertices = static_cast<Index>(std::count(used.begin(), used.end(), 1));

  // Angles and areas, face by face.
  MeanVar areas;
  double min_angle = 180, max_angle = 0;
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const auto& t = mesh.faces[f];
    bool valid = true;
    for (Index v : t) valid = valid && v >= 0 && v < mesh.num_vertices();
    if (!valid) continue;
    const Vec3& a = mesh.positions[t[0]];
    const Vec3& b = mesh.positions[t[1]];
    const Vec3& c = mesh.positions[t[2]];
    for (double angle : {corner_angle_deg(a, b, c), corner_angle_deg(b, c, a), corner_angle_deg(c, a, b)}) {
      min_angle = std::min(min_angle, angle);
      max_angle = std::max(max_angle, angle);
    }
    areas.add(face_area(mesh, f));
  }
  s.min_angle_deg = mesh.num_faces() ? min_angle : 0;
  s.max_angle_deg = max_angle;
  s.area_cv = areas.cv();
  s.total_area = areas.sum;

  Connectivity conn;
  try {
    conn = Connectivity(mesh);
    s.manifold = true;
  } catch (const TopologyError&) {
    s.manifold = false;
  }

  MeanVar lengths;
  if (s.manifold) {
    for (Index h = 0; h < conn.num_halfedges(); ++h) {
      const Index o = conn.opposite(h);
      if (o != kNone && o < h) continue;
      lengths.add(distance(mesh.positions[conn.source(h)], mesh.positions[conn.target(h)]));
    }
    const Topology topo = topology(mesh, conn);
    s.components = topo.components;
    s.boundary_loops = topo.boundary_loops;
    s.genus = topo.genus;
    for (Index v = 0; v < mesh.num_vertices(); ++v) {
      if (conn.vertex_halfedge(v) == kNone || conn.is_boundary_vertex(v)) continue;
      const int valence = conn.valence(v);
      ++s.valence_histogram[valence];
      ++s.interior_vertices;
      if (valence % 2 != 0) ++s.odd_valence;
    }
    if (s.interior_vertices > 0) {
      auto it = s.valence_histogram.find(6);
      const Index six = it == s.valence_histogram.end() ? 0 : it->second;
      s.valence6_fraction = static_cast<double>(six) / static_cast<double>(s.interior_vertices);
    }
  } else {
    // Undirected edges counted once each, whatever their number of faces.
    std::unordered_set<std::uint64_t> seen;
    for (const auto& t : mesh.faces)
      for (int i = 0; i < 3; ++i) {
        Index a = t[i], b = t[(i + 1) % 3];
        if (a < 0 || b < 0 || a >= mesh.num_vertices() || b >= mesh.num_vertices()) continue;
        if (a > b) std::swap(a, b);
        const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
        if (seen.insert(key).second) lengths.add(distance(mesh.positions[a], mesh.positions[b]));
      }
  }
  s.edge_length_cv = lengths.cv();
  s.mean_edge_length = lengths.mean();
  return s;
}

std::string mesh_stats_json(const MeshStats& stats, int indent) { return to_json(stats).dump(indent); }

std::string surface_fit_json(const SurfaceFit& fit, int indent) { return to_json(fit).dump(indent); }

std::string info_json(const MeshStats& input, const MeshStats* remeshed, int indent, const SurfaceFit* finest) {
  nlohmann::ordered_json j;
  j["input"] = to_json(input);
  if (remeshed) j["remeshed"] = to_json(*remeshed);
  if (finest) j["finest"] = to_json(*finest);
  return j.dump(indent);
}

std::string mesh_stats_text(const MeshStats& s, const std::string& title) {
  char buf[512];
  std::string out = title + ":\n";
  std::snprintf(buf, sizeof buf, "  vertices %d, faces %d, manifold %s\n", s.vertices, s.faces,
                s.manifold ? "yes" : "no");
  out += buf;
  if (s.manifold) {
    std::snprintf(buf, sizeof buf, "  components %d, boundary loops %d, genus %d\n", s.components,
                  s.boundary_loops, s.genus);
    out += buf;
    out += "  valence (interior):";
    for (const auto& [valence, count] : s.valence_histogram) {
      std::snprintf(buf, sizeof buf, " %d:%d", valence, count);
      out += buf;
    }
    std::snprintf(buf, sizeof buf, "\n  valence 6: %.1f %%, odd valence: %d, two-colouring conflicts: %d\n",
                  100.0 * s.valence6_fraction, s.odd_valence, s.coloring_conflicts);
    out += buf;
  }
  std::snprintf(buf, sizeof buf, "  angles %.1f..%.1f deg, edge length cv %.3f (mean %.4g), area cv %.3f\n",
                s.min_angle_deg, s.max_angle_deg, s.edge_length_cv, s.mean_edge_length, s.area_cv);
  out += buf;
  if (s.seconds > 0) {
    std::snprintf(buf, sizeof buf, "  %.3f s\n", s.seconds);
    out += buf;
  }
  return out;
}

std::string info_text(const MeshStats& input, const MeshStats* remeshed, const SurfaceFit* finest) {
  std::string out = mesh_stats_text(input, "input");
  if (remeshed) out += mesh_stats_text(*remeshed, "remeshed");
  if (finest) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "finest level:\n  faces %d, min angle %.1f deg, flipped faces %d\n"
                  "  distance to the input: mean %.3f %%, max %.3f %% of the diagonal\n",
                  finest->faces, finest->min_angle_deg, finest->flipped_faces, finest->fidelity.mean_pct,
                  finest->fidelity.max_pct);
    out += buf;
  }
  return out;
}

}  // namespace surftex
