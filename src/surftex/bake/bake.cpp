#include "surftex/bake/bake.h"

#include <omp.h>
#include <stb/stb_image_write.h>  // Debian's libstb holds the implementation

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <future>
#include <memory>

#include "surftex/bake/closest_point.h"
#include "surftex/core/error.h"

namespace surftex {

// Ericson, "Real-Time Collision Detection" (2005), 5.1.5 ClosestPtPointTriangle: the Voronoi
// region of p (vertex, edge or face), and the barycentric coordinates of the closest point.
std::array<double, 3> closest_barycentric(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(std::fabs(denom) > 0)) return {1, 0, 0};  // a degenerate triangle: its first corner
  const double v = vb / denom, w = vc / denom;
  return {1 - v - w, v, w};
}

void check_texture_size(int size) {
  if (size < 16 || size > kMaxTextureSize || !std::has_single_bit(static_cast<unsigned>(size)))
    throw InvalidArgument("--texture-size " + std::to_string(size) + " is not a power of two between 16 and " +
                          std::to_string(kMaxTextureSize) + " (try 1024, 2048 or 4096)");
}

int default_texture_size(std::int64_t finest_faces) {
  int n = 256;
  while (n < kMaxTextureSize && static_cast<std::int64_t>(n) * n < finest_faces) n *= 2;
  return n;
}

std::vector<RGB> vertex_colours_from_faces(const TriMesh& mesh, const FaceSignal& colours) {
  if (colours.size() != mesh.faces.size())
    throw InvalidArgument("vertex_colours_from_faces: " + std::to_string(colours.size()) + " colours for " +
                          std::to_string(mesh.faces.size()) + " faces");
  std::vector<std::array<double, 4>> acc(mesh.positions.size(), {0, 0, 0, 0});
  for (Index f = 0; f < mesh.num_faces(); ++f) {  // serial: the sums' order is fixed
    const double a = face_area(mesh, f);
    for (const Index v : mesh.faces[f]) {
      for (int c = 0; c < 3; ++c) acc[v][c] += a * colours[f][c];
      acc[v][3] += a;
    }
  }
  std::vector<RGB> out(mesh.positions.size(), RGB{0, 0, 0});
  for (std::size_t v = 0; v < acc.size(); ++v)
    if (acc[v][3] > 0)
      for (int c = 0; c < 3; ++c) out[v][c] = static_cast<float>(acc[v][c] / acc[v][3]);
  return out;
}

namespace {

// A texel's owner: (distance from its centre to the UV triangle, as float bits: ordered like
// the floats for non-negative values) << 32 | face. The minimum over faces does not depend on
// the order in which threads offer them.
constexpr std::uint64_t kNoOwner = std::numeric_limits<std::uint64_t>::max();
// Conservative coverage: a texel square (side 1) touches the triangle when its centre is within
// half a diagonal of it (a superset of exact overlap, by at most the square's corners' reach).
constexpr double kReach = 0.70711;

struct UvTriangle {
  Vec3 p[3];  // texel coordinates (x right, y down), z = 0
  double area2 = 0;
};

UvTriangle uv_triangle(const std::array<UV, 3>& uv, int n) {
  UvTriangle t;
  for (int i = 0; i < 3; ++i) t.p[i] = {static_cast<double>(uv[i][0]) * n, (1.0 - static_cast<double>(uv[i][1])) * n, 0};
  t.area2 = (t.p[1].x - t.p[0].x) * (t.p[2].y - t.p[0].y) - (t.p[2].x - t.p[0].x) * (t.p[1].y - t.p[0].y);
  return t;
}

/// Barycentric coordinates of texel centre c in t (exact inside, the closest point's outside)
/// and the distance from c to the triangle.
std::array<double, 3> texel_bary(const UvTriangle& t, const Vec3& c, double* dist) {
  const auto edge = [](const Vec3& a, const Vec3& b, const Vec3& p) {
    return (b.x - a.x) * (p.y - a.y) - (p.x - a.x) * (b.y - a.y);
  };
  const std::array<double, 3> w{edge(t.p[1], t.p[2], c) / t.area2, edge(t.p[2], t.p[0], c) / t.area2,
                                edge(t.p[0], t.p[1], c) / t.area2};
  if (w[0] >= 0 && w[1] >= 0 && w[2] >= 0) {
    *dist = 0;
    return w;
  }
  const std::array<double, 3> b = closest_barycentric(c, t.p[0], t.p[1], t.p[2]);
  *dist = distance(c, t.p[0] * b[0] + t.p[1] * b[1] + t.p[2] * b[2]);
  return b;
}

template <typename F>
void for_texels_near(const UvTriangle& t, int n, double reach, F&& visit) {
  const double lo_x = std::min({t.p[0].x, t.p[1].x, t.p[2].x}), hi_x = std::max({t.p[0].x, t.p[1].x, t.p[2].x});
  const double lo_y = std::min({t.p[0].y, t.p[1].y, t.p[2].y}), hi_y = std::max({t.p[0].y, t.p[1].y, t.p[2].y});
  // Clamped as doubles before the casts: UVs from a file may be huge (the cast would overflow).
  const auto clamp_to = [n](double v) { return static_cast<int>(std::clamp(v, -1.0, static_cast<double>(n))); };
  const int x0 = std::max(0, clamp_to(std::ceil(lo_x - reach - 0.5)));
  const int x1 = std::min(n - 1, clamp_to(std::floor(hi_x + reach - 0.5)));
  const int y0 = std::max(0, clamp_to(std::ceil(lo_y - reach - 0.5)));
  const int y1 = std::min(n - 1, clamp_to(std::floor(hi_y + reach - 0.5)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) visit(x, y, Vec3{x + 0.5, y + 0.5, 0});
}

/// Squared distance from p to the box [lo, hi].
double box_distance2(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  const double ex = std::max({lo.x - p.x, 0.0, p.x - hi.x});
  const double ey = std::max({lo.y - p.y, 0.0, p.y - hi.y});
  const double ez = std::max({lo.z - p.z, 0.0, p.z - hi.z});
  return ex * ex + ey * ey + ez * ez;
}

/// The fast path's tiles: kTile x kTile texels of one triangle share a candidate set.
constexpr int kTile = 8;

std::uint8_t quantise(double v) {
  const double c = v >= 0 ? std::min(v, 1.0) : 0.0;  // NaN fails v >= 0
  return static_cast<std::uint8_t>(static_cast<float>(c) * 255.f + 0.5f);
}

/// Fills the texels not in `filled` ring by ring (each the mean of its filled 8-neighbours,
/// rounded), `rings` times, then the rest with the mean of the covered texels.
void dilate(TextureImage& img, std::vector<std::uint8_t>& filled, int rings) {
  const int n = img.width;
  auto is_frontier = [&](int x, int y) {
    if (filled[static_cast<std::size_t>(y) * n + x]) return false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx >= 0 && yy >= 0 && xx < n && yy < n && filled[static_cast<std::size_t>(yy) * n + xx]) return true;
      }
    return false;
  };
  std::vector<std::int64_t> frontier;
  {
    std::vector<std::vector<std::int64_t>> rows(n);
#pragma omp parallel for schedule(static)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        if (is_frontier(x, y)) rows[y].push_back(static_cast<std::int64_t>(y) * n + x);
    for (auto& r : rows) frontier.insert(frontier.end(), r.begin(), r.end());
  }
  std::vector<std::array<std::uint8_t, 3>> value;
  std::vector<std::uint8_t> queued(filled.size(), 0);
  for (int ring = 0; ring < rings && !frontier.empty(); ++ring) {
    value.assign(frontier.size(), {0, 0, 0});
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < frontier.size(); ++i) {
      const int x = static_cast<int>(frontier[i] % n), y = static_cast<int>(frontier[i] / n);
      int sum[3] = {0, 0, 0}, count = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= n || yy >= n) continue;
          const std::size_t j = static_cast<std::size_t>(yy) * n + xx;
          if (!filled[j]) continue;
          for (int c = 0; c < 3; ++c) sum[c] += img.texels[j][c];
          ++count;
        }
      for (int c = 0; c < 3; ++c) value[i][c] = static_cast<std::uint8_t>((2 * sum[c] + count) / (2 * count));
    }
    for (std::size_t i = 0; i < frontier.size(); ++i) {
      img.texels[frontier[i]] = value[i];
      filled[frontier[i]] = 1;
    }
    std::vector<std::int64_t> next;
    for (const std::int64_t t : frontier) {
      const int x = static_cast<int>(t % n), y = static_cast<int>(t / n);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= n || yy >= n) continue;
          const std::int64_t j = static_cast<std::int64_t>(yy) * n + xx;
          if (!filled[j] && !queued[j]) queued[j] = 1, next.push_back(j);
        }
    }
    std::sort(next.begin(), next.end());
    for (const std::int64_t j : next) queued[j] = 0;
    frontier = std::move(next);
  }
}

}  // namespace

TextureImage bake_texture(const TriMesh& mesh, const CornerUVs& uvs, const TriMesh& surface, const FaceSignal& colours,
                          const BakeOptions& options, BakeReport* report) {
  const auto t_start = std::chrono::steady_clock::now();
  check_texture_size(options.size);
  if (options.gutter_texels < 0) throw InvalidArgument("bake_texture: gutter_texels must be >= 0");
  if (mesh.faces.empty()) throw InvalidArgument("bake_texture: the mesh has no faces");
  if (uvs.size() != mesh.faces.size())
    throw InvalidArgument("bake_texture: " + std::to_string(uvs.size()) + " UV triples for " +
                          std::to_string(mesh.faces.size()) + " faces");
  for (const auto& f : uvs)
    for (const UV& uv : f)
      if (!std::isfinite(uv[0]) || !std::isfinite(uv[1]))
        throw InvalidArgument("bake_texture: a texture coordinate is NaN or infinite");
  const std::vector<RGB> vcol = vertex_colours_from_faces(surface, colours);  // checks the sizes
  if (surface.faces.empty()) throw InvalidArgument("ClosestPointLocator: the mesh has no faces");
  // CGAL's tree build is serial: it runs beside the (parallel) owner and overlap passes,
  // which do not need it. The result does not depend on the overlap.
  std::future<std::unique_ptr<ClosestPointLocator>> building =
      std::async(std::launch::async, [&surface] { return std::make_unique<ClosestPointLocator>(surface); });

  const int n = options.size;
  const std::size_t texels = static_cast<std::size_t>(n) * n;
  BakeReport rep;
  std::vector<UvTriangle> tris(mesh.faces.size());
  for (std::size_t f = 0; f < tris.size(); ++f) {
    tris[f] = uv_triangle(uvs[f], n);
    if (!(std::fabs(tris[f].area2) > 1e-12)) ++rep.degenerate_uv_faces;
  }

  // 1. Owners: every face offers itself to the texels it touches.
  std::unique_ptr<std::atomic<std::uint64_t>[]> owner(new std::atomic<std::uint64_t>[texels]);
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < static_cast<std::int64_t>(texels); ++i) owner[i].store(kNoOwner, std::memory_order_relaxed);
  const Index nf = mesh.num_faces();
#pragma omp parallel for schedule(dynamic, 64)
  for (Index f = 0; f < nf; ++f) {
    const UvTriangle& t = tris[f];
    if (!(std::fabs(t.area2) > 1e-12)) continue;
    for_texels_near(t, n, kReach, [&](int x, int y, const Vec3& c) {
      double d = 0;
      texel_bary(t, c, &d);
      if (d > kReach) return;
      const std::uint64_t key = (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(static_cast<float>(d))) << 32) |
                                static_cast<std::uint32_t>(f);
      std::atomic<std::uint64_t>& o = owner[static_cast<std::size_t>(y) * n + x];
      std::uint64_t cur = o.load(std::memory_order_relaxed);
      while (key < cur && !o.compare_exchange_weak(cur, key, std::memory_order_relaxed)) {
      }
    });
  }

  // 2. Overlaps: texel centres strictly inside a face that does not own them, when the owner
  //    contains them too (two islands on the same texels).
  std::unique_ptr<std::atomic<std::uint8_t>[]> overlap(new std::atomic<std::uint8_t>[texels]);
#pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < static_cast<std::int64_t>(texels); ++i) overlap[i].store(0, std::memory_order_relaxed);
#pragma omp parallel for schedule(dynamic, 64)
  for (Index f = 0; f < nf; ++f) {
    const UvTriangle& t = tris[f];
    if (!(std::fabs(t.area2) > 1e-12)) continue;
    for_texels_near(t, n, 0.0, [&](int x, int y, const Vec3& c) {
      const double eps = 1e-9;
      const auto e = [](const Vec3& a, const Vec3& b, const Vec3& p) { return (b.x - a.x) * (p.y - a.y) - (p.x - a.x) * (b.y - a.y); };
      const double w0 = e(t.p[1], t.p[2], c) / t.area2, w1 = e(t.p[2], t.p[0], c) / t.area2, w2 = e(t.p[0], t.p[1], c) / t.area2;
      if (!(w0 > eps && w1 > eps && w2 > eps)) return;
      const std::size_t i = static_cast<std::size_t>(y) * n + x;
      const std::uint64_t o = owner[i].load(std::memory_order_relaxed);
      if ((o >> 32) == 0 && static_cast<Index>(o & 0xffffffffu) != f) overlap[i].store(1, std::memory_order_relaxed);
    });
  }

  // 3. Each owned texel: its surface point, the closest synthesis point, the smooth colour.
  const std::unique_ptr<ClosestPointLocator> locator_ptr = building.get();
  const ClosestPointLocator& locator = *locator_ptr;
  TextureImage img;
  img.width = img.height = n;
  img.texels.assign(texels, {0, 0, 0});
  std::vector<std::uint8_t> filled(texels, 0);
  double max_d = 0;
  std::int64_t covered = 0, overlapping = 0;
  const auto shade = [&](std::size_t i, const Vec3& p, const SurfacePoint& s) {
    const auto& sv = surface.faces[s.face];
    for (int c = 0; c < 3; ++c)
      img.texels[i][c] = quantise(s.bary[0] * vcol[sv[0]][c] + s.bary[1] * vcol[sv[1]][c] + s.bary[2] * vcol[sv[2]][c]);
    filled[i] = 1;
    return distance(p, s.point);
  };
  const auto surface_point = [&](Index f, int x, int y) {
    double d = 0;
    const std::array<double, 3> b = texel_bary(tris[f], Vec3{x + 0.5, y + 0.5, 0}, &d);
    const auto& fv = mesh.faces[f];
    return mesh.positions[fv[0]] * b[0] + mesh.positions[fv[1]] * b[1] + mesh.positions[fv[2]] * b[2];
  };
  if (options.reference) {
#pragma omp parallel for schedule(dynamic, 4) reduction(max : max_d) reduction(+ : covered, overlapping)
    for (int y = 0; y < n; ++y) {
      SurfacePoint hint;  // the chain of hints runs along one row: the same on any thread count
      for (int x = 0; x < n; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * n + x;
        const std::uint64_t o = owner[i].load(std::memory_order_relaxed);
        if (o == kNoOwner) continue;
        const Vec3 p = surface_point(static_cast<Index>(o & 0xffffffffu), x, y);
        const SurfacePoint s = locator.closest(p, &hint);
        hint = s;
        max_d = std::max(max_d, shade(i, p, s));
        ++covered;
        overlapping += overlap[i].load(std::memory_order_relaxed);
      }
    }
  } else {
#pragma omp parallel reduction(max : max_d) reduction(+ : covered, overlapping)
    {
      struct Texel {
        std::uint32_t tile;  // (y / kTile, x / kTile), row-major in the texture
        std::uint32_t i;     // texel index
        Vec3 p;              // its surface point
      };
      std::vector<Texel> mine;
      std::vector<Index> cand;
      struct Candidate {
        double lb;  // distance from the tile's centre to the face's bounding box
        Index face;
        Vec3 lo, hi, a, b, c;
      };
      std::vector<Candidate> cs;
      SurfacePoint tile_hint;
#pragma omp for schedule(dynamic, 16)
      for (Index f = 0; f < nf; ++f) {
        const UvTriangle& t = tris[f];
        if (!(std::fabs(t.area2) > 1e-12)) continue;
        mine.clear();
        for_texels_near(t, n, kReach, [&](int x, int y, const Vec3&) {
          const std::size_t i = static_cast<std::size_t>(y) * n + x;
          const std::uint64_t o = owner[i].load(std::memory_order_relaxed);
          if (o != kNoOwner && static_cast<Index>(o & 0xffffffffu) == f)
            mine.push_back({static_cast<std::uint32_t>((y / kTile) * (n / kTile) + x / kTile), static_cast<std::uint32_t>(i),
                            surface_point(f, x, y)});
        });
        std::stable_sort(mine.begin(), mine.end(), [](const Texel& u, const Texel& v) { return u.tile < v.tile; });
        tile_hint = SurfacePoint{};
        for (std::size_t t0 = 0, t1 = 0; t0 < mine.size(); t0 = t1) {
          t1 = t0;
          while (t1 < mine.size() && mine[t1].tile == mine[t0].tile) ++t1;
          // The tile's centre c and radius rad; every closest point of its texels lies within
          // R = d(c) + 2 rad of c (|q - p| <= d(c) + |p - c|).
          Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
          for (std::size_t k = t0; k < t1; ++k) {
            const Vec3& p = mine[k].p;
            lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
            hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
          }
          const Vec3 c = (lo + hi) * 0.5;
          double rad = 0;
          for (std::size_t k = t0; k < t1; ++k) rad = std::max(rad, distance(mine[k].p, c));
          const SurfacePoint sc = locator.closest(c, &tile_hint);
          tile_hint = sc;
          const double big_r = (distance(c, sc.point) + 2 * rad) * (1 + 1e-9) + 1e-300;
          cand.clear();
          locator.faces_in_box(c - Vec3{big_r, big_r, big_r}, c + Vec3{big_r, big_r, big_r}, cand);
          cs.clear();
          for (const Index g : cand) {
            const auto& gv = surface.faces[g];
            const Vec3 &a = surface.positions[gv[0]], &b = surface.positions[gv[1]], &cc = surface.positions[gv[2]];
            Candidate q{0, g, {std::min({a.x, b.x, cc.x}), std::min({a.y, b.y, cc.y}), std::min({a.z, b.z, cc.z})},
                        {std::max({a.x, b.x, cc.x}), std::max({a.y, b.y, cc.y}), std::max({a.z, b.z, cc.z})}, a, b, cc};
            q.lb = std::sqrt(box_distance2(c, q.lo, q.hi));
            if (q.lb <= big_r) cs.push_back(q);
          }
          std::sort(cs.begin(), cs.end(), [](const Candidate& u, const Candidate& v) {
            return u.lb < v.lb || (u.lb == v.lb && u.face < v.face);
          });
          std::size_t prev = 0;
          for (std::size_t k = t0; k < t1; ++k) {
            const Vec3& p = mine[k].p;
            const double pc = distance(p, c);
            double best = INFINITY;  // squared
            std::size_t bj = 0;
            std::array<double, 3> bb{};
            const auto consider = [&](std::size_t j) {
              const Candidate& q = cs[j];
              const std::array<double, 3> w = closest_barycentric(p, q.a, q.b, q.c);
              const Vec3 x = q.a * w[0] + q.b * w[1] + q.c * w[2];
              const double d2 = dot(x - p, x - p);
              if (d2 < best || (d2 == best && q.face < cs[bj].face)) best = d2, bj = j, bb = w;
            };
            if (!cs.empty()) consider(prev);
            for (std::size_t j = 0; j < cs.size(); ++j) {
              const Candidate& q = cs[j];
              // Sorted by their distance from c: none further on can be closer to p.
              if (q.lb - pc > std::sqrt(best) * (1 + 1e-9)) break;
              if (j == prev || box_distance2(p, q.lo, q.hi) > best) continue;
              consider(j);
            }
            SurfacePoint s;
            if (cs.empty()) {  // cannot happen (the ball holds a closest point); stay exact anyway
              s = locator.closest(p);
            } else {
              prev = bj;
              s.face = cs[bj].face;
              s.bary = bb;
              s.point = cs[bj].a * bb[0] + cs[bj].b * bb[1] + cs[bj].c * bb[2];
            }
            max_d = std::max(max_d, shade(mine[k].i, p, s));
            ++covered;
            overlapping += overlap[mine[k].i].load(std::memory_order_relaxed);
          }
        }
      }
    }
  }
  owner.reset();
  overlap.reset();
  rep.covered_texels = covered;
  rep.overlapping_texels = overlapping;
  rep.max_distance = max_d;

  // 4. Gutters, then the background.
  dilate(img, filled, options.gutter_texels);
  std::array<std::int64_t, 3> sum{0, 0, 0};
  std::int64_t count = 0;
  for (std::size_t i = 0; i < texels; ++i)
    if (filled[i]) {
      for (int c = 0; c < 3; ++c) sum[c] += img.texels[i][c];
      ++count;
    }
  if (count > 0) {
    std::array<std::uint8_t, 3> mean;
    for (int c = 0; c < 3; ++c) mean[c] = static_cast<std::uint8_t>((2 * sum[c] + count) / (2 * count));
    for (std::size_t i = 0; i < texels; ++i)
      if (!filled[i]) img.texels[i] = mean;
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  if (report) *report = rep;
  return img;
}

std::string encode_png(const TextureImage& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.texels.size() != static_cast<std::size_t>(image.width) * image.height)
    throw InvalidArgument("encode_png: the texture is empty or its size does not match its texels");
  std::string out;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
  };
  if (!stbi_write_png_to_func(sink, &out, image.width, image.height, 3, image.texels.data(), 3 * image.width))
    throw IoError("encode_png: stb_image_write failed to encode a " + std::to_string(image.width) + " x " +
                  std::to_string(image.height) + " PNG");
  return out;
}

std::string encode_jpeg(const TextureImage& image, int quality) {
  if (quality < 1 || quality > 100)
    throw InvalidArgument("--texture-jpeg " + std::to_string(quality) + " is not a JPEG quality in [1, 100] (try 90)");
  if (image.width <= 0 || image.height <= 0 ||
      image.texels.size() != static_cast<std::size_t>(image.width) * image.height)
    throw InvalidArgument("encode_jpeg: the texture is empty or its size does not match its texels");
  std::string out;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
  };
  if (!stbi_write_jpg_to_func(sink, &out, image.width, image.height, 3, image.texels.data(), quality))
    throw IoError("encode_jpeg: stb_image_write failed to encode a " + std::to_string(image.width) + " x " +
                  std::to_string(image.height) + " JPEG");
  return out;
}

}  // namespace surftex
