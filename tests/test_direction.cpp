// Oriented synthesis (docs/direction.md): direction fields, the oriented search, the
// orientation measure, and bad input.
#include <gtest/gtest.h>

#include <omp.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>
#include <algorithm>
#include <fstream>
#include <sstream>

#include "surftex/core/error.h"
#include "surftex/eval/orientation.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/image.h"
#include "surftex/synth/direction_field.h"
#include "surftex/synth/oriented_search.h"
#include "surftex/synth/synthesize.h"
#include "surftex/synth/targets.h"
#include "test_util.h"

using namespace surftex;

namespace {

constexpr double kPi = 3.14159265358979323846;

DirectionSpec angle_spec(double deg, int symmetry) {
  DirectionSpec s;
  s.kind = DirectionKind::kAngle;
  s.angle_deg = deg;
  s.symmetry = symmetry;
  return s;
}

// The smallest angle (radians) between two n-directions given as tangent vectors.
double nrosy_gap(const Vec3& a, const Vec3& b, const Vec3& n, int sym) {
  const double t = std::atan2(dot(cross(a, b), n), dot(a, b)) * sym;
  return std::abs(std::remainder(t, 2 * kPi)) / sym;
}

FaceHierarchy sphere(int levels) { return FaceHierarchy::from_base(test::icosahedron(), levels, SubdivisionRule::kButterfly); }

Image sample_of(const std::string& name, int& levels) {
  std::vector<std::string> warnings;
  return prepare_sample(load_image(test::data_file("textures/" + name)), levels, warnings);
}

struct OrientedRun {
  Exemplar ex;
  FaceHierarchy plane;
  SynthesisResult result;
};

// `px` > 0: the sample resampled to px x px first (small cases for the brute-force search).
std::unique_ptr<OrientedRun> run_plane(const std::string& sample, int K, int n, SynthesisOptions opt, int px = 0) {
  Image s = sample_of(sample, K);
  if (px > 0) s = resize_bilinear(s, px, px);
  ExemplarOptions eo;
  eo.levels = K;
  if (opt.direction.enabled()) eo.grid_angles = direction_grid_angles(opt.direction);
  auto r = std::unique_ptr<OrientedRun>(new OrientedRun{Exemplar(s, eo), plane_target(n, K), {}});
  const PyramidOps ops(r->plane);
  r->result = synthesize(r->ex, r->plane, ops, opt);
  return r;
}

}  // namespace

TEST(DirectionField, ConstantOnAPlane) {
  const FaceHierarchy H = plane_target(24, 3);
  for (int sym : {1, 2, 4, 6}) {
    const DirectionField F = compute_direction_field(H, angle_spec(30.0, sym));
    const Vec3 want{std::cos(kPi / 6), std::sin(kPi / 6), 0};
    for (int k = 0; k < H.num_levels(); ++k)
      for (Index f = 0; f < H.level(k).num_faces(); ++f) {
        const Vec3 v = F.vector(H, k, f);
        ASSERT_NEAR(norm(v), 1.0, 1e-6);
        ASSERT_LT(nrosy_gap(v, want, {0, 0, 1}, sym), 1e-5) << "level " << k << " face " << f << " symmetry " << sym;
      }
  }
}

TEST(DirectionField, AxisOnASphereIsUnitTangentSmoothAndFillsThePoles) {
  const FaceHierarchy H = sphere(4);
  DirectionSpec s;
  s.kind = DirectionKind::kAxis;
  s.axis = 1;  // y: vanishes at the poles (0, +-1, 0)
  for (int sym : {1, 2}) {
    s.symmetry = sym;
    const DirectionField F = compute_direction_field(H, s);
    for (int k = 0; k < H.num_levels(); ++k) {
      const HierarchyLevel& L = H.level(k);
      double gap_sum = 0;
      int gaps = 0;
      for (Index f = 0; f < L.num_faces(); ++f) {
        const Vec3 v = F.vector(H, k, f);
        const Vec3 n = face_normal(L.mesh, f);
        ASSERT_NEAR(norm(v), 1.0, 1e-6) << "every face has a direction, the poles' too";
        ASSERT_NEAR(dot(v, n), 0.0, 1e-6);
        // Away from the poles the field is the projected axis.
        const Vec3 c = normalized(L.centroid[f]);
        if (k >= 2 && std::abs(c.y) < 0.7) {
          const Vec3 axis{0, 1, 0};
          const Vec3 proj = normalized(axis - n * dot(axis, n));
          EXPECT_LT(nrosy_gap(v, proj, n, sym), 0.1) << "level " << k;
        }
        for (int i = 0; i < 3; ++i) {
          const Index g = L.conn.across(3 * f + i);
          if (g == kNone) continue;
          // Carry v across the edge by projection (the faces are nearly coplanar).
          const Vec3 ng = face_normal(L.mesh, g);
          const Vec3 vg = F.vector(H, k, g);
          gap_sum += nrosy_gap(normalized(v - ng * dot(v, ng)), vg, ng, sym);
          ++gaps;
        }
      }
      // Smooth: neighbours agree to a few degrees on average (the finest level's faces are
      // 1/1280 of the sphere; a singularity costs a few faces a large gap).
      if (k == H.num_levels() - 1) EXPECT_LT(gap_sum / gaps, 4.0 * kPi / 180) << "symmetry " << sym;
    }
  }
}

TEST(DirectionField, UserVectorsFillTheSurface) {
  const FaceHierarchy H = sphere(3);
  DirectionSpec s;
  s.kind = DirectionKind::kVectors;
  s.vectors = {{{1, 0, 0}, {0, 1, 0}}};  // one vector at +x pointing up
  const DirectionField F = compute_direction_field(H, s);
  const HierarchyLevel& L = H.finest();
  for (Index f = 0; f < L.num_faces(); ++f) {
    ASSERT_NEAR(norm(F.vector(H, H.num_levels() - 1, f)), 1.0, 1e-6);
    const Vec3 c = normalized(L.centroid[f]);
    if (c.x > 0.9) {
      const Vec3 v = F.vector(H, H.num_levels() - 1, f);
      EXPECT_GT(v.y, 0.9) << "near the vector the field follows it";
    }
  }
}

TEST(DirectionField, DeterministicOverThreads) {
  const FaceHierarchy H = sphere(4);
  DirectionSpec s;
  s.kind = DirectionKind::kAxis;
  s.axis = 2;
  s.symmetry = 2;
  const int t = omp_get_max_threads();
  omp_set_num_threads(1);
  const DirectionField a = compute_direction_field(H, s);
  omp_set_num_threads(2);
  const DirectionField b = compute_direction_field(H, s);
  omp_set_num_threads(t);
  for (int k = 0; k < H.num_levels(); ++k)
    ASSERT_EQ(0, std::memcmp(a.angle[k].data(), b.angle[k].data(), a.angle[k].size() * sizeof(float)));
}

TEST(OrientedSearch, EveryCandidateOnceAndPlaneAnglesExact) {
  int K = 3;
  const Image s = sample_of("wood_grain.png", K);
  ExemplarOptions eo;
  eo.levels = K;
  const DirectionSpec spec = angle_spec(37.0, 2);
  eo.grid_angles = direction_grid_angles(spec);
  const Exemplar ex(s, eo);
  const FaceHierarchy plane = plane_target(24, K);
  const DirectionField F = compute_direction_field(plane, spec);
  for (int k = 0; k < K; ++k) {
    const OrientedCandidates oc(ex, k, SearchKind::kExact);
    EXPECT_EQ(oc.all().size(), ex.candidates(k).size());
    std::size_t sum = 0;
    for (const auto& sub : oc.subsets()) {
      EXPECT_EQ(sub.offset, sum);
      sum += sub.set.size();
    }
    EXPECT_EQ(sum, oc.all().size());
    // Every candidate appears once (as a (grid, face) of the exemplar's set).
    std::set<std::pair<int, Index>> seen;
    for (const auto& r : oc.all().refs) EXPECT_TRUE(seen.insert({r.grid, r.face}).second);
    const OrientedSearch os(oc, plane.level(k), F.angle[k], 2, 2.0);
    EXPECT_LT(os.mean_error_deg(), 1e-3) << "the plane's grids offer its angle exactly";
    EXPECT_EQ(os.candidates().size(), oc.all().size()) << "both frame classes of the one grid are used";
    EXPECT_GE(os.mean_pairs(), 1.0);
  }
  // Turned grids keep their corners out of the candidates.
  ExemplarOptions iso;
  iso.levels = K;
  EXPECT_LT(ex.candidates(K - 1).size(), Exemplar(s, iso).candidates(K - 1).size() / 2);
}

TEST(OrientedSearch, MeshGridsOfferEveryDirectionWithinSevenAndAHalfDegrees) {
  int K = 3;
  const Image s = sample_of("wood_grain.png", K);
  DirectionSpec spec;
  spec.kind = DirectionKind::kAxis;
  spec.axis = 1;
  ExemplarOptions eo;
  eo.levels = K;
  eo.grid_angles = direction_grid_angles(spec);
  const Exemplar ex(s, eo);
  const FaceHierarchy H = sphere(K);
  const DirectionField F = compute_direction_field(H, spec);
  const OrientedCandidates oc(ex, K - 1, SearchKind::kExact);
  const OrientedSearch os(oc, H.finest(), F.angle[K - 1], 1, 0.0);
  EXPECT_LE(os.candidates().size(), oc.all().size());
  // The icosphere's faces are not equilateral (phi_r is not exactly 120 r): a little above 7.5.
  EXPECT_LT(os.mean_error_deg(), 7.5);
  for (Index f = 0; f < H.finest().num_faces(); ++f) {
    int n = 0;
    os.pairs(f, n);
    EXPECT_GE(n, 1);
  }
}

TEST(OrientedSynthesis, ExactEqualsBruteForce) {
  SynthesisOptions a;
  a.direction = angle_spec(30.0, 2);
  a.seed = 5;
  SynthesisOptions b = a;
  a.search = SearchKind::kExact;
  b.search = SearchKind::kBrute;
  const auto ra = run_plane("wood_grain.png", 3, 24, a, 32), rb = run_plane("wood_grain.png", 3, 24, b, 32);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(ra->result.G[k], rb->result.G[k]) << "level " << k;
    EXPECT_EQ(ra->result.levels[k].choice, rb->result.levels[k].choice);
  }
  // Symmetry 1 and an angle off the lattice too.
  a.direction = angle_spec(-71.0, 1);
  b.direction = a.direction;
  const auto rc = run_plane("bark.png", 3, 24, a, 32), rd = run_plane("bark.png", 3, 24, b, 32);
  EXPECT_EQ(rc->result.G.back(), rd->result.G.back());
}

TEST(OrientedSynthesis, DoesNotDependOnThreads) {
  SynthesisOptions o;
  o.direction = angle_spec(45.0, 2);
  o.seed = 3;
  const int t = omp_get_max_threads();
  omp_set_num_threads(1);
  const auto a = run_plane("bark.png", 3, 40, o, 32);
  omp_set_num_threads(2);
  const auto b = run_plane("bark.png", 3, 40, o, 32);
  omp_set_num_threads(t);
  EXPECT_EQ(a->result.G.back(), b->result.G.back());
}

TEST(OrientedSynthesis, StripesFollowTheAskedAngle) {
  // Real data: wood grain, whose stripes the isotropic synthesis loses.
  int K = 3;
  const Image sample = sample_of("wood_grain.png", K);
  const StructureOrientation so = structure_orientation(sample);
  for (double deg : {0.0, 75.0}) {
    SynthesisOptions o;
    o.direction = angle_spec(deg, 2);
    const auto r = run_plane("wood_grain.png", K, 48, o);
    const Image img = plane_image(r->plane, r->result.G.back(), 48);
    const OrientationReport rep = compare_orientation(img, sample, deg);
    EXPECT_LT(rep.angle_error_deg, 10.0) << deg << ": stripes at " << rep.angle_deg_result << ", sample " << so.angle_deg;
    EXPECT_GT(rep.coherence_ratio, 0.5) << deg;
  }
  SynthesisOptions iso;
  const auto r = run_plane("wood_grain.png", K, 48, iso);
  const OrientationReport rep = compare_orientation(plane_image(r->plane, r->result.G.back(), 48), sample, {});
  EXPECT_LT(rep.coherence_ratio, 0.3) << "isotropic synthesis loses the grain (what the field is for)";
}

TEST(OrientedSynthesis, RefusesMethodsAndSpecsThatDoNotApply) {
  int K = 3;
  const Image s = sample_of("wood_grain.png", K);
  ExemplarOptions eo;
  eo.levels = K;
  eo.grid_angles = direction_grid_angles(angle_spec(0, 1));
  const Exemplar ex(s, eo);
  const FaceHierarchy plane = plane_target(24, K);
  const PyramidOps ops(plane);
  SynthesisOptions o;
  o.direction = angle_spec(0, 1);
  o.method = Method::kWeiLevoy;
  EXPECT_THROW(synthesize(ex, plane, ops, o), InvalidArgument);
  o.method = Method::kPaper;
  const FaceHierarchy H = sphere(K);
  const PyramidOps hops(H);
  EXPECT_THROW(synthesize(ex, H, hops, o), InvalidArgument) << "an angle applies to planes only";
}

TEST(Orientation, StructureTensorOfStripes) {
  for (double deg : {0.0, 30.0, 90.0, 135.0}) {
    Image img(64, 64);
    const double t = deg * kPi / 180;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        // Stripes running along direction t (y up): the value varies across it.
        const double across = -(x + 0.5) * std::sin(t) + (64 - y - 0.5) * std::cos(t);
        const float v = static_cast<float>(0.5 + 0.5 * std::sin(2 * kPi * across / 16.0));
        img.at(x, y) = {v, v, v};
      }
    const StructureOrientation o = structure_orientation(img);
    const double e = std::remainder(o.angle_deg - deg, 180.0);
    EXPECT_LT(std::abs(e), 1.0) << deg;
    EXPECT_GT(o.coherence, 0.95) << deg;
    const StructureOrientation r = structure_orientation(rotate90(img));
    EXPECT_LT(std::abs(std::remainder(r.angle_deg - deg - 90.0, 180.0)), 1.0) << "rotate90 turns by +90 as seen";
  }
  EXPECT_THROW(structure_orientation(Image(2, 2)), InvalidArgument);
}

TEST(DirectionInput, BadInputIsRefused) {
  EXPECT_THROW(parse_direction("nonsense"), InvalidArgument);
  EXPECT_THROW(parse_direction("x", 5), InvalidArgument);
  EXPECT_THROW(check_symmetry(3), InvalidArgument);
  EXPECT_EQ(parse_direction("y").axis, 1);
  EXPECT_EQ(parse_direction("-12.5").angle_deg, -12.5);
  test::TempDir d;
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(d.file(name)) << text;
    return d.file(name);
  };
  EXPECT_THROW(parse_direction(write("a.json", "{not json")), FormatError);
  EXPECT_THROW(parse_direction(write("b.json", "[]")), FormatError);
  EXPECT_THROW(parse_direction(write("c.json", "[{\"point\": [0, 0], \"vector\": [1, 0, 0]}]")), FormatError);
  EXPECT_THROW(parse_direction(write("d.json", "[{\"point\": [0, 0, 0], \"vector\": [0, 0, 0]}]")), FormatError);
  EXPECT_THROW(parse_direction(write("e.json", "[{\"point\": [0, 0, 0], \"vector\": [1, \"a\", 0]}]")), FormatError);
  const DirectionSpec ok = parse_direction(write("f.json", "[{\"point\": [0, 1, 0], \"vector\": [1, 0, 0]}]"), 2);
  EXPECT_EQ(ok.kind, DirectionKind::kVectors);
  EXPECT_EQ(ok.symmetry, 2);
  ASSERT_EQ(ok.vectors.size(), 1u);
}

namespace {
struct Outcome {
  int code;
  std::string err;
};
Outcome run_cli(const std::string& args, const test::TempDir& dir) {
  const std::string err = dir.file("stderr.txt");
  const std::string cmd = std::string(SURFTEX_CLI) + " " + args + " >/dev/null 2>'" + err + "' </dev/null";
  const int status = std::system(cmd.c_str());
  Outcome o{WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), test::read_file(err)};
  std::filesystem::remove(err);
  return o;
}
}  // namespace

TEST(DirectionInput, CliGivesOneLineErrorsAndWritesNothing) {
  test::TempDir d;
  std::ofstream(d.file("bad.json")) << "[{\"point\": [0, 0, 0]}]";
  const std::string sample = test::data_file("textures/wood_grain.png");
  const std::string out = d.file("out.png");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--plane 32 --direction nonsense", "nonsense"},
      {"--plane 32 --direction " + d.file("bad.json"), "vector"},
      {"--plane 32 --direction 30 --symmetry 5", "symmetry"},
      {"--plane 32 --symmetry 2", "--direction"},
      {"--mesh " + test::data_file("meshes/sphere.obj") + " --direction 30", "plane"},
      {"--plane 32 --direction 30 --method wei-levoy", "method"},
  };
  for (const auto& [args, needle] : cases) {
    const Outcome o = run_cli("synth --sample " + sample + " " + args + " --out " + out + " -q", d);
    EXPECT_EQ(o.code, 1) << args << ": " << o.err;
    EXPECT_NE(o.err.find(needle), std::string::npos) << args << ": " << o.err;
    EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << o.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  }
}

// ---- meshes: curvature fields, per-vertex PLY vectors, the orientation measure on a mesh ----

namespace {
DirectionSpec axis_spec(int axis, int symmetry) {
  DirectionSpec s;
  s.kind = DirectionKind::kAxis;
  s.axis = axis;
  s.symmetry = symmetry;
  return s;
}
}  // namespace

TEST(DirectionField, CurvatureFollowsACylindersAxis) {
  const FaceHierarchy H = FaceHierarchy::from_base(test::cylinder(16, 3.0), 3, SubdivisionRule::kButterfly);
  DirectionSpec s;
  s.kind = DirectionKind::kCurvature;
  s.symmetry = 2;
  const DirectionField F = compute_direction_field(H, s);
  const HierarchyLevel& L = H.finest();
  int along = 0;
  for (Index f = 0; f < L.num_faces(); ++f)
    if (std::abs(F.vector(H, H.num_levels() - 1, f).y) > std::cos(5 * kPi / 180)) ++along;
  // Least curvature runs along the axis (the rims' faces, open boundary, may stray a little).
  EXPECT_GT(along, 0.97 * L.num_faces()) << along << " of " << L.num_faces();
  s.symmetry = 1;
  EXPECT_THROW(compute_direction_field(H, s), InvalidArgument) << "principal directions have no sign";
  s.symmetry = 4;
  EXPECT_NO_THROW(compute_direction_field(H, s));
  s.symmetry = 2;
  EXPECT_THROW(compute_direction_field(plane_target(16, 2), s), InvalidArgument) << "a plane has no curvature";
  EXPECT_EQ(parse_direction("curvature", 2).kind, DirectionKind::kCurvature);
}

TEST(DirectionInput, PlyVertexVectors) {
  test::TempDir d;
  auto write = [&](const std::string& name, const std::string& props, const std::string& rows, int n) {
    std::ofstream(d.file(name)) << "ply\nformat ascii 1.0\nelement vertex " << n << "\n" << props
                                << "element face 1\nproperty list uchar int vertex_indices\nend_header\n" << rows
                                << "3 0 1 2\n";
    return d.file(name);
  };
  const std::string fl = "property float x\nproperty float y\nproperty float z\n";
  const std::string vfl = "property float vx\nproperty float vy\nproperty float vz\n";
  const std::string rows = "0 0 0 1 0 0\n1 0 0 0 0 0\n0 1 0 0 2 0\n";
  const DirectionSpec s = parse_direction(write("ok.ply", fl + vfl, rows, 3), 2);
  EXPECT_EQ(s.kind, DirectionKind::kVectors);
  EXPECT_EQ(s.vertex_count, 3);
  ASSERT_EQ(s.vectors.size(), 2u) << "zero vectors are left out";
  EXPECT_EQ(s.vectors[1].point.y, 1.0);
  EXPECT_EQ(s.vectors[1].vector.y, 2.0);
  // Double vectors, a property in between, upper-case extension.
  const DirectionSpec t = parse_direction(
      write("ok2.PLY", fl + "property uchar q\nproperty double vx\nproperty double vy\nproperty double vz\n",
            "0 0 0 7 0 0 1\n1 0 0 7 0 0 1\n0 1 0 7 0 0 1\n", 3));
  ASSERT_EQ(t.vectors.size(), 3u);
  EXPECT_EQ(t.vectors[2].vector.z, 1.0);
  EXPECT_NO_THROW(check_vertex_count(s, 3));
  EXPECT_THROW(check_vertex_count(s, 4), InvalidArgument);
  EXPECT_NO_THROW(check_vertex_count(parse_direction("y"), 4)) << "only a PLY has a vertex count";
  EXPECT_THROW(parse_direction(write("novec.ply", fl, "0 0 0\n1 0 0\n0 1 0\n", 3)), FormatError);
  EXPECT_THROW(parse_direction(write("mixed.ply", fl + "property float vx\nproperty double vy\nproperty float vz\n", rows, 3)),
               FormatError);
  EXPECT_THROW(parse_direction(write("int.ply", fl + "property int vx\nproperty int vy\nproperty int vz\n", rows, 3)),
               FormatError);
  EXPECT_THROW(parse_direction(write("short.ply", fl + vfl, "0 0 0 1 0 0\n", 3)), FormatError) << "truncated";
  std::ofstream(d.file("zero.ply")) << "ply\nformat ascii 1.0\nelement vertex 1\n" << fl << vfl << "end_header\n0 0 0 0 0 0\n";
  EXPECT_THROW(parse_direction(d.file("zero.ply")), FormatError);
  std::ofstream(d.file("notply.ply")) << "solid x\n";
  EXPECT_THROW(parse_direction(d.file("notply.ply")), FormatError);
}

TEST(DirectionInput, CliRefusesAPlyOfAnotherVertexCount) {
  test::TempDir d;
  std::ofstream(d.file("v.ply")) << "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                                    "property float z\nproperty float vx\nproperty float vy\nproperty float vz\n"
                                    "end_header\n0 0 0 1 0 0\n1 0 0 1 0 0\n";
  const std::string out = d.file("out.ply");
  const Outcome o = run_cli("synth --sample " + test::data_file("textures/wood_grain.png") + " --mesh " +
                                test::data_file("meshes/sphere.obj") + " --direction " + d.file("v.ply") +
                                " --symmetry 2 --faces 2000 --out " + out + " -q",
                            d);
  EXPECT_EQ(o.code, 1) << o.err;
  EXPECT_NE(o.err.find("vertices"), std::string::npos) << o.err;
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << o.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(Orientation, MeshMeasureReadsStripesInTheFieldsFrame) {
  const FaceHierarchy H = FaceHierarchy::from_base(test::cylinder(24, 4.0), 3, SubdivisionRule::kButterfly);
  const HierarchyLevel& L = H.finest();
  const DirectionField F = compute_direction_field(H, axis_spec(1, 2));  // u along the axis
  for (int along : {0, 1}) {
    FaceSignal s(L.num_faces());
    for (Index f = 0; f < L.num_faces(); ++f) {
      const Vec3& c = L.centroid[f];
      // along: the value varies around the cylinder, so the stripes run along the axis (0
      // degrees from the field); else it varies along the axis (stripes at 90).
      const double x = along ? std::atan2(c.z, c.x) * 6 : c.y * 2 * kPi / 0.5;
      const float v = static_cast<float>(0.5 + 0.5 * std::sin(x));
      s[f] = {v, v, v};
    }
    const StructureOrientation o = mesh_structure_orientation(L, s, F.angle.back());
    const double want = along ? 0.0 : 90.0;
    EXPECT_LT(std::abs(std::remainder(o.angle_deg - want, 180.0)), 2.0) << along << ": " << o.angle_deg;
    EXPECT_GT(o.coherence, 0.9) << along;
  }
  EXPECT_THROW(mesh_structure_orientation(L, FaceSignal(3), F.angle.back()), InvalidArgument);
}

TEST(OrientedSynthesis, CylinderGrainRunsAlongTheAxis) {
  // A small trunk: wood grain with --direction y, measured in the field's frames (what eval
  // reports for meshes), against the isotropic run. Can fail: the isotropic run's grain has no
  // direction, and a field off by 90 degrees reads as an angle error of 90.
  int K = 3;
  const Image sample = sample_of("wood_grain.png", K);
  ExemplarOptions eo;
  eo.levels = K;
  const FaceHierarchy H = FaceHierarchy::from_base(test::cylinder(20, 3.0), K, SubdivisionRule::kButterfly);
  const PyramidOps ops(H);
  const DirectionField F = compute_direction_field(H, axis_spec(1, 2));
  SynthesisOptions o;
  o.direction = axis_spec(1, 2);
  eo.grid_angles = direction_grid_angles(o.direction);
  const Exemplar ex(sample, eo);
  const SynthesisResult R = synthesize(ex, H, ops, o);
  const OrientationReport rep = compare_mesh_orientation(H.finest(), R.G.back(), F.angle.back(), sample);
  EXPECT_LT(rep.angle_error_deg, 15.0) << "stripes at " << rep.angle_deg_result << " in the field's frame, sample "
                                       << rep.angle_deg_sample;
  EXPECT_GT(rep.coherence_ratio, 0.5);
  ExemplarOptions eo_iso;
  eo_iso.levels = K;
  const Exemplar ex_iso(sample, eo_iso);
  const SynthesisResult Ri = synthesize(ex_iso, H, ops, SynthesisOptions{});
  const OrientationReport ri = compare_mesh_orientation(H.finest(), Ri.G.back(), F.angle.back(), sample);
  EXPECT_LT(ri.coherence_ratio, 0.35) << "isotropic synthesis has no grain to measure";
  std::printf("cylinder %d faces: oriented error %.1f deg, coherence ratio %.2f; isotropic %.2f\n", H.finest().num_faces(),
              rep.angle_error_deg, rep.coherence_ratio, ri.coherence_ratio);
}

TEST(DirectionField, VectorsFarFromTheSurfaceFindTheirNearestFace) {
  // The centroid grid's answer equals a scan's: a point far off the surface (and off the grid)
  // and the centroid of the face a scan finds for it give the same field.
  const FaceHierarchy H = sphere(3);
  const HierarchyLevel& L = H.finest();
  for (const Vec3 far : {Vec3{1e3, 3, -2}, Vec3{-0.2, 0.1, 40}, Vec3{0.05, 0.3, 0.1}}) {
    Index best = 0;
    for (Index f = 1; f < L.num_faces(); ++f)
      if (distance(L.centroid[f], far) < distance(L.centroid[best], far)) best = f;
    DirectionSpec a;
    a.kind = DirectionKind::kVectors;
    a.symmetry = 2;
    a.vectors = {{far, Vec3{0, 1, 0}}};
    DirectionSpec b = a;
    b.vectors[0].point = L.centroid[best];
    const DirectionField fa = compute_direction_field(H, a), fb = compute_direction_field(H, b);
    EXPECT_EQ(fa.angle.back(), fb.angle.back()) << far.x << " " << far.y << " " << far.z;
  }
  // On a plane (the grid is flat) too.
  const FaceHierarchy P = plane_target(32, 3);
  DirectionSpec s;
  s.kind = DirectionKind::kVectors;
  s.vectors = {{Vec3{-500, 7, 3}, Vec3{1, 1, 0}}};
  const DirectionField F = compute_direction_field(P, s);
  for (Index f = 0; f < P.finest().num_faces(); ++f) {
    const Vec3 v = F.vector(P, P.num_levels() - 1, f);
    EXPECT_NEAR(v.x, std::sqrt(0.5), 1e-4);
    EXPECT_NEAR(v.y, std::sqrt(0.5), 1e-4);
  }
}

TEST(DirectionInput, CliEvalMeasuresAMeshResultInTheFieldsFrames) {
  test::TempDir d;
  const std::string sample = test::data_file("textures/wood_grain.png");
  const std::string out = d.file("s.ply");
  Outcome o = run_cli("synth --sample " + sample + " --mesh " + test::data_file("meshes/sphere.obj") +
                  " --direction y --symmetry 2 --faces 2000 --levels 3 --out " + out + " -q",
              d);
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string json = d.file("eval.json");
  const std::string cmd = std::string(SURFTEX_CLI) + " eval --sample " + sample + " --result " + out +
                          " --levels 3 --direction y --json >'" + json + "' 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string text = test::read_file(json);
  EXPECT_NE(text.find("\"orientation\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"coherence_ratio\""), std::string::npos) << text;
  o = run_cli("eval --sample " + sample + " --result " + out + " --levels 3 --direction 30", d);
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.err.find("planar"), std::string::npos) << o.err;
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << o.err;
}
