// PLY and OFF readers: CGAL's polygon-soup readers (Simple_cartesian<double>, no filtered
// predicates) with the pre-checks that fuzzing showed they need. Compiled together with
// remesh.cpp as the library's one CGAL translation unit (UNITY_BUILD of surftex_cgal), so that
// CGAL's headers are parsed once per build.
#include <CGAL/IO/OFF.h>
#include <CGAL/IO/PLY.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <new>
#include <sstream>

#include "surftex/mesh/io_detail.h"

namespace surftex::io_detail {

namespace {

using CgalPoint = CGAL::Simple_cartesian<double>::Point_3;

/// Fan-triangulates polygon soups (PLY, OFF), checking indices and copying face colours.
template <class Polygons>
void add_polygons(const std::string& path, const Polygons& polygons, const std::vector<CGAL::IO::Color>& colours,
                  Soup& soup) {
  const std::size_t nv = soup.positions.size();
  const bool coloured = !colours.empty() && colours.size() == polygons.size();
  for (std::size_t f = 0; f < polygons.size(); ++f) {
    const auto& poly = polygons[f];
    for (std::size_t k = 0; k < poly.size(); ++k)
      if (static_cast<std::size_t>(poly[k]) >= nv)
        fail(path, "face " + std::to_string(f) + " refers to vertex " + std::to_string(poly[k]) + " but there are only " +
                       std::to_string(nv) + " vertices (indices out of range)",
             "the file is corrupt: re-export it");
    if (poly.size() < 3) {
      ++soup.skipped;
      continue;
    }
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
      soup.triangles.push_back({static_cast<Index>(poly[0]), static_cast<Index>(poly[k]), static_cast<Index>(poly[k + 1])});
      if (coloured) soup.colours.push_back({colours[f].red(), colours[f].green(), colours[f].blue()});
    }
  }
}

void add_points(const std::string& path, const std::vector<CgalPoint>& points, Soup& soup) {
  checked_index(path, points.size(), "vertices");
  soup.positions.reserve(points.size());
  for (const auto& p : points) soup.positions.emplace_back(p.x(), p.y(), p.z());
}

}  // namespace

// ---- PLY (CGAL) ------------------------------------------------------------------------------

/// Checks the header lines before CGAL parses them: CGAL's PLY_reader::init dereferences the
/// last element for a "property" line that comes before any "element" (a SIGSEGV found by
/// fuzzing), skips properties of unknown types (misreading all the data after them), and
/// resizes each list to its count before reading its items (so a 32-bit count could allocate
/// gigabytes).
void check_ply_header(const std::string& path, const std::string& head, std::uintmax_t file_size,
                      const InputLimits& limits) {
  static const char* scalar_types[] = {"char",   "int8",  "uchar", "uint8",  "short",   "int16",  "ushort", "uint16",
                                       "int",    "int32", "uint",  "uint32", "float",   "float32", "double", "float64"};
  static const char* count_types[] = {"char", "int8", "uchar", "uint8", "short", "int16", "ushort", "uint16"};
  auto is_one_of = [](const std::string& t, const auto& list) {
    return std::any_of(std::begin(list), std::end(list), [&](const char* x) { return t == x; });
  };
  auto type_bytes = [](const std::string& t) -> std::uintmax_t {
    if (t == "char" || t == "int8" || t == "uchar" || t == "uint8") return 1;
    if (t == "short" || t == "int16" || t == "ushort" || t == "uint16") return 2;
    if (t == "double" || t == "float64") return 8;
    return 4;
  };
  // Every element's items must fit the file: at least its properties' bytes (binary) or two
  // characters per property (ascii: a digit and a separator), and at least one byte per item, so
  // that a header cannot make CGAL loop over 2^64 empty items or reserve for them.
  struct Element {
    std::string name;
    std::uintmax_t count = 0, min_bytes = 0;
    std::vector<std::pair<std::string, std::string>> properties;  // name, type ("list" for lists)
  };
  // CGAL's PLY_element::assign casts a property to the type it expects and dereferences the
  // result unchecked (its assertion is compiled out): x, y, z read as double must be float or
  // double, and colours, once CGAL has decided an element has them (red|r, green|g, blue|b all
  // uchar), are read as uchar by the names it chose. Otherwise a SIGSEGV (found by fuzzing).
  auto check_types = [&](const Element& e) {
    auto type_of = [&](const std::string& name) -> const std::string* {
      for (const auto& [n, t] : e.properties)
        if (n == name) return &t;  // the first of that name, as CGAL looks it up
      return nullptr;
    };
    auto is_uchar = [&](const std::string& name) {
      const std::string* t = type_of(name);
      return t && (*t == "uchar" || *t == "uint8");
    };
    const bool vertex = e.name == "vertex" || e.name == "vertices";
    if (vertex)
      for (const char* axis : {"x", "y", "z"})
        if (const std::string* t = type_of(axis); t && *t != "float" && *t != "float32" && *t != "double" && *t != "float64")
          fail(path, "PLY vertex property '" + std::string(axis) + "' has type '" + one_line(t->substr(0, 20)) +
                         "'; coordinates must be float or double",
               "re-save the PLY with float coordinates");
    if (!vertex && e.name != "face") return;
    if (!((is_uchar("red") || is_uchar("r")) && (is_uchar("green") || is_uchar("g")) && (is_uchar("blue") || is_uchar("b"))))
      return;
    const bool long_names = is_uchar("red");
    static const char* const long_tags[] = {"red", "green", "blue"};
    static const char* const short_tags[] = {"r", "g", "b"};
    for (const char* tag : long_names ? long_tags : short_tags)
      if (type_of(tag) && !is_uchar(tag))
        fail(path, "PLY " + e.name + " colour property '" + tag + "' is not uchar while the others are",
             "re-save the PLY with uchar red, green and blue");
  };
  std::vector<Element> elements;
  bool binary = false;
  auto check_sizes = [&] {
    std::uintmax_t vertices = 0, faces = 0;
    long double need = 0;
    for (const Element& e : elements) {
      need += static_cast<long double>(e.count) * std::max<std::uintmax_t>(e.min_bytes, 1);
      if (e.name == "vertex") vertices = e.count;
      if (e.name == "face") faces = e.count;
    }
    check_counts(path, vertices, faces, limits, "PLY header");
    if (need > static_cast<long double>(file_size))
      fail(path,
           "PLY header announces more items (" + std::to_string(vertices) + " vertices, " + std::to_string(faces) +
               " faces) than its " + std::to_string(file_size) + " bytes can hold (truncated, or a corrupt header)",
           "re-export the file");
  };
  std::istringstream lines(head);
  std::string line;
  int number = 0;
  bool in_element = false;
  while (std::getline(lines, line) && !lines.eof()) {  // a last line without '\n' may be cut
    ++number;
    std::istringstream tok(line);
    std::string keyword;
    tok >> keyword;
    const std::string where = "PLY header line " + std::to_string(number);
    if (number == 1) continue;  // "ply", checked by the caller
    if (number == 2) {
      std::string format, version;
      tok >> format >> version;
      if (keyword != "format" || (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian") ||
          version.empty())
        fail(path, where + " is not 'format ascii|binary_little_endian|binary_big_endian 1.0'", "check the file");
      binary = format != "ascii";
      continue;
    }
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      for (const Element& e : elements) check_types(e);
      check_sizes();
      return;
    }
    if (keyword == "element") {
      std::string name, count;
      tok >> name >> count;
      if (name.empty() || count.empty() || !std::all_of(count.begin(), count.end(), [](char c) { return c >= '0' && c <= '9'; }))
        fail(path, where + ": 'element' needs a name and a non-negative count", "check the file");
      if (count.size() > 18)
        fail(path, where + ": element '" + one_line(name.substr(0, 40)) + "' claims " + one_line(count.substr(0, 40)) +
                       " items (corrupt header)",
             "re-export the file");
      elements.push_back({name, std::stoull(count), 0, {}});
      in_element = true;
    } else if (keyword == "property") {
      if (!in_element) fail(path, where + ": 'property' before any 'element'", "check the file");
      std::string type, a, b;
      tok >> type >> a >> b;
      if (type == "list") {
        if (!is_one_of(a, count_types))
          fail(path, where + ": list count type '" + a + "' (only 8- and 16-bit counts are read)",
               "re-save the PLY with 'property list uchar int vertex_indices'");
        if (!is_one_of(b, scalar_types)) fail(path, where + ": unknown list item type '" + b + "'", "check the file");
        elements.back().min_bytes += binary ? type_bytes(a) : 2;
        std::string list_name;
        tok >> list_name;
        elements.back().properties.emplace_back(list_name, "list");
      } else if (!is_one_of(type, scalar_types) || a.empty()) {
        fail(path, where + ": unknown property type '" + type + "'", "check the file");
      } else {
        elements.back().min_bytes += binary ? type_bytes(type) : 2;
        elements.back().properties.emplace_back(a, type);
      }
    } else {
      fail(path, where + ": unknown keyword '" + one_line(keyword.substr(0, 40)) + "'", "check the file");
    }
  }
  fail(path, "no 'end_header' line in the first 64 KiB (header cut off, or not a PLY file)", "re-export the file");
}

namespace {

/// Per-vertex texture coordinates of a PLY, read with CGAL's PLY_reader (the reader behind
/// CGAL::IO::read_PLY, which keeps only x y z and colours): the first of the pairs s/t,
/// texture_u/texture_v, u/v that the vertex element has as float or double properties. Empty
/// when it has none.
std::vector<UV> read_ply_vertex_uvs(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  CGAL::IO::set_mode(in, CGAL::IO::BINARY);
  CGAL::IO::internal::PLY_reader reader(false);
  if (!reader.init(in)) return {};
  for (std::size_t e = 0; e < reader.number_of_elements(); ++e) {
    CGAL::IO::internal::PLY_element& element = reader.element(e);
    if (element.name() != "vertex" && element.name() != "vertices") return {};  // vertices come first
    static const std::pair<const char*, const char*> tags[] = {{"s", "t"}, {"texture_u", "texture_v"}, {"u", "v"}};
    const std::pair<const char*, const char*>* tag = nullptr;
    for (const auto& t : tags)
      if (element.has_property<double>(t.first) && element.has_property<double>(t.second)) {
        tag = &t;
        break;
      }
    if (!tag) return {};
    std::vector<UV> uv;
    uv.reserve(element.number_of_items());
    for (std::size_t j = 0; j < element.number_of_items(); ++j) {
      for (std::size_t k = 0; k < element.number_of_properties(); ++k) {
        element.property(k)->get(in);
        if (in.fail()) return {};
      }
      double u = 0, v = 0;
      element.assign(u, tag->first);
      element.assign(v, tag->second);
      uv.push_back({static_cast<float>(u), static_cast<float>(v)});
    }
    return uv;
  }
  return {};
}

}  // namespace

void read_ply(const std::string& path, std::uintmax_t file_size, const InputLimits& limits, Soup& soup) {
  const std::string head = read_bytes(path, 0, 1 << 16);
  if (head.rfind("ply", 0) != 0)
    fail(path, "does not start with 'ply' (not a PLY file, or garbage)", "check the file or its extension");
  check_ply_header(path, head, file_size, limits);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("mesh file '" + path + "': cannot be opened for reading; check its permissions");
  CGAL::IO::set_mode(in, CGAL::IO::BINARY);
  std::vector<CgalPoint> points;
  std::vector<std::vector<std::size_t>> polygons;
  std::vector<CGAL::IO::Color> face_colours, vertex_colours;
  bool ok = false;
  try {
    ok = CGAL::IO::read_PLY(in, points, polygons, face_colours, vertex_colours, false);
  } catch (const std::bad_alloc&) {
    fail(path, "PLY data asks for more memory than available (corrupt counts)", "re-export the file");
  } catch (const std::exception& e) {
    fail(path, "PLY reader failed: " + one_line(e.what()), "re-export the file");
  }
  if (!ok)
    fail(path,
         "PLY data is truncated or malformed (stopped after " + std::to_string(points.size()) + " vertices and " +
             std::to_string(polygons.size()) + " faces; needs 'vertex' x y z and a 'face' vertex_indices list of int/uint)",
         "re-export the file");
  add_points(path, points, soup);
  add_polygons(path, polygons, face_colours, soup);
  // Vertex UVs become corner UVs, as OBJ vt and glTF TEXCOORD_0 do (read_mesh_file keeps them).
  const std::vector<UV> uv = read_ply_vertex_uvs(path);
  if (!uv.empty() && uv.size() == soup.positions.size()) {
    soup.corner_uvs.reserve(soup.triangles.size());
    for (const auto& t : soup.triangles) soup.corner_uvs.push_back({uv[t[0]], uv[t[1]], uv[t[2]]});
  }
}

namespace {

// ---- OFF (CGAL) ------------------------------------------------------------------------------

// CGAL's OFF reader resizes each polygon to the count it reads from the file: this polygon type
// refuses counts that the file cannot hold, instead of allocating them.
thread_local std::size_t t_max_polygon = 0;
struct PolygonTooLarge {
  std::size_t n;
};
struct BoundedPolygon {
  using value_type = std::size_t;
  std::vector<std::size_t> v;
  void resize(std::size_t n) {
    if (n > t_max_polygon) throw PolygonTooLarge{n};
    v.resize(n);
  }
  std::size_t size() const { return v.size(); }
  std::size_t& operator[](std::size_t i) { return v[i]; }
  const std::size_t& operator[](std::size_t i) const { return v[i]; }
  auto begin() const { return v.begin(); }
  auto end() const { return v.end(); }
};

}  // namespace

void read_off(const std::string& path, std::uintmax_t file_size, const InputLimits& limits, Soup& soup) {
  {
    std::ifstream hin(path, std::ios::binary);
    if (!hin) throw IoError("mesh file '" + path + "': cannot be opened for reading; check its permissions");
    CGAL::File_scanner_OFF scanner(hin, false);
    if (hin.fail()) fail(path, "no valid OFF header (\"OFF\", then vertex, face and edge counts)", "check the file");
    check_counts(path, scanner.size_of_vertices(), scanner.size_of_facets(), limits, "OFF header");
    // Each vertex takes at least 6 bytes ("0 0 0\n"), each face at least 8 ("3 0 1 2\n").
    const double need = 6.0 * static_cast<double>(scanner.size_of_vertices()) +
                        8.0 * static_cast<double>(scanner.size_of_facets());
    if (need > static_cast<double>(file_size))
      fail(path,
           "header announces " + std::to_string(scanner.size_of_vertices()) + " vertices and " +
               std::to_string(scanner.size_of_facets()) + " faces, more than its " + std::to_string(file_size) +
               " bytes can hold (truncated, or a wrong header)",
           "re-export the file");
  }
  // CGAL's ascii vertex scanner takes whatever numbers follow x y z (and the normals and texture
  // coordinates of NOFF / STOFF) as the vertex colour and reads three of them unchecked: a short,
  // odd or missing COFF vertex line read past its buffer (heap-buffer-overflow, found by
  // fuzzing). surftex uses none of these per-vertex extras, and x y z come first in every layout,
  // so an ascii header's ST, C and N prefixes are dropped before CGAL sees it: it reads the
  // coordinates and ignores the rest of each line. Homogeneous (4OFF) and n-dimensional (nOFF)
  // files are refused.
  std::string text = read_bytes(path, 0, static_cast<std::size_t>(file_size));
  {
    const std::size_t k0 = text.find_first_not_of(" \t\r\n");
    // The keyword as CGAL reads it: the prefix letters, then "OFF" (whatever follows).
    const std::size_t off = k0 == std::string::npos ? k0 : text.find("OFF", k0);
    const std::string prefix = off == std::string::npos || off - k0 > 8 ? "-" : text.substr(k0, off - k0);
    const std::size_t line_end = off == std::string::npos ? off : text.find('\n', off);
    const bool binary = off != std::string::npos &&
                        text.substr(off, line_end == std::string::npos ? std::string::npos : line_end - off).find("BINARY") !=
                            std::string::npos;
    if (prefix.find_first_not_of("STCN4n") == std::string::npos) {
      if (prefix.find_first_of("4n") != std::string::npos)
        fail(path, "homogeneous or n-dimensional OFF ('" + one_line(prefix) + "OFF') is not read",
             "save the mesh as plain OFF, PLY or OBJ");
      if (!binary) text.replace(k0, prefix.size(), "");
    }
  }
  std::istringstream in(text);
  std::vector<CgalPoint> points;
  std::vector<BoundedPolygon> polygons;
  t_max_polygon = static_cast<std::size_t>(file_size / 2);
  bool ok = false;
  try {
    ok = CGAL::IO::read_OFF(in, points, polygons, CGAL::parameters::verbose(false));
  } catch (const PolygonTooLarge& e) {
    fail(path, "a face claims " + std::to_string(e.n) + " vertices, more than the file can hold", "the file is corrupt");
  } catch (const std::bad_alloc&) {
    fail(path, "OFF data asks for more memory than available (corrupt counts)", "re-export the file");
  } catch (const std::exception& e) {
    fail(path, "OFF reader failed: " + one_line(e.what()), "re-export the file");
  }
  if (!ok)
    fail(path,
         "OFF data is truncated or malformed (fewer vertices or faces than the header says, a bad number, "
         "or an index out of range)",
         "re-export the file");
  add_points(path, points, soup);
  add_polygons(path, polygons, {}, soup);
}

}  // namespace surftex::io_detail
