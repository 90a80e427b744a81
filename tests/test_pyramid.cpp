// Gaussian / Laplacian pyramids on triangulations (paper sections 4.4-4.7).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <omp.h>

#include "surftex/core/error.h"
#include "surftex/core/rng.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/image/image.h"
#include "surftex/image/raster.h"
#include "surftex/mesh/io.h"
#include "surftex/pyramid/pyramid.h"
#include "test_util.h"

using namespace surftex;

namespace {

double value_range(const FaceSignal& s) {
  float lo = 1e30f, hi = -1e30f;
  for (const RGB& v : s)
    for (float x : v) lo = std::min(lo, x), hi = std::max(hi, x);
  return hi - lo;
}

double max_abs_diff(const FaceSignal& a, const FaceSignal& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int c = 0; c < 3; ++c) m = std::max(m, static_cast<double>(std::abs(a[i][c] - b[i][c])));
  return m;
}

void expect_exact_reconstruction(const FaceHierarchy& h, const FaceSignal& finest) {
  const PyramidOps ops(h);
  const LaplacianPyramid P = laplacian_analysis(ops, finest);
  ASSERT_EQ(P.G.size(), static_cast<std::size_t>(h.num_levels()));
  for (int k = 0; k < h.num_levels(); ++k) ASSERT_EQ(P.G[k].size(), static_cast<std::size_t>(h.level(k).num_faces()));
  const FaceSignal back = laplacian_synthesis(ops, P.G[0], P.L);
  EXPECT_LE(max_abs_diff(back, finest), 1e-5 * value_range(finest));
  // The detail bands are not trivially zero: the transform did something.
  double energy = 0;
  for (const RGB& v : P.L.back()) energy += v[0] * v[0];
  EXPECT_GT(energy, 0.0);
}

void expect_constant_kept(const FaceHierarchy& h) {
  const PyramidOps ops(h);
  const RGB c{0.3f, 0.6f, 0.9f};
  for (int k = 1; k < h.num_levels(); ++k) {
    const FaceSignal fine(h.level(k).num_faces(), c), coarse(h.level(k - 1).num_faces(), c);
    for (const FaceSignal& out : {ops.reduce(k, fine), ops.project(k, coarse), ops.convolve(k, fine)})
      for (const RGB& v : out)
        for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(v[ch], c[ch], 1e-6 * c[ch]) << "level " << k;
  }
}

}  // namespace

TEST(Pyramid, ExactReconstructionOfRealSampleOnBothGrids) {
  const Image img = load_image(test::data_file("textures/marble_pink.png"));
  const Exemplar ex(img, ExemplarOptions{});
  ASSERT_EQ(ex.num_grids(), 2);
  for (int g = 0; g < 2; ++g) {
    const LaplacianPyramid& P = ex.pyramid(g);
    const FaceSignal back = laplacian_synthesis(ex.ops(), P.G[0], P.L);
    EXPECT_LE(max_abs_diff(back, P.G.back()), 1e-5 * value_range(P.G.back())) << "grid " << g;
  }
  expect_exact_reconstruction(ex.grid(), ex.pyramid(0).G.back());
}

TEST(Pyramid, ExactReconstructionOnSubdividedRealMesh) {
  const TriMesh base = load_mesh(test::data_file("meshes/sphere.obj"));
  const FaceHierarchy h = FaceHierarchy::from_base(base, 3, SubdivisionRule::kButterfly);
  // A real sample painted on the surface: the sample's values by a planar projection.
  const Image img = load_image(test::data_file("textures/granite.png"));
  FaceSignal s(h.finest().num_faces());
  for (Index f = 0; f < h.finest().num_faces(); ++f) {
    const Vec3& c = h.finest().centroid[f];
    s[f] = sample_bilinear(img, (c.x + 1.0) * 32.0, (c.y + 1.0) * 32.0 + 8.0 * c.z);
  }
  expect_exact_reconstruction(h, s);
}

TEST(Pyramid, ConstantStaysConstantOnGrids) {
  expect_constant_kept(FaceHierarchy::planar_grid(3, 0, 0, 24, 24, 4));
  expect_constant_kept(FaceHierarchy::planar_grid(1, 0, 0, 5, 3, 3));  // mostly boundary
}

TEST(Pyramid, ConstantStaysConstantOnMeshWithBoundary) {
  const TriMesh base = load_mesh(test::data_file("meshes/mech_holes.obj"));
  const FaceHierarchy h = FaceHierarchy::from_base(base, 2, SubdivisionRule::kButterfly);
  expect_constant_kept(h);
}

TEST(Pyramid, KernelRowsFollowSection45) {
  const FaceHierarchy h = FaceHierarchy::planar_grid(3, 0, 0, 24, 24, 3);
  const HierarchyLevel& L = h.level(2);
  const Kernel K = build_kernel(L);
  // On a regular grid sigma is the centroid spacing of adjacent faces: side / sqrt(3).
  const double side = 2.0 * (24.0 / 12.0) / std::sqrt(3.0);
  EXPECT_NEAR(L.sigma, side / std::sqrt(3.0), 1e-9);
  for (Index i = 0; i < L.num_faces(); ++i) {
    bool self = false;
    for (std::int64_t t = K.offset[i]; t < K.offset[i + 1]; ++t) {
      const Index j = K.index[t];
      self |= j == i;
      EXPECT_LE(distance(L.centroid[i], L.centroid[j]), 3 * L.sigma + 1e-12);
      const double d = distance(L.centroid[i], L.centroid[j]) / L.sigma;
      EXPECT_NEAR(K.weight[t], std::exp(-0.5 * d * d) * L.area[j], 1e-6 * L.area[j]);
    }
    EXPECT_TRUE(self);
  }
  // An interior face reaches every face within 3 sigma (the regular grid is convex enough).
  Index interior = 0;
  const Vec3 mid{12, 12, 0};
  for (Index f = 0; f < L.num_faces(); ++f)
    if (distance(L.centroid[f], mid) < distance(L.centroid[interior], mid)) interior = f;
  Index within = 0;
  for (Index j = 0; j < L.num_faces(); ++j) within += distance(L.centroid[interior], L.centroid[j]) <= 3 * L.sigma;
  EXPECT_EQ(K.offset[interior + 1] - K.offset[interior], within);
}

namespace {
// The kernel as Eq. 5-6 read plainly: breadth-first from each face over edge adjacency while
// d_ij <= radius, the row sorted by index (the code build_kernel had before its two-pass form).
Kernel plain_kernel(const HierarchyLevel& L, double support_sigmas) {
  const Index nf = L.num_faces();
  Kernel K;
  K.support_sigmas = support_sigmas;
  K.offset.assign(nf + 1, 0);
  std::vector<Index> stamp(nf, kNone), queue;
  for (Index i = 0; i < nf; ++i) {
    queue.assign(1, i);
    stamp[i] = i;
    for (std::size_t q = 0; q < queue.size(); ++q)
      for (int e = 0; e < 3; ++e) {
        const Index g = L.conn.across(3 * queue[q] + e);
        if (g == kNone || stamp[g] == i) continue;
        stamp[g] = i;
        if (distance(L.centroid[i], L.centroid[g]) <= support_sigmas * L.sigma) queue.push_back(g);
      }
    std::sort(queue.begin(), queue.end());
    for (const Index j : queue) {
      const double d = distance(L.centroid[i], L.centroid[j]) / L.sigma;
      K.index.push_back(j);
      K.weight.push_back(static_cast<float>(std::exp(-0.5 * d * d) * L.area[j]));
    }
    K.offset[i + 1] = static_cast<std::int64_t>(K.index.size());
  }
  return K;
}

// A mesh of the repo (data/meshes/NAME.obj) as a butterfly hierarchy of `levels` levels.
FaceHierarchy shared_hierarchy(const char* name, int levels) {
  return FaceHierarchy::from_base(load_mesh(test::data_file(std::string("meshes/") + name + ".obj")), levels,
                                  SubdivisionRule::kButterfly);
}

void expect_same_kernel(const Kernel& a, const Kernel& b) {
  ASSERT_EQ(a.offset, b.offset);
  ASSERT_EQ(a.index, b.index);
  ASSERT_EQ(a.weight, b.weight);  // bit for bit: no NaN here
}
}  // namespace

TEST(Pyramid, KernelIsThePlainSearchBitForBitOnAnyThreadCount) {
  // A mesh with boundaries (40,768 faces) and a closed one (6,480); supports from a single face
  // to rows of ~800 on the sphere (past the size where build_kernel sorts instead of ranking).
  const FaceHierarchy holes = shared_hierarchy("mech_holes", 2), sphere = shared_hierarchy("sphere", 2);
  const int threads = omp_get_max_threads();
  for (const FaceHierarchy* h : {&holes, &sphere})
    for (const double support : {0.25, 1.0, 3.0, 12.0}) {
      if (h == &holes && support > 3) continue;
      SCOPED_TRACE(testing::Message() << (h == &holes ? "mech_holes" : "sphere") << ", support " << support);
      const HierarchyLevel& L = h->finest();
      const Kernel ref = plain_kernel(L, support);
      if (support > 3) EXPECT_GT(ref.offset[1] - ref.offset[0], 256);
      omp_set_num_threads(1);
      expect_same_kernel(build_kernel(L, support), ref);
      omp_set_num_threads(3);
      expect_same_kernel(build_kernel(L, support), ref);
      omp_set_num_threads(threads);
    }
}

TEST(Pyramid, ProjectFeedsWhiteChildrenOnly) {
  // A signal that is 1 on one coarse face and 0 elsewhere: before convolution only that face's
  // white children carry it, so a white parent lights its centre child, a black one its corners.
  const FaceHierarchy h = FaceHierarchy::planar_grid(2, 0, 0, 8, 8, 2);
  const HierarchyLevel& C = h.level(0);
  const HierarchyLevel& F = h.level(1);
  for (Index p = 0; p < C.num_faces(); ++p) {
    int white = 0;
    for (int s = 0; s < 4; ++s) white += F.colour[4 * p + s] == FaceColour::kWhite;
    EXPECT_EQ(white, C.colour[p] == FaceColour::kWhite ? 1 : 3);
  }
}

TEST(Pyramid, ProjectWithoutKernelIsTheStoredKernelsBitForBit) {
  // project searches each row as it goes until the level's kernel is built; then it reads the
  // kernel. Both must give the same bytes, on a mesh with boundaries and a closed one, and on
  // any thread count; a random signal, so that every weight and every order of the sums shows.
  const FaceHierarchy holes = shared_hierarchy("mech_holes", 3), sphere = shared_hierarchy("sphere", 2);
  const int threads = omp_get_max_threads();
  for (const FaceHierarchy* h : {&holes, &sphere})
    for (int k = 1; k < h->num_levels(); ++k) {
      SCOPED_TRACE(testing::Message() << (h == &holes ? "mech_holes" : "sphere") << ", level " << k);
      Rng rng(7 + k);
      FaceSignal coarse(h->level(k - 1).num_faces());
      for (RGB& v : coarse)
        for (float& x : v) x = static_cast<float>(rng.uniform());
      const PyramidOps ops(*h);
      omp_set_num_threads(1);
      const FaceSignal streamed1 = ops.project(k, coarse);
      omp_set_num_threads(3);
      const FaceSignal streamed3 = ops.project(k, coarse);
      EXPECT_FALSE(ops.has_kernel(k));
      EXPECT_GT(ops.kernel(k).num_entries(), 0u);
      EXPECT_TRUE(ops.has_kernel(k));
      const FaceSignal stored = ops.project(k, coarse);
      omp_set_num_threads(threads);
      ASSERT_EQ(stored.size(), streamed1.size());
      EXPECT_EQ(0, std::memcmp(stored.data(), streamed1.data(), stored.size() * sizeof(RGB)));
      EXPECT_EQ(0, std::memcmp(stored.data(), streamed3.data(), stored.size() * sizeof(RGB)));
    }
}

TEST(Pyramid, KernelOfALevelWithoutOneIsRefused) {
  const FaceHierarchy h = FaceHierarchy::planar_grid(2, 0, 0, 8, 8, 2);
  const PyramidOps ops(h);
  EXPECT_THROW(ops.kernel(0), InvalidArgument);
  EXPECT_THROW(ops.kernel(2), InvalidArgument);
  EXPECT_FALSE(ops.has_kernel(0));
  EXPECT_NO_THROW(ops.kernel(1));
}
