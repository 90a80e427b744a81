// --direction FILE.ply: per-vertex vectors, read with CGAL's PLY reader into a Point_set_3
// (CGAL::IO::read_PLY: the "vertex" element's x, y, z are the points, every other property
// becomes a property map of its own name and type; other elements, faces included, are read
// and skipped). Part of the library's one CGAL unity translation unit (surftex_cgal), so its
// names stay in their own namespace.
#include <CGAL/Point_set_3.h>
#include <CGAL/Point_set_3/IO/PLY.h>
#include <CGAL/Simple_cartesian.h>

#include <filesystem>
#include <fstream>
#include <new>
#include <cmath>
#include <optional>
#include <sstream>

#include "surftex/core/error.h"
#include "surftex/mesh/io_detail.h"
#include "surftex/synth/direction_field.h"

namespace surftex {

namespace direction_ply {
using Kernel = CGAL::Simple_cartesian<double>;
using PointSet = CGAL::Point_set_3<Kernel::Point_3>;

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw FormatError("--direction " + path + ": " + what +
                    "; give a PLY whose vertices carry float or double properties vx, vy, vz (one per input vertex)");
}

// The type ("float", "double", ...) of vertex property `name` in the header, or none. The
// header has passed io_detail::check_ply_header, so its lines are well formed.
std::optional<std::string> vertex_property_type(const std::string& head, const std::string& name) {
  std::istringstream in(head);
  std::string line;
  bool vertex = false;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string w, a, b;
    ls >> w;
    if (w == "end_header") break;
    if (w == "element") {
      ls >> a;
      vertex = a == "vertex" || a == "vertices";
    } else if (w == "property" && vertex) {
      ls >> a;
      if (a == "list") continue;
      ls >> b;
      if (b == name) return a;
    }
  }
  return std::nullopt;
}

bool is_float(const std::string& t) { return t == "float" || t == "float32"; }
bool is_double(const std::string& t) { return t == "double" || t == "float64"; }
}  // namespace direction_ply

std::vector<DirectionVector> read_ply_vertex_vectors(const std::string& path, std::int64_t* vertex_count) {
  namespace dp = direction_ply;
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw IoError("--direction " + path + ": cannot be read (" + ec.message() + ")");
  const std::string head = io_detail::read_bytes(path, 0, 1 << 16);
  if (head.rfind("ply", 0) != 0) dp::fail(path, "does not start with 'ply' (not a PLY file)");
  io_detail::check_ply_header(path, head, size, InputLimits{});
  // CGAL's reader assigns a property to the type it expects unchecked (io_soup.cpp): x, y, z
  // must share one of float and double, and so must vx, vy, vz.
  std::string coord, vec;
  for (const char* c : {"x", "y", "z", "vx", "vy", "vz"}) {
    const auto t = dp::vertex_property_type(head, c);
    if (!t) dp::fail(path, std::string("the vertices have no property '") + c + "'");
    if (!dp::is_float(*t) && !dp::is_double(*t)) dp::fail(path, std::string("vertex property '") + c + "' is not float or double");
    std::string& same = c[0] == 'v' ? vec : coord;
    const std::string kind = dp::is_float(*t) ? "float" : "double";
    if (same.empty()) same = kind;
    else if (same != kind) dp::fail(path, std::string("vertex property '") + c + "' is " + kind + ", its siblings " + same);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("--direction " + path + ": cannot be opened for reading; check its permissions");
  dp::PointSet ps;
  bool ok = false;
  try {
    ok = CGAL::IO::read_PLY(in, ps);
  } catch (const std::bad_alloc&) {
    dp::fail(path, "the PLY asks for more memory than available (corrupt counts)");
  } catch (const std::exception& e) {
    dp::fail(path, "the PLY reader failed: " + io_detail::one_line(e.what()));
  }
  if (!ok) dp::fail(path, "truncated or malformed PLY data (" + std::to_string(ps.size()) + " vertices read)");
  std::vector<DirectionVector> out;
  auto collect = [&](auto tag) {
    using T = decltype(tag);
    auto [mx, okx] = ps.template property_map<T>("vx");
    auto [my, oky] = ps.template property_map<T>("vy");
    auto [mz, okz] = ps.template property_map<T>("vz");
    if (!okx || !oky || !okz) dp::fail(path, "the reader found no vx, vy, vz");
    for (auto it = ps.begin(); it != ps.end(); ++it) {
      const auto& p = ps.point(*it);
      const Vec3 v{static_cast<double>(get(mx, *it)), static_cast<double>(get(my, *it)), static_cast<double>(get(mz, *it))};
      if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z) || !std::isfinite(p.x()) ||
          !std::isfinite(p.y()) || !std::isfinite(p.z()))
        dp::fail(path, "vertex " + std::to_string(static_cast<std::size_t>(*it)) + " holds a number that is not finite");
      if (norm(v) > 0) out.push_back({Vec3{p.x(), p.y(), p.z()}, v});
    }
  };
  if (vec == "float") collect(float{});
  else collect(double{});
  if (vertex_count) *vertex_count = static_cast<std::int64_t>(ps.size());
  return out;
}

}  // namespace surftex
