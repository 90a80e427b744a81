// Texture maps: the bake (seams, smooth interpolation, overlaps, determinism), the atlas
// (no overlap, gutters, coverage, density, stretch on the data meshes), UVs kept exactly
// through reading and the OBJ / GLB writers (read back with assimp), and bad sizes.
#include <gtest/gtest.h>
#include <omp.h>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>

#include "surftex/bake/atlas.h"
#include "surftex/bake/bake.h"
#include "surftex/bake/closest_point.h"
#include "surftex/core/error.h"
#include "surftex/mesh/export.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/subdivide.h"
#include "test_util.h"

using namespace surftex;
namespace fs = std::filesystem;

namespace {

/// A fine sphere (icosahedron, 4 midpoint subdivisions, projected) with face colours
/// (0.5 + 0.5 x, 0.5 + 0.5 y, 0.5 + 0.5 z) at each centroid direction.
std::pair<TriMesh, FaceSignal> colour_sphere() {
  TriMesh m = test::icosahedron();
  for (int k = 0; k < 4; ++k) m = subdivide(m, Connectivity(m), SubdivisionRule::kMidpoint);
  for (Vec3& p : m.positions) p = normalized(p);
  FaceSignal s(m.faces.size());
  for (Index f = 0; f < m.num_faces(); ++f) {
    const Vec3 c = normalized(face_centroid(m, f));
    s[f] = {static_cast<float>(0.5 + 0.5 * c.x), static_cast<float>(0.5 + 0.5 * c.y), static_cast<float>(0.5 + 0.5 * c.z)};
  }
  return {m, s};
}

std::array<double, 3> expected_colour(const Vec3& p) {
  const Vec3 c = normalized(p);
  return {0.5 + 0.5 * c.x, 0.5 + 0.5 * c.y, 0.5 + 0.5 * c.z};
}

}  // namespace

TEST(Bake, SeamSidesShowTheSameSurfacePoints) {
  // The sphere occupies u in [0.25, 0.75]: at 256 texels the seam's two sides are the texel
  // boundaries x = 64 and x = 192. With no dilation, texel 63 is covered only because the
  // rasterisation is conservative; it must show the seam's colour, as must texel 192.
  const test::UvSphere s = test::uv_sphere(32, 64, 0.25f, 0.5f, 0.0f, 1.0f);
  const auto [surface, colours] = colour_sphere();
  BakeOptions o;
  o.size = 256;
  o.gutter_texels = 0;
  BakeReport r;
  const TextureImage t = bake_texture(s.mesh, s.uvs, surface, colours, o, &r);
  EXPECT_EQ(r.overlapping_texels, 0);
  EXPECT_EQ(r.degenerate_uv_faces, 0);
  EXPECT_LT(r.max_distance, 0.02);
  int checked = 0;
  for (int y = 40; y < 216; ++y) {
    const double v = 1.0 - (y + 0.5) / 256;
    const double lat = -std::numbers::pi / 2 + std::numbers::pi * v;
    const auto want = expected_colour({std::cos(lat), std::sin(lat), 0});  // the seam meridian
    const auto& left = t.texels[y * 256 + 63];
    const auto& right = t.texels[y * 256 + 192];
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(left[c], right[c], 3) << "row " << y;
      EXPECT_NEAR(left[c] / 255.0, want[c], 0.025) << "row " << y << " channel " << c;
    }
    ++checked;
  }
  EXPECT_EQ(checked, 176);
  // The footprint reaches exactly one texel past the strip: texels 62 and 193 are
  // background (no dilation: the mean colour, as far away at texel 0), 63 and 192 are not.
  for (int y = 40; y < 216; ++y) {
    EXPECT_EQ(t.texels[y * 256 + 62], t.texels[y * 256]) << y;
    EXPECT_EQ(t.texels[y * 256 + 193], t.texels[y * 256]) << y;
    EXPECT_NE(t.texels[y * 256 + 63], t.texels[y * 256]) << y;
  }
  EXPECT_LE(r.covered_texels, 256 * 130);
}

TEST(Bake, ColoursInterpolateAcrossFacesNotFlat) {
  // The user's mesh and the synthesis surface are the same unit square (two faces), so each
  // texel's colour is the barycentric blend of the area-weighted vertex colours.
  TriMesh sq;
  sq.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  sq.faces = {{0, 1, 2}, {0, 2, 3}};
  const CornerUVs uvs = {{UV{0, 0}, UV{1, 0}, UV{1, 1}}, {UV{0, 0}, UV{1, 1}, UV{0, 1}}};
  const FaceSignal col = {{1, 0, 0}, {0, 0, 1}};
  const std::vector<RGB> vc = vertex_colours_from_faces(sq, col);
  EXPECT_FLOAT_EQ(vc[0][0], 0.5f);  // shared by both faces of equal area
  EXPECT_FLOAT_EQ(vc[1][0], 1.0f);
  EXPECT_FLOAT_EQ(vc[3][2], 1.0f);
  BakeOptions o;
  o.size = 64;
  const TextureImage t = bake_texture(sq, uvs, sq, col, o);
  std::set<int> reds;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const double u = (x + 0.5) / 64, v = 1 - (y + 0.5) / 64;
      // Face 0 (u > v): b1 = u - v at vertex 1, b2 = v at vertex 2, b0 = 1 - u at vertex 0.
      double r = 0, b = 0;
      if (u > v) {
        r = (1 - u) * 0.5 + (u - v) * 1 + v * 0.5;
        b = (1 - u) * 0.5 + v * 0.5;
      } else if (u < v) {
        r = (1 - v) * 0.5 + u * 0.5;
        b = (1 - v) * 0.5 + u * 0.5 + (v - u) * 1;
      } else {
        continue;
      }
      EXPECT_NEAR(t.texels[y * 64 + x][0], r * 255, 1.01) << x << "," << y;
      EXPECT_NEAR(t.texels[y * 64 + x][2], b * 255, 1.01) << x << "," << y;
      reds.insert(t.texels[y * 64 + x][0]);
    }
  EXPECT_GT(reds.size(), 50u);  // flat face colours would give two values
}

TEST(Bake, OverlappingIslandsAreCountedAndOneWins) {
  TriMesh two;
  two.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  two.faces = {{0, 1, 2}, {3, 4, 5}};
  const std::array<UV, 3> same{UV{0.1f, 0.1f}, UV{0.9f, 0.1f}, UV{0.1f, 0.9f}};
  const CornerUVs uvs = {same, same};
  FaceSignal col = {{1, 1, 1}, {0, 0, 0}};
  BakeOptions o;
  o.size = 32;
  BakeReport r;
  const TextureImage t = bake_texture(two, uvs, two, col, o, &r);
  EXPECT_GT(r.overlapping_texels, 200);
  EXPECT_EQ(t.texels[20 * 32 + 8][0], 255);  // face 0 (z = 0, white) wins
}

TEST(Bake, SameBytesOnAnyThreadCount) {
  const test::UvSphere s = test::uv_sphere(16, 32, 0.0f, 1.0f, 0.0f, 1.0f);
  const auto [surface, colours] = colour_sphere();
  BakeOptions o;
  o.size = 128;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const std::string one = encode_png(bake_texture(s.mesh, s.uvs, surface, colours, o));
  omp_set_num_threads(3);
  const std::string three = encode_png(bake_texture(s.mesh, s.uvs, surface, colours, o));
  omp_set_num_threads(threads);
  EXPECT_EQ(one, three);
  EXPECT_EQ(one.substr(1, 3), "PNG");
}

TEST(Bake, FastPathGivesTheReferenceTexels) {
  // The tiled candidate search against one AABB query per texel (BakeOptions::reference):
  // a UV sphere baked from a differently tessellated sphere, and the bunny (its own atlas)
  // baked from a jittered, subdivided copy of itself, so that texels lie off the surface.
  // The closest point is the same; only exact ties (equally close faces: a point closest to
  // an edge or vertex, common outside a convex surface) and the last bits of the point may
  // differ, so a channel may round the other way: by at most 1, on at most 0.5 % of the
  // texels (measured: 104 of 65536 on the sphere, where most closest points are on edges;
  // none on the bunny).
  const auto compare = [](const TriMesh& mesh, const CornerUVs& uvs, const TriMesh& surface, const FaceSignal& colours,
                          int size, const char* what) {
    BakeOptions o;
    o.size = size;
    BakeReport fr, rr;
    const TextureImage fast = bake_texture(mesh, uvs, surface, colours, o, &fr);
    o.reference = true;
    const TextureImage ref = bake_texture(mesh, uvs, surface, colours, o, &rr);
    ASSERT_EQ(fast.texels.size(), ref.texels.size());
    std::size_t differing = 0;
    int worst = 0;
    for (std::size_t i = 0; i < ref.texels.size(); ++i) {
      int d = 0;
      for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(fast.texels[i][c]) - int(ref.texels[i][c])));
      differing += d > 0;
      worst = std::max(worst, d);
    }
    EXPECT_EQ(fr.covered_texels, rr.covered_texels) << what;
    EXPECT_EQ(fr.overlapping_texels, rr.overlapping_texels) << what;
    EXPECT_NEAR(fr.max_distance, rr.max_distance, 1e-12) << what;
    EXPECT_LE(worst, 1) << what;
    EXPECT_LE(differing, ref.texels.size() / 200) << what;
    std::printf("[ fast     ] %s: %zu of %zu texels differ (by <= %d)\n", what, differing, ref.texels.size(), worst);
  };
  {
    const test::UvSphere s = test::uv_sphere(16, 32, 0.0f, 1.0f, 0.0f, 1.0f);
    const auto [surface, colours] = colour_sphere();
    compare(s.mesh, s.uvs, surface, colours, 256, "uv sphere");
  }
  {
    const TriMesh bunny = load_mesh(test::data_file("meshes/bunny.obj"));
    AtlasOptions ao;
    ao.texture_size = 512;
    const CornerUVs uvs = make_atlas(bunny, ao);
    TriMesh fine = subdivide(bunny, Connectivity(bunny), SubdivisionRule::kMidpoint);
    fine = subdivide(fine, Connectivity(fine), SubdivisionRule::kMidpoint);
    Vec3 lo, hi;
    bounding_box(fine, lo, hi);
    const double h = 0.002 * distance(lo, hi);
    for (std::size_t v = 0; v < fine.positions.size(); ++v) {
      const unsigned k = static_cast<unsigned>(v) * 2654435761u;
      fine.positions[v] += Vec3{((k & 255) / 255.0 - 0.5) * h, (((k >> 8) & 255) / 255.0 - 0.5) * h,
                                (((k >> 16) & 255) / 255.0 - 0.5) * h};
    }
    FaceSignal colours(fine.faces.size());
    for (Index f = 0; f < fine.num_faces(); ++f) {
      const unsigned k = static_cast<unsigned>(f) * 2246822519u;
      colours[f] = {(k & 255) / 255.f, ((k >> 8) & 255) / 255.f, ((k >> 16) & 255) / 255.f};
    }
    compare(bunny, uvs, fine, colours, 512, "bunny");
  }
}

TEST(Bake, GutterDilationLeavesNoBackgroundNearCharts) {
  // Two triangles of different colours far apart: the 6 rings around the first take its
  // colour exactly; further out the background is the mean of all covered texels.
  TriMesh two;
  two.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 0, 0}, {6, 0, 0}, {5, 1, 0}};
  two.faces = {{0, 1, 2}, {3, 4, 5}};
  const CornerUVs uvs = {{UV{0.4f, 0.4f}, UV{0.6f, 0.4f}, UV{0.4f, 0.6f}},
                         {UV{0.05f, 0.85f}, UV{0.15f, 0.85f}, UV{0.05f, 0.95f}}};
  const FaceSignal col = {{0.2f, 0.6f, 1.0f}, {1.0f, 1.0f, 1.0f}};
  BakeOptions o;
  o.size = 64;
  o.gutter_texels = 6;
  const TextureImage t = bake_texture(two, uvs, two, col, o);
  // Row 32: the first triangle's left edge is at x = 25.6, so texel 25 is its conservative
  // edge and texel 25 - d is ring d.
  const std::array<std::uint8_t, 3> a{51, 153, 255};
  for (int d = 0; d <= 6; ++d) EXPECT_EQ(t.texels[32 * 64 + 25 - d], a) << "ring " << d;
  const auto& far = t.texels[32 * 64 + 13];
  EXPECT_NE(far, a);
  EXPECT_GT(far[0], a[0]);  // the mean: the white triangle pulls it up
}

TEST(Bake, BadSizesAreRefused) {
  EXPECT_THROW(check_texture_size(1000), InvalidArgument);
  EXPECT_THROW(check_texture_size(16384), InvalidArgument);
  EXPECT_THROW(check_texture_size(8), InvalidArgument);
  EXPECT_NO_THROW(check_texture_size(4096));
  EXPECT_EQ(default_texture_size(1000000), 1024);
  EXPECT_EQ(default_texture_size(100), 256);
  EXPECT_EQ(default_texture_size(int64_t{1} << 40), kMaxTextureSize);
  TriMesh tri = test::octahedron();
  EXPECT_THROW(bake_texture(tri, CornerUVs(2), tri, FaceSignal(8)), InvalidArgument);
}

TEST(Bake, HugeOrNonFiniteUvsAreSafe) {
  // UVs from an untrusted file: huge ones rasterise without overflowing the texel bounds (this
  // triangle spans the whole square), NaN is refused (the job then makes an atlas instead).
  TriMesh two;
  two.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  two.faces = {{0, 1, 2}, {3, 4, 5}};
  CornerUVs uvs = {{UV{0.1f, 0.1f}, UV{0.5f, 0.1f}, UV{0.1f, 0.5f}}, {UV{-1e30f, 1e30f}, UV{1e30f, 1e30f}, UV{0, -1e30f}}};
  const FaceSignal col = {{1, 0, 0}, {0, 1, 0}};
  BakeOptions o;
  o.size = 32;
  BakeReport r;
  bake_texture(two, uvs, two, col, o, &r);
  EXPECT_GT(r.covered_texels, 0);
  uvs[1][0][0] = std::nanf("");
  EXPECT_THROW(bake_texture(two, uvs, two, col, o), InvalidArgument);
}

// ---- atlas ------------------------------------------------------------------------------

namespace {

/// Chart id per texel of the conservative footprints at size n (-1: none, -2: two charts).
std::vector<int> footprint(const TriMesh& m, const CornerUVs& uvs, const std::vector<Index>& chart, int n, int grow) {
  std::vector<int> img(static_cast<std::size_t>(n) * n, -1);
  for (Index f = 0; f < m.num_faces(); ++f) {
    double lo_x = 1e9, hi_x = -1e9, lo_y = 1e9, hi_y = -1e9;
    Vec3 p[3];
    for (int i = 0; i < 3; ++i) {
      p[i] = {uvs[f][i][0] * n, (1 - uvs[f][i][1]) * n, 0};
      lo_x = std::min(lo_x, p[i].x), hi_x = std::max(hi_x, p[i].x);
      lo_y = std::min(lo_y, p[i].y), hi_y = std::max(hi_y, p[i].y);
    }
    const double reach = 0.70711 + grow;
    for (int y = std::max(0, int(lo_y - reach - 1)); y <= std::min(n - 1, int(hi_y + reach + 1)); ++y)
      for (int x = std::max(0, int(lo_x - reach - 1)); x <= std::min(n - 1, int(hi_x + reach + 1)); ++x) {
        const Vec3 c{x + 0.5, y + 0.5, 0};
        const auto b = closest_barycentric(c, p[0], p[1], p[2]);
        const Vec3 q = p[0] * b[0] + p[1] * b[1] + p[2] * b[2];
        if (distance(c, q) > reach) continue;
        int& o = img[static_cast<std::size_t>(y) * n + x];
        if (o == -1) o = chart[f];
        else if (o != chart[f]) o = -2;
      }
  }
  return img;
}

}  // namespace

class AtlasOnData : public ::testing::TestWithParam<std::tuple<const char*, int>> {};

TEST_P(AtlasOnData, ChartsDoNotOverlapAndMeetTheTargets) {
  const char* name = std::get<0>(GetParam());
  const TriMesh m = load_mesh(test::data_file(std::string("meshes/") + name));
  AtlasOptions o;
  o.texture_size = std::get<1>(GetParam());
  AtlasReport r;
  std::vector<Index> chart;
  const CornerUVs uvs = make_atlas(m, o, &r, &chart);
  ASSERT_EQ(uvs.size(), m.faces.size());
  for (const auto& f : uvs)
    for (const UV& uv : f) {
      ASSERT_GE(uv[0], 0.f);
      ASSERT_LE(uv[0], 1.f);
      ASSERT_GE(uv[1], 0.f);
      ASSERT_LE(uv[1], 1.f);
    }
  // Gutters: footprints grown by one texel each still touch no other chart, so between two
  // charts' footprints lie at least 2 empty texels.
  const std::vector<int> img = footprint(m, uvs, chart, o.texture_size, 1);
  EXPECT_EQ(std::count(img.begin(), img.end(), -2), 0) << name << " at " << o.texture_size;
  // The target: 60 % at every size (docs/texture-maps.md; the lowest is the torus
  // knot at 256, 0.602).
  EXPECT_GE(r.coverage, 0.6) << name << " at " << o.texture_size;
  EXPECT_GE(r.density_min, 0.8) << name << " at " << o.texture_size;
  EXPECT_LE(r.density_max, 1.2) << name << " at " << o.texture_size;
  EXPECT_LE(r.l2_stretch, 1.1) << name << " at " << o.texture_size;
  EXPECT_GE(r.l2_stretch, 1.0 - 1e-9) << name << " at " << o.texture_size;
  std::printf("[ atlas    ] %s at %d: %d faces, %d charts (%d projected, %d merges), coverage %.3f, L2 stretch %.4f, density %.3f..%.3f\n",
              name, o.texture_size, m.num_faces(), r.charts, r.projected_charts, r.merged_charts, r.coverage, r.l2_stretch,
              r.density_min, r.density_max);
  // Deterministic.
  if (std::string(name) == "bunny.obj" && o.texture_size == 256) EXPECT_EQ(make_atlas(m, o), uvs);
}

INSTANTIATE_TEST_SUITE_P(Meshes, AtlasOnData,
                         ::testing::Combine(::testing::Values("bunny.obj", "sphere.obj", "torus_knot.obj", "elephant.obj",
                                                              "mech_holes.obj", "teapot_unclean.obj"),
                                            ::testing::Values(256, 512, 1024)),
                         [](const ::testing::TestParamInfo<AtlasOnData::ParamType>& info) {  // e.g. bunny_256
                           const std::string mesh = std::get<0>(info.param);
                           return mesh.substr(0, mesh.find('.')) + "_" + std::to_string(std::get<1>(info.param));
                         });

TEST(Atlas, CurvedBandIsSplitIntoDisksThatDoNotOverlap) {
  // A flat ring, 300 degrees of it: one chart by its normal, but a C shape whose hull it fills
  // to a fraction only, so it is split (step 3 of bake/atlas.h); the halves pack apart. A
  // tetrahedron (a closed part: every chart a disk, none may take all four faces) as well.
  TriMesh ring;
  const int segs = 60;
  for (int j = 0; j <= segs; ++j) {
    const double a = 300.0 / segs * j * std::numbers::pi / 180;
    ring.positions.push_back({std::cos(a), std::sin(a), 0});
    ring.positions.push_back({0.8 * std::cos(a), 0.8 * std::sin(a), 0});
  }
  for (Index j = 0; j < segs; ++j) {
    ring.faces.push_back({2 * j, 2 * j + 2, 2 * j + 1});
    ring.faces.push_back({2 * j + 1, 2 * j + 2, 2 * j + 3});
  }
  TriMesh tet;
  tet.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tet.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (const TriMesh* m : {&ring, &tet}) {
    AtlasOptions o;
    o.texture_size = 256;
    AtlasReport r;
    std::vector<Index> chart;
    const CornerUVs uvs = make_atlas(*m, o, &r, &chart);
    const std::vector<int> img = footprint(*m, uvs, chart, o.texture_size, 1);
    EXPECT_EQ(std::count(img.begin(), img.end(), -2), 0);
    EXPECT_LE(r.l2_stretch, 1.1);
    EXPECT_GE(r.density_min, 0.8);
    EXPECT_LE(r.density_max, 1.2);
    std::printf("[ atlas    ] %s: %d charts (%d splits), coverage %.3f, L2 stretch %.4f\n", m == &ring ? "ring" : "tetrahedron",
                r.charts, r.split_charts, r.coverage, r.l2_stretch);
    if (m == &ring) {
      EXPECT_GE(r.split_charts, 1);
      EXPECT_GE(r.charts, 2);
      EXPECT_GE(r.coverage, 0.3);
    } else {
      EXPECT_GE(r.charts, 2);
    }
  }
}

TEST(Atlas, StretchOfAnIsometryIsOne) {
  TriMesh sq;
  sq.positions = {{0, 0, 0}, {2, 0, 0}, {2, 2, 0}, {0, 2, 0}};
  sq.faces = {{0, 1, 2}, {0, 2, 3}};
  const CornerUVs uvs = {{UV{0, 0}, UV{1, 0}, UV{1, 1}}, {UV{0, 0}, UV{1, 1}, UV{0, 1}}};
  EXPECT_NEAR(l2_stretch(sq, uvs), 1.0, 1e-12);
  // Stretching u by 2 (a non-uniform map): Sander's normalised L2 = sqrt((1/4 + 1) / 2 * 2)
  const CornerUVs wide = {{UV{0, 0}, UV{1, 0}, UV{1, 0.5f}}, {UV{0, 0}, UV{1, 0.5f}, UV{0, 0.5f}}};
  EXPECT_NEAR(l2_stretch(sq, wide), std::sqrt((0.25 + 1.0) / 2 * 2), 1e-6);
}

// ---- UVs kept exactly ---------------------------------------------------------------------

namespace {

/// Per corner (positions, UV) of every face as assimp reads `path`.
std::vector<std::pair<Vec3, UV>> corners_of(const std::string& path) {
  Assimp::Importer imp;
  const aiScene* sc = imp.ReadFile(path, 0);
  EXPECT_TRUE(sc) << imp.GetErrorString();
  std::vector<std::pair<Vec3, UV>> out;
  if (!sc) return out;
  for (unsigned k = 0; k < sc->mNumMeshes; ++k) {
    const aiMesh* m = sc->mMeshes[k];
    EXPECT_TRUE(m->HasTextureCoords(0));
    if (!m->HasTextureCoords(0)) continue;
    for (unsigned f = 0; f < m->mNumFaces; ++f)
      for (unsigned i = 0; i < m->mFaces[f].mNumIndices; ++i) {
        const unsigned v = m->mFaces[f].mIndices[i];
        out.push_back({{m->mVertices[v].x, m->mVertices[v].y, m->mVertices[v].z},
                       UV{m->mTextureCoords[0][v].x, m->mTextureCoords[0][v].y}});
      }
  }
  return out;
}

}  // namespace

TEST(TexturedOutputs, UvsAndGeometryAreKeptExactly) {
  test::TempDir d;
  const test::UvSphere s = test::uv_sphere(16, 32, 0.0f, 1.0f, 0.0f, 1.0f);
  const std::string in = test::write_uv_sphere_obj(d.file("uvsphere.obj"), s);
  const MeshData md = load_mesh_data(in);
  ASSERT_EQ(md.corner_uvs.size(), md.mesh.faces.size());
  ASSERT_EQ(md.mesh.num_faces(), s.mesh.num_faces());
  const auto input = corners_of(in);
  ASSERT_EQ(input.size(), 3 * s.mesh.faces.size());
  // Read: the corners keep their UVs (same faces, same order: the repair had nothing to do).
  for (Index f = 0; f < md.mesh.num_faces(); ++f)
    for (int i = 0; i < 3; ++i) EXPECT_EQ(md.corner_uvs[f][i], input[3 * f + i].second);

  const auto [surface, colours] = colour_sphere();
  BakeOptions o;
  o.size = 64;
  const std::string png = encode_png(bake_texture(md.mesh, md.corner_uvs, surface, colours, o));
  write_textured_obj(d.file("out.obj"), md.mesh, md.corner_uvs, png);
  write_textured_glb(d.file("out.glb"), md.mesh, md.corner_uvs, png);
  EXPECT_EQ(test::read_file(d.file("out.png")), png);
  EXPECT_NE(test::read_file(d.file("out.mtl")).find("map_Kd out.png"), std::string::npos);
  for (const char* name : {"out.obj", "out.glb"}) {
    const auto back = corners_of(d.file(name));
    ASSERT_EQ(back.size(), input.size()) << name;
    for (std::size_t c = 0; c < back.size(); ++c) {
      EXPECT_EQ(back[c].second, input[c].second) << name << " corner " << c;
      // assimp's OBJ number parser (fast_atof) is not correctly rounded: the same double
      // written as two different decimal strings can come back one float ulp apart. The
      // exact check of the OBJ's positions is below, with strtod.
      if (std::string(name) == "out.glb") {
        EXPECT_EQ(back[c].first, input[c].first) << name << " corner " << c;
      } else {
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[c].first[k], input[c].first[k], 1e-6) << name << " corner " << c;
      }
    }
  }
  // The OBJ's vertices are the mesh's doubles, bit for bit (shortest round-trip decimal).
  std::ifstream obj(d.file("out.obj"));
  std::size_t v = 0;
  for (std::string line; std::getline(obj, line);) {
    if (line.rfind("v ", 0) != 0) continue;
    char* end = nullptr;
    const char* p = line.c_str() + 2;
    for (int k = 0; k < 3; ++k) {
      const double x = std::strtod(p, &end);
      p = end;
      ASSERT_LT(v, md.mesh.positions.size());
      EXPECT_EQ(x, md.mesh.positions[v][k]) << "vertex " << v;
    }
    ++v;
  }
  EXPECT_EQ(v, md.mesh.positions.size());
  // The project's own reader gets the same corner UVs back from the GLB (glTF TEXCOORD_0).
  const MeshData again = load_mesh_data(d.file("out.glb"));
  ASSERT_EQ(again.mesh.num_faces(), md.mesh.num_faces());
  EXPECT_EQ(again.corner_uvs, md.corner_uvs);
  // The GLB embeds the same PNG.
  EXPECT_NE(test::read_file(d.file("out.glb")).find(png.substr(0, 64)), std::string::npos);
  // With a JPEG (--texture-jpeg): the same geometry and UVs, the image typed image/jpeg.
  const std::string jpeg = encode_jpeg(bake_texture(md.mesh, md.corner_uvs, surface, colours, o), 90);
  ASSERT_EQ(jpeg.substr(0, 3), "\xFF\xD8\xFF");
  write_textured_glb(d.file("jpeg.glb"), md.mesh, md.corner_uvs, jpeg);
  const std::string jglb = test::read_file(d.file("jpeg.glb"));
  EXPECT_NE(jglb.find("\"image/jpeg\""), std::string::npos);
  EXPECT_EQ(jglb.find("image/png"), std::string::npos);
  EXPECT_NE(jglb.find(jpeg.substr(0, 64)), std::string::npos);
  EXPECT_EQ(load_mesh_data(d.file("jpeg.glb")).corner_uvs, md.corner_uvs);
  EXPECT_THROW(encode_jpeg(bake_texture(md.mesh, md.corner_uvs, surface, colours, o), 0), InvalidArgument);
}

TEST(TexturedOutputs, RepairCarriesUvsWithTheirCorners) {
  // A face written clockwise (flipped by the repair) and a duplicate face: each corner keeps
  // the UV the file gave its vertex.
  test::TempDir d;
  const std::string path = d.file("flip.obj");
  {
    std::ofstream out(path);
    out << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
           "vt 0 0\nvt 0.5 0\nvt 0.5 0.5\nvt 0 0.5\n"
           "f 1/1 2/2 3/3\nf 1/1 4/4 3/3\nf 1/1 2/2 3/3\n";
  }
  const MeshData md = load_mesh_data(path);
  ASSERT_EQ(md.mesh.num_faces(), 2);
  ASSERT_EQ(md.corner_uvs.size(), 2u);
  const std::array<UV, 4> want = {UV{0, 0}, UV{0.5f, 0}, UV{0.5f, 0.5f}, UV{0, 0.5f}};
  for (Index f = 0; f < 2; ++f)
    for (int i = 0; i < 3; ++i) {
      const Vec3& p = md.mesh.positions[md.mesh.faces[f][i]];
      const int k = p.x == 0 ? (p.y == 0 ? 0 : 3) : (p.y == 0 ? 1 : 2);
      EXPECT_EQ(md.corner_uvs[f][i], want[k]) << f << " " << i;
    }
}

TEST(TexturedOutputs, PlyVertexUvsAreKeptLikeObjVt) {
  // A quad (one 4-gon, fan-triangulated) and a triangle; per-vertex UVs under each of the
  // three names PLY writers use, ascii and binary, float and double, with another property
  // between them. Every corner must carry its vertex's UV bit for bit.
  const std::array<Vec3, 5> pos = {Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{1, 1, 0}, Vec3{0, 1, 0}, Vec3{2, 0, 0}};
  const std::array<UV, 5> uv = {UV{0.1f, 0.2f}, UV{0.7f, 0.2f}, UV{0.7f, 0.9f}, UV{0.1f, 0.9f}, UV{0.95f, 0.3f}};
  struct Case {
    const char* u;
    const char* v;
    bool binary;
    bool dbl;
  };
  test::TempDir d;
  for (const Case c : {Case{"s", "t", false, false}, Case{"texture_u", "texture_v", true, true}, Case{"u", "v", true, false},
                       Case{"s", "t", true, true}}) {
    const std::string path = d.file(std::string("uv_") + c.u + (c.binary ? "_bin" : "_ascii") + ".ply");
    {
      std::ofstream out(path, std::ios::binary);
      const char* type = c.dbl ? "double" : "float";
      out << "ply\nformat " << (c.binary ? "binary_little_endian" : "ascii") << " 1.0\nelement vertex 5\n"
          << "property float x\nproperty float y\nproperty float z\nproperty " << type << " " << c.u
          << "\nproperty float nx\nproperty " << type << " " << c.v << "\nelement face 2\n"
          << "property list uchar int vertex_indices\nend_header\n";
      for (int i = 0; i < 5; ++i) {
        const float xyz[3] = {static_cast<float>(pos[i].x), static_cast<float>(pos[i].y), static_cast<float>(pos[i].z)};
        const float nx = 0.5f;
        if (!c.binary) {
          char buf[160];
          std::snprintf(buf, sizeof buf, "%g %g %g %.9g %g %.9g\n", xyz[0], xyz[1], xyz[2], uv[i][0], nx, uv[i][1]);
          out << buf;
          continue;
        }
        out.write(reinterpret_cast<const char*>(xyz), sizeof xyz);
        const auto put = [&](float f) {
          if (c.dbl) {
            const double x = f;
            out.write(reinterpret_cast<const char*>(&x), sizeof x);
          } else {
            out.write(reinterpret_cast<const char*>(&f), sizeof f);
          }
        };
        put(uv[i][0]);
        out.write(reinterpret_cast<const char*>(&nx), sizeof nx);
        put(uv[i][1]);
      }
      if (!c.binary) {
        out << "4 0 1 2 3\n3 1 4 2\n";
      } else {
        const std::int32_t quad[4] = {0, 1, 2, 3}, tri[3] = {1, 4, 2};
        const unsigned char n4 = 4, n3 = 3;
        out.write(reinterpret_cast<const char*>(&n4), 1);
        out.write(reinterpret_cast<const char*>(quad), sizeof quad);
        out.write(reinterpret_cast<const char*>(&n3), 1);
        out.write(reinterpret_cast<const char*>(tri), sizeof tri);
      }
    }
    const MeshData md = load_mesh_data(path);
    ASSERT_EQ(md.mesh.num_faces(), 3) << path;
    ASSERT_EQ(md.corner_uvs.size(), 3u) << path;
    for (Index f = 0; f < 3; ++f)
      for (int i = 0; i < 3; ++i) {
        const Vec3& p = md.mesh.positions[md.mesh.faces[f][i]];
        const auto k = static_cast<std::size_t>(std::find(pos.begin(), pos.end(), p) - pos.begin());
        ASSERT_LT(k, pos.size()) << path;
        EXPECT_EQ(md.corner_uvs[f][i], uv[k]) << path << " face " << f << " corner " << i;
      }
  }
  // Without UV properties the mesh has none (and is read as before).
  const std::string plain = d.file("plain.ply");
  {
    std::ofstream out(plain);
    out << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
           "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  }
  EXPECT_TRUE(load_mesh_data(plain).corner_uvs.empty());
}
