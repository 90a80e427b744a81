// Small helpers shared by the tests.
#pragma once

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <tuple>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <numbers>

#include "surftex/mesh/trimesh.h"
#include "surftex/mesh/uv.h"

namespace surftex::test {

inline std::string data_file(const std::string& rel) { return std::string(SURFTEX_REPO_DATA) + "/" + rel; }

/// A fresh empty directory under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("surftex-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// The whole content of a file ("" when it cannot be read).
inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A closed unit cube [0,1]^3, each side an n x n grid of squares cut into two triangles,
// counter-clockwise seen from outside.
inline TriMesh grid_cube(int n) {
  TriMesh m;
  std::map<std::tuple<long, long, long>, Index> index;
  auto vertex = [&](const Vec3& p) {
    const auto key = std::make_tuple(std::lround(p.x * n), std::lround(p.y * n), std::lround(p.z * n));
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    m.positions.push_back(p);
    return index[key] = m.num_vertices() - 1;
  };
  // Each side: origin o, in-plane axes u, v with u x v pointing outward.
  const Vec3 sides[6][3] = {{{0, 0, 0}, {0, 1, 0}, {1, 0, 0}}, {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}},
                            {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}}, {{0, 1, 0}, {0, 0, 1}, {1, 0, 0}},
                            {{0, 0, 0}, {0, 0, 1}, {0, 1, 0}}, {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  for (const auto& s : sides)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        auto at = [&](int a, int b) { return vertex(s[0] + s[1] * (double(a) / n) + s[2] * (double(b) / n)); };
        const Index p00 = at(i, j), p10 = at(i + 1, j), p01 = at(i, j + 1), p11 = at(i + 1, j + 1);
        m.faces.push_back({p00, p10, p11});
        m.faces.push_back({p00, p11, p01});
      }
  return m;
}

inline TriMesh octahedron() {
  TriMesh m;
  m.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  m.faces = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return m;
}

inline TriMesh icosahedron() {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  TriMesh m;
  m.positions = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                 {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  m.faces = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
             {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  return m;
}

/// A UV sphere (unit radius): `rings` latitude bands, `segs` longitude segments, one vertex per
/// pole, the seam along the meridian of longitude 0 (x > 0, z = 0): its vertices are shared in
/// 3-D but get u = u0 on one side and u = u0 + du on the other. v runs v0 (south) .. v0 + dv.
struct UvSphere {
  TriMesh mesh;
  CornerUVs uvs;
};
inline UvSphere uv_sphere(int rings, int segs, float u0, float du, float v0, float dv) {
  UvSphere s;
  auto vid = [&](int i, int j) -> Index {  // ring i in 1..rings-1, segment j in 0..segs-1
    return 1 + (i - 1) * segs + (j % segs);
  };
  s.mesh.positions.push_back({0, -1, 0});
  for (int i = 1; i < rings; ++i) {
    const double lat = -std::numbers::pi / 2 + std::numbers::pi * i / rings;
    for (int j = 0; j < segs; ++j) {
      const double lon = 2 * std::numbers::pi * j / segs;
      s.mesh.positions.push_back({std::cos(lat) * std::cos(lon), std::sin(lat), -std::cos(lat) * std::sin(lon)});
    }
  }
  s.mesh.positions.push_back({0, 1, 0});
  const Index north = s.mesh.num_vertices() - 1;
  auto uv = [&](int i, int j) -> UV { return {u0 + du * j / segs, v0 + dv * i / rings}; };
  for (int j = 0; j < segs; ++j) {
    for (int i = 0; i < rings; ++i) {
      const Index a = i == 0 ? 0 : vid(i, j), b = i == 0 ? 0 : vid(i, j + 1);
      const Index c = i + 1 == rings ? north : vid(i + 1, j), d = i + 1 == rings ? north : vid(i + 1, j + 1);
      if (i > 0) {  // a b d (counter-clockwise from outside: longitude grows towards -z)
        s.mesh.faces.push_back({a, b, d});
        s.uvs.push_back({uv(i, j), uv(i, j + 1), uv(i + 1, j + 1)});
      }
      if (i + 1 < rings) {
        s.mesh.faces.push_back({a, d, c});
        s.uvs.push_back({uv(i, j), uv(i + 1, j + 1), uv(i + 1, j)});
      }
    }
  }
  return s;
}

/// Writes the UV sphere as an OBJ (dyadic UVs: u = j / 32, v = i / 16, exact in float and in
/// 1 - v) through std::ofstream: the test's own writer, independent of the library's.
inline std::string write_uv_sphere_obj(const std::string& path, const UvSphere& s) {
  std::ofstream out(path);
  out.precision(17);
  for (const Vec3& p : s.mesh.positions) out << "v " << p.x << ' ' << p.y << ' ' << p.z << '\n';
  out.precision(9);
  for (const auto& f : s.uvs)
    for (const UV& uv : f) out << "vt " << uv[0] << ' ' << uv[1] << '\n';
  for (std::size_t f = 0; f < s.mesh.faces.size(); ++f) {
    out << 'f';
    for (int i = 0; i < 3; ++i) out << ' ' << s.mesh.faces[f][i] + 1 << '/' << 3 * f + i + 1;
    out << '\n';
  }
  return path;
}

/// An open cylinder about the y axis, radius 1, height `height`: `around` x rows of
/// near-equilateral triangles (odd rows offset by half a step), counter-clockwise seen from
/// outside. Used by the direction tests and bench/bench_direction.cpp.
inline TriMesh cylinder(int around, double height) {
  const double step = 2 * std::numbers::pi / around;
  const int rows = static_cast<int>(std::lround(height / (step * std::sqrt(3.0) / 2)));
  TriMesh m;
  for (int j = 0; j <= rows; ++j)
    for (int i = 0; i < around; ++i) {
      const double t = (i + 0.5 * (j & 1)) * step;
      m.positions.push_back({std::cos(t), j * height / rows, std::sin(t)});
    }
  auto v = [&](int i, int j) { return static_cast<Index>(j * around + (i % around + around) % around); };
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < around; ++i) {
      const int d = j & 1;
      m.faces.push_back({v(i, j), v(i + d, j + 1), v(i + 1, j)});
      m.faces.push_back({v(i + 1, j), v(i + d, j + 1), v(i + 1 + d, j + 1)});
    }
  for (auto& f : m.faces) {
    const Vec3 c = (m.positions[f[0]] + m.positions[f[1]] + m.positions[f[2]]) / 3.0;
    const Vec3 n = cross(m.positions[f[1]] - m.positions[f[0]], m.positions[f[2]] - m.positions[f[0]]);
    if (dot(n, Vec3{c.x, 0, c.z}) < 0) std::swap(f[1], f[2]);
  }
  return m;
}

}  // namespace surftex::test
