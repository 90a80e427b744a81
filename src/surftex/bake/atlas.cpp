#include "surftex/bake/atlas.h"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <chrono>
#include <cmath>
#include <numbers>
#include <queue>
#include <exception>
#include <string>

#include "surftex/bake/atlas_detail.h"
#include "surftex/bake/closest_point.h"
#include "surftex/core/error.h"

namespace surftex {

namespace {

using P2 = std::array<double, 2>;

double signed_area2(const P2& a, const P2& b, const P2& c) {
  return (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
}

struct Chart {
  std::vector<Index> faces;
  std::vector<Index> vertices;            // local -> mesh vertex
  std::vector<std::array<Index, 3>> local;  // per face, local vertex ids
  std::vector<P2> uv;                     // per local vertex, 3-D units after scaling
  Vec3 normal;                            // area-weighted mean
  double area3 = 0;
  double width = 0, height = 0;           // bounding box after turning (origin at its corner)
};

/// Orthographic projection on the plane through the origin normal to n.
void project(const TriMesh& mesh, Chart& c) {
  Vec3 n = normalized(c.normal);
  if (n == Vec3{}) n = {0, 0, 1};
  const Vec3 axis = std::fabs(n.x) < 0.6 ? Vec3{1, 0, 0} : (std::fabs(n.y) < 0.6 ? Vec3{0, 1, 0} : Vec3{0, 0, 1});
  const Vec3 t1 = normalized(cross(n, axis)), t2 = cross(n, t1);
  c.uv.resize(c.vertices.size());
  for (std::size_t v = 0; v < c.vertices.size(); ++v) {
    const Vec3& p = mesh.positions[c.vertices[v]];
    c.uv[v] = {dot(p, t1), dot(p, t2)};
  }
}

/// +1 when every non-degenerate triangle is counter-clockwise, -1 when every one is clockwise,
/// 0 when they are mixed (a fold).
int orientation(const Chart& c) {
  int pos = 0, neg = 0;
  for (const auto& t : c.local) {
    const double a = signed_area2(c.uv[t[0]], c.uv[t[1]], c.uv[t[2]]);
    pos += a > 0, neg += a < 0;
  }
  return neg == 0 ? 1 : (pos == 0 ? -1 : 0);
}

double uv_area(const Chart& c) {
  double a = 0;
  for (const auto& t : c.local) a += std::fabs(signed_area2(c.uv[t[0]], c.uv[t[1]], c.uv[t[2]])) / 2;
  return a;
}

/// The convex hull of the chart's UVs: its area and perimeter.
void hull(const Chart& c, double& area, double& perimeter, double* diameter = nullptr) {
  area = perimeter = 0;
  if (diameter) *diameter = 0;
  std::vector<P2> p = c.uv;
  std::sort(p.begin(), p.end());
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return;
  std::vector<P2> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {  // Andrew's monotone chain
    while (k >= 2 && signed_area2(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && signed_area2(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = 1; i + 1 < k - 1; ++i) area += signed_area2(h[0], h[i], h[i + 1]) / 2;
  for (std::size_t i = 0; i + 1 < k; ++i) perimeter += std::hypot(h[i + 1][0] - h[i][0], h[i + 1][1] - h[i][1]);
  if (diameter)
    for (std::size_t i = 0; i + 1 < k; ++i)
      for (std::size_t j = i + 1; j + 1 < k; ++j) *diameter = std::max(*diameter, std::hypot(h[j][0] - h[i][0], h[j][1] - h[i][1]));
}

/// UV area / the area of the convex hull of the chart's UVs (1 for a convex chart; a curved
/// band, which wastes the room inside its bend, is far below).
double convexity(const Chart& c) {
  double a = 0, p = 0;
  hull(c, a, p);
  return a > 0 ? std::min(1.0, uv_area(c) / a) : 1.0;
}

/// Splits a chart in two: the two faces farthest apart (a double sweep of Dijkstra over the
/// face graph, edges weighted by centroid distances: for a curved band its two ends), then
/// every face to the nearer of them (ties to the first). Fails (false) unless both halves are
/// topological disks, as the flattening needs.
class ChartSplitter {
 public:
  explicit ChartSplitter(const TriMesh& mesh)
      : mesh_(mesh), conn_(mesh), mark_(mesh.faces.size(), 0), dist_(mesh.faces.size(), 0),
        label_(mesh.faces.size(), 0), centre_(mesh.faces.size()), vmark_(mesh.positions.size(), 0),
        vdeg_(mesh.positions.size(), 0), done_(mesh.faces.size(), 0) {
    for (Index f = 0; f < mesh.num_faces(); ++f)
      centre_[f] = (mesh.positions[mesh.faces[f][0]] + mesh.positions[mesh.faces[f][1]] + mesh.positions[mesh.faces[f][2]]) / 3.0;
  }

  const Connectivity& connectivity() const { return conn_; }

  bool split(const std::vector<Index>& faces, std::vector<Index>& a, std::vector<Index>& b) {
    ++stamp_;
    for (const Index f : faces) mark_[f] = stamp_;
    const Index f1 = sweep({faces[0]});
    const Index f2 = sweep({f1});
    if (f1 == f2) return false;
    sweep({f1, f2});
    a.clear(), b.clear();
    for (const Index f : faces) (label_[f] == 0 ? a : b).push_back(f);
    return !a.empty() && !b.empty() && is_disk(a) && is_disk(b);
  }

  /// Dijkstra from the seeds over the marked faces: dist_, label_ (the seed's index); returns
  /// the farthest face (the lowest index among equals).
  Index sweep(const std::vector<Index>& seeds) {
    using Item = std::pair<double, std::pair<int, Index>>;  // (distance, (label, face)): deterministic order
    std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
    ++stamp_dist_;
    for (std::size_t i = 0; i < seeds.size(); ++i) queue.push({0.0, {static_cast<int>(i), seeds[i]}});
    Index far = seeds[0];
    double far_d = -1;
    while (!queue.empty()) {
      const auto [d, lf] = queue.top();
      queue.pop();
      const Index f = lf.second;
      if (done_[f] == stamp_dist_) continue;
      done_[f] = stamp_dist_;
      dist_[f] = d, label_[f] = lf.first;
      if (d > far_d || (d == far_d && f < far)) far_d = d, far = f;
      for (int i = 0; i < 3; ++i) {
        const Index g = conn_.across(3 * f + i);
        if (g != kNone && mark_[g] == stamp_ && done_[g] != stamp_dist_)
          queue.push({d + distance(centre_[f], centre_[g]), {lf.first, g}});
      }
    }
    return far;
  }

  /// Edge-connected, Euler characteristic V - E + F = 1, and two boundary edges at every
  /// boundary vertex (no pinch): a disk.
  bool is_disk(const std::vector<Index>& faces) {
    ++stamp_;
    for (const Index f : faces) mark_[f] = stamp_;
    std::int64_t v = 0, e2 = 0;  // e2: twice the edges
    std::vector<Index> touched;
    for (const Index f : faces)
      for (int i = 0; i < 3; ++i) {
        const Index x = mesh_.faces[f][i];
        if (!vmark_[x]) vmark_[x] = 1, ++v, touched.push_back(x);
        const Index g = conn_.across(3 * f + i);
        if (g != kNone && mark_[g] == stamp_) {
          ++e2;
        } else {
          e2 += 2;
          ++vdeg_[x], ++vdeg_[mesh_.faces[f][(i + 1) % 3]];
        }
      }
    bool ok = v - e2 / 2 + static_cast<std::int64_t>(faces.size()) == 1;
    for (const Index x : touched) ok = ok && (vdeg_[x] == 0 || vdeg_[x] == 2), vmark_[x] = 0, vdeg_[x] = 0;
    if (!ok) return false;
    // Connected: Dijkstra from the first face reaches all.
    sweep({faces[0]});
    for (const Index f : faces)
      if (done_[f] != stamp_dist_) return false;
    return true;
  }

 private:
  const TriMesh& mesh_;
  Connectivity conn_;
  std::vector<Index> mark_;
  std::vector<double> dist_;
  std::vector<int> label_;
  std::vector<Vec3> centre_;
  std::vector<char> vmark_;
  std::vector<int> vdeg_;
  std::vector<Index> done_;
  Index stamp_ = 0, stamp_dist_ = 0;
};

/// The chart of `faces`: its local vertices and triangles, mean normal and 3-D area, and the
/// sub-mesh LSCM flattens. `local_of` (one entry per mesh vertex, all kNone) is left so.
Chart build_chart(const TriMesh& mesh, std::vector<Index> faces, std::vector<Index>& local_of, TriMesh& sub) {
  Chart c;
  c.faces = std::move(faces);
  sub = TriMesh{};
  for (const Index f : c.faces) {
    std::array<Index, 3> t;
    for (int i = 0; i < 3; ++i) {
      const Index v = mesh.faces[f][i];
      if (local_of[v] == kNone) {
        local_of[v] = static_cast<Index>(c.vertices.size());
        c.vertices.push_back(v);
        sub.positions.push_back(mesh.positions[v]);
      }
      t[i] = local_of[v];
    }
    c.local.push_back(t);
    sub.faces.push_back(t);
    c.normal += face_normal(mesh, f) * face_area(mesh, f);
    c.area3 += face_area(mesh, f);
  }
  for (const Index v : c.vertices) local_of[v] = kNone;
  return c;
}

/// LSCM, made counter-clockwise; false when it fails or folds a triangle.
bool flatten(const TriMesh& sub, Chart& c) {
  if (c.faces.size() <= 1 || !atlas_detail::flatten_lscm(sub, c.uv)) return false;
  const int o = orientation(c);
  if (o < 0)
    for (P2& p : c.uv) p[0] = -p[0];
  return o != 0 && uv_area(c) > 0;
}

/// The chart's own L2 stretch (Sander et al. 2001, normalised as l2_stretch()).
double chart_stretch(const TriMesh& mesh, const Chart& c) {
  double sum_a3 = 0, sum_a2 = 0, sum = 0;
  for (std::size_t j = 0; j < c.local.size(); ++j) {
    const auto& t = c.local[j];
    const P2 &a = c.uv[t[0]], &b = c.uv[t[1]], &d = c.uv[t[2]];
    const double a2 = signed_area2(a, b, d) / 2;
    if (!(std::fabs(a2) > 0)) continue;
    const Vec3& q1 = mesh.positions[c.vertices[t[0]]];
    const Vec3& q2 = mesh.positions[c.vertices[t[1]]];
    const Vec3& q3 = mesh.positions[c.vertices[t[2]]];
    const Vec3 ss = (q1 * (b[1] - d[1]) + q2 * (d[1] - a[1]) + q3 * (a[1] - b[1])) / (2 * a2);
    const Vec3 st = (q1 * (d[0] - b[0]) + q2 * (a[0] - d[0]) + q3 * (b[0] - a[0])) / (2 * a2);
    const double a3 = face_area(mesh, c.faces[j]);
    sum += a3 * (dot(ss, ss) + dot(st, st)) / 2;
    sum_a3 += a3, sum_a2 += std::fabs(a2);
  }
  return sum_a3 > 0 ? std::sqrt(sum / sum_a3) * std::sqrt(sum_a2 / sum_a3) : INFINITY;
}

/// True when two boundary edges of the flattened chart (edges with no neighbour in the chart)
/// that share no vertex cross or touch: with no folded triangle, a boundary that does not
/// cross itself makes the flattening one-to-one (no part of the chart overlaps another).
bool boundary_crosses(const Connectivity& conn, const std::vector<Index>& chart_of, Index id, const Chart& c) {
  std::vector<std::array<Index, 2>> e;
  for (std::size_t j = 0; j < c.faces.size(); ++j)
    for (int i = 0; i < 3; ++i) {
      const Index g = conn.across(3 * c.faces[j] + i);
      if (g == kNone || chart_of[g] != id) e.push_back({c.local[j][i], c.local[j][(i + 1) % 3]});
    }
  std::vector<std::array<double, 4>> box(e.size());
  for (std::size_t i = 0; i < e.size(); ++i) {
    const P2 &a = c.uv[e[i][0]], &b = c.uv[e[i][1]];
    box[i] = {std::min(a[0], b[0]), std::max(a[0], b[0]), std::min(a[1], b[1]), std::max(a[1], b[1])};
  }
  std::vector<std::size_t> order(e.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return box[x][0] < box[y][0]; });
  for (std::size_t ii = 0; ii < order.size(); ++ii) {
    const std::size_t i = order[ii];
    for (std::size_t jj = ii + 1; jj < order.size() && box[order[jj]][0] <= box[i][1]; ++jj) {
      const std::size_t j = order[jj];
      if (box[j][2] > box[i][3] || box[j][3] < box[i][2]) continue;
      if (e[i][0] == e[j][0] || e[i][0] == e[j][1] || e[i][1] == e[j][0] || e[i][1] == e[j][1]) continue;
      const P2 &p = c.uv[e[i][0]], &q = c.uv[e[i][1]], &r = c.uv[e[j][0]], &s = c.uv[e[j][1]];
      const double d1 = signed_area2(p, q, r), d2 = signed_area2(p, q, s);
      const double d3 = signed_area2(r, s, p), d4 = signed_area2(r, s, q);
      if ((d1 > 0) != (d2 > 0) && (d3 > 0) != (d4 > 0)) return true;
      if (d1 == 0 || d2 == 0 || d3 == 0 || d4 == 0) return true;  // touching or collinear: reject too
    }
  }
  return false;
}

/// Chart merging (the atlas's step 1b). Every chart costs a gutter around its boundary, which
/// at small textures eats much of the square; the normal cone alone keeps charts smaller than
/// the stretch needs. So neighbouring charts are merged while the union stays a topological
/// disk that LSCM flattens without a fold and without its boundary crossing itself, with L2
/// stretch at most max_stretch, and (with split_min_faces faces or more) convex enough not to
/// be split again (step 2b). Pairs are tried in order of the share of the smaller chart's
/// boundary that the merge removes (largest first: small charts are absorbed first), each
/// chart once per round, rounds repeated until none merges. Ids are renumbered in order of
/// their first face.
Index merge_charts(const TriMesh& mesh, ChartSplitter& splitter, const AtlasOptions& o, double max_side,
                   std::vector<Index>& chart, Index& nc) {
  const Connectivity& conn = splitter.connectivity();
  const Index nf = mesh.num_faces();
  std::vector<Index> local_of(mesh.positions.size(), kNone);
  // A chart's cost: the area its padded footprint takes in the atlas, estimated as its convex
  // hull (charts scaled to their 3-D area) grown by the padding p (step 3: half the gutter,
  // plus the cells' rounding), in 3-D units at the scale k that covers about 60 % of the
  // square. A merge is taken only when the union costs less than its two parts: small
  // textures (wide gutters in 3-D units) merge more than large ones.
  double total3 = 0;
  for (Index f = 0; f < nf; ++f) total3 += face_area(mesh, f);
  const double n = o.texture_size, cell = std::max(1.0, n / 512);  // a packing cell (step 3), at least a texel
  const double pad = ((o.gutter_texels + 1.5) / 2 + 1.2 * cell) / (n * std::sqrt(0.6 / std::max(total3, 1e-300)));
  const double max_diameter = max_side * std::sqrt(total3 / 0.6);
  const auto cost = [&](const std::vector<Index>& faces, double& out) {
    TriMesh sub;
    Chart c = build_chart(mesh, faces, local_of, sub);
    if (c.faces.size() == 1) project(mesh, c);  // exact
    else if (!flatten(sub, c) || chart_stretch(mesh, c) > o.merge_max_stretch) return false;
    if (static_cast<Index>(c.faces.size()) >= o.split_min_faces && convexity(c) < o.merge_min_convexity) return false;
    const double s = c.area3 / uv_area(c);
    double a = 0, p = 0, d = 0;
    hull(c, a, p, &d);
    if (d * std::sqrt(s) > max_diameter && c.faces.size() > 1) return false;
    out = a * s + p * std::sqrt(s) * pad + std::numbers::pi * pad * pad;
    return true;
  };
  std::vector<double> price(nc, -1);  // -1: not flattened yet, -2: cannot merge
  Index merged = 0;
  for (int round = 0; round < 16; ++round) {
    std::vector<std::vector<Index>> faces(nc);
    std::vector<double> perimeter(nc, 0);
    for (Index f = 0; f < nf; ++f) faces[chart[f]].push_back(f);
    std::vector<std::pair<std::pair<Index, Index>, double>> shared;
    for (Index f = 0; f < nf; ++f)
      for (int i = 0; i < 3; ++i) {
        const Index g = conn.across(3 * f + i);
        const double len = distance(mesh.positions[mesh.faces[f][i]], mesh.positions[mesh.faces[f][(i + 1) % 3]]);
        if (g == kNone || chart[g] != chart[f]) perimeter[chart[f]] += len;
        if (g != kNone && chart[g] != chart[f] && f < g)
          shared.push_back({{std::min(chart[f], chart[g]), std::max(chart[f], chart[g])}, len});
      }
    std::sort(shared.begin(), shared.end());
    std::vector<std::pair<double, std::pair<Index, Index>>> pairs;
    for (std::size_t i = 0; i < shared.size();) {
      double len = 0;
      std::size_t j = i;
      for (; j < shared.size() && shared[j].first == shared[i].first; ++j) len += shared[j].second;
      const auto [a, b] = shared[i].first;
      pairs.push_back({-len / std::max(1e-300, std::min(perimeter[a], perimeter[b])), {a, b}});
      i = j;
    }
    std::sort(pairs.begin(), pairs.end());
    std::vector<char> touched(nc, 0);
    bool any = false;
    for (const auto& [score, ab] : pairs) {
      const auto [a, b] = ab;
      if (touched[a] || touched[b]) continue;
      for (const Index x : {a, b})
        if (price[x] == -1 && !cost(faces[x], price[x])) price[x] = -2;
      if (price[a] < 0 || price[b] < 0) continue;
      std::vector<Index> u = faces[a];
      u.insert(u.end(), faces[b].begin(), faces[b].end());
      std::sort(u.begin(), u.end());
      if (!splitter.is_disk(u)) continue;
      double pu = 0;
      if (!cost(u, pu) || pu >= price[a] + price[b]) continue;
      TriMesh sub;
      Chart c = build_chart(mesh, u, local_of, sub);
      flatten(sub, c);
      for (const Index f : faces[b]) chart[f] = a;
      if (boundary_crosses(conn, chart, a, c)) {
        for (const Index f : faces[b]) chart[f] = b;
        continue;
      }
      faces[a] = std::move(u), faces[b].clear();
      price[a] = pu;
      touched[a] = touched[b] = 1;
      any = true;
      ++merged;
    }
    std::vector<Index> id(nc, kNone);
    Index next = 0;
    for (Index f = 0; f < nf; ++f) {
      if (id[chart[f]] == kNone) id[chart[f]] = next++;
      chart[f] = id[chart[f]];
    }
    std::vector<double> renumbered(next);
    for (Index x = 0; x < nc; ++x)
      if (id[x] != kNone) renumbered[id[x]] = price[x];
    price = std::move(renumbered);
    nc = next;
    if (!any) break;
  }
  return merged;
}

struct Placement {
  int x = 0, y = 0;  // the profile's origin, in cells
  int turn = 0;      // quarter turns (counter-clockwise) applied to the chart
};

/// The chart turned by `turns` eighth turns counter-clockwise (odd ones about its bounding
/// box's centre, even ones exactly: quarter turns), back in [0, w] x [0, h].
Chart turned(const Chart& c, int turns) {
  Chart t = c;
  if (turns % 2) {
    const double h = std::numbers::sqrt2 / 2;
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (P2& p : t.uv) {
      p = {h * (p[0] - p[1]), h * (p[0] + p[1])};
      for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
    }
    for (P2& p : t.uv) p = {p[0] - lo[0], p[1] - lo[1]};
    t.width = hi[0] - lo[0], t.height = hi[1] - lo[1];
  }
  for (int q = 0; q < turns / 2; ++q) {
    for (P2& p : t.uv) p = {t.height - p[1], p[0]};
    std::swap(t.width, t.height);
  }
  return t;
}

/// A chart's padded footprint as a bitmap: the cells (of `cell` texels, at `k` texels per
/// unit) whose centre lies within `reach` cells of it, rows of 64-bit words, bit x of row y
/// the cell (x, y) from the footprint's origin (the chart's corner minus ceil(reach) cells).
struct Mask {
  int width = 0, height = 0, words = 0;
  std::vector<std::uint64_t> bits;  // height * words
  std::int64_t cells = 0;
};

Mask chart_mask(const Chart& c, double k, double cell, double reach) {
  Mask m;
  const double s = k / cell;
  const int r = static_cast<int>(std::ceil(reach));
  m.width = static_cast<int>(std::ceil(c.width * s)) + 2 * r + 1;
  m.height = static_cast<int>(std::ceil(c.height * s)) + 2 * r + 1;
  m.words = (m.width + 63) / 64;
  m.bits.assign(static_cast<std::size_t>(m.height) * m.words, 0);
  for (const auto& t : c.local) {
    Vec3 p[3];
    double lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
    for (int i = 0; i < 3; ++i) {
      p[i] = {c.uv[t[i]][0] * s + r, c.uv[t[i]][1] * s + r, 0};
      lx = std::min(lx, p[i].x), hx = std::max(hx, p[i].x), ly = std::min(ly, p[i].y), hy = std::max(hy, p[i].y);
    }
    const int x0 = std::max(0, static_cast<int>(std::floor(lx - reach))), x1 = std::min(m.width - 1, static_cast<int>(hx + reach));
    const int y0 = std::max(0, static_cast<int>(std::floor(ly - reach))), y1 = std::min(m.height - 1, static_cast<int>(hy + reach));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        std::uint64_t& w = m.bits[static_cast<std::size_t>(y) * m.words + x / 64];
        const std::uint64_t bit = std::uint64_t{1} << (x % 64);
        if (w & bit) continue;
        const Vec3 q{x + 0.5, y + 0.5, 0};
        const auto b = closest_barycentric(q, p[0], p[1], p[2]);
        if (distance(q, p[0] * b[0] + p[1] * b[1] + p[2] * b[2]) <= reach) w |= bit;
      }
  }
  for (const std::uint64_t w : m.bits) m.cells += std::popcount(w);
  return m;
}

constexpr int kTurns = 4;  // orientations tried per chart (8, eighth turns, gained nothing measurable)
using Masks = std::array<Mask, kTurns>;

/// The kTurns turns' footprints of every chart; false when one is wider than the grid.
bool chart_masks(const std::vector<Chart>& charts, double k, double cell, double reach, int grid,
                 std::vector<Masks>& masks) {
  masks.assign(charts.size(), {});
  for (std::size_t i = 0; i < charts.size(); ++i)
    for (int q = 0; q < kTurns; ++q) {
      masks[i][q] = chart_mask(q == 0 ? charts[i] : turned(charts[i], 8 / kTurns * q), k, cell, reach);
      if (masks[i][q].width > grid || masks[i][q].height > grid) return false;
    }
  return true;
}

/// The orders bitmap_pack sorts the charts by (largest first): footprint cells, longest side,
/// bounding box area, shortest side, half perimeter. The first that packs is taken.
constexpr int kOrders[] = {0, 1, 2, 3, 4};

/// Bottom-left-fill packing on an occupancy bitmap (the footprints' exact shapes, so charts
/// nest into each other's concavities and holes, which a horizon cannot): charts, largest
/// first by `order` (kOrders), each at the lowest row, then the leftmost column, where its
/// footprint (any of four quarter turns) meets no occupied cell. False when one does not fit.
bool bitmap_pack(const std::vector<Masks>& masks, int grid, int mode, std::vector<Placement>& place) {
  std::vector<std::size_t> order(masks.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  const auto key = [&](std::size_t i) {
    const Mask& m = masks[i][0];
    switch (mode) {
      case 1: return static_cast<std::int64_t>(std::max(m.width, m.height));
      case 2: return static_cast<std::int64_t>(m.width) * m.height;
      case 3: return static_cast<std::int64_t>(std::min(m.width, m.height));
      case 4: return static_cast<std::int64_t>(m.width + m.height);
      default: return m.cells;
    }
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key(a) > key(b); });
  const int gw = (grid + 63) / 64 + 1;  // one spare word: shifted masks spill into it
  std::vector<std::uint64_t> occ(static_cast<std::size_t>(grid) * gw, 0);
  std::vector<int> first_free(grid, 0);  // per row: no free cell left of this column
  std::vector<std::uint64_t> row;
  const auto shifted = [&](const Mask& m, int y, int sh, std::vector<std::uint64_t>& out) {
    out.assign(m.words + 1, 0);
    for (int j = 0; j < m.words; ++j) {
      const std::uint64_t w = m.bits[static_cast<std::size_t>(y) * m.words + j];
      out[j] |= w << sh;
      if (sh) out[j + 1] |= w >> (64 - sh);
    }
  };
  // 0 when the footprint fits at (x, y); otherwise how far right it must move at least before
  // it can: at the first collision (row r, occupied cell c, footprint bit p = c - x) the
  // footprint's run of set bits of row r through p, [p - d + 1, ...], keeps meeting the
  // occupied run [c, c1] of that row until its left end passes c1: the skip is c1 - c + d.
  // Skipping by it visits every x that can fit: the same places as trying each x, faster.
  const auto probe = [&](const Mask& m, int x, int y) -> int {
    const int w0 = x / 64, sh = x % 64;
    for (int r = 0; r < m.height; ++r) {
      const std::uint64_t* o = &occ[static_cast<std::size_t>(y + r) * gw + w0];
      const std::uint64_t* b = &m.bits[static_cast<std::size_t>(r) * m.words];
      std::uint64_t carry = 0;
      for (int j = 0; j <= m.words; ++j) {
        const std::uint64_t v = j < m.words ? (b[j] << sh) | carry : carry;
        const std::uint64_t hit = v & o[j];
        if (hit) {
          const int c = (w0 + j) * 64 + 63 - std::countl_zero(hit);
          // The occupied run from c on: the footprint's run must pass all of it.
          const std::uint64_t* orow = &occ[static_cast<std::size_t>(y + r) * gw];
          int d = 0;
          for (int q = c; q < grid;) {
            const int ones = std::countr_one(orow[q / 64] >> (q % 64));
            d += ones, q += ones;
            if (ones == 0 || q % 64) break;
          }
          d -= 1;  // c itself is counted below
          int p = c - x;
          while (p >= 0) {
            const int bit = p % 64;
            const int ones = std::countl_one(b[p / 64] << (63 - bit));  // bits bit, bit - 1, ... set
            d += ones, p -= ones;
            if (ones < bit + 1) break;
          }
          return d;
        }
        if (j < m.words) carry = sh ? b[j] >> (64 - sh) : 0;
      }
    }
    return 0;
  };
  place.assign(masks.size(), {});
  for (const std::size_t i : order) {
    int best_y = grid, best_x = grid, best_q = -1;
    for (int q = 0; q < kTurns; ++q) {
      const Mask& m = masks[i][q];
      for (int y = 0; y + m.height <= grid && y <= best_y; ++y) {
        int x = grid;
        for (int r = 0; r < m.height; ++r) x = std::min(x, first_free[y + r]);
        bool found = false;
        for (x = std::max(0, x - m.width); x + m.width <= grid;) {
          const int d = probe(m, x, y);
          if (d == 0) {
            found = true;
            break;
          }
          x += d;
        }
        if (found) {
          if (y < best_y || (y == best_y && x < best_x)) best_y = y, best_x = x, best_q = q;
          break;
        }
      }
    }
    if (best_q < 0) return false;
    const Mask& m = masks[i][best_q];
    for (int r = 0; r < m.height; ++r) {
      shifted(m, r, best_x % 64, row);
      std::uint64_t* o = &occ[static_cast<std::size_t>(best_y + r) * gw + best_x / 64];
      for (std::size_t j = 0; j < row.size(); ++j) o[j] |= row[j];
      int& ff = first_free[best_y + r];
      while (ff < grid && (occ[static_cast<std::size_t>(best_y + r) * gw + ff / 64] >> (ff % 64) & 1)) ++ff;
    }
    place[i] = {best_x, best_y, best_q};
  }
  return true;
}

/// Chart boundary smoothing. Region growing on a regular grid leaves teeth: single faces, or
/// strips one face wide, that stick out of one chart into another, each with its own gutter in
/// the atlas. A face with two of its edges on another chart B moves to B while its normal is
/// within the cone of B's mean normal and both charts stay disks: B takes it along two edges
/// (which keeps a disk a disk), and its own chart A loses it only as an ear (one edge on A,
/// its third vertex on no other face of A) or when it is all of A. Repeated until nothing
/// moves (at most 8 sweeps); empty charts are dropped and the ids renumbered in order of
/// their first face.
void smooth_chart_boundaries(const TriMesh& mesh, const Connectivity& conn, const std::vector<Vec3>& normal,
                             const std::vector<double>& area, double cos_max, std::vector<Index>& chart, Index& charts) {
  const Index nf = mesh.num_faces();
  std::vector<Vec3> mean(charts, Vec3{});
  std::vector<Index> size(charts, 0);
  for (Index f = 0; f < nf; ++f) mean[chart[f]] += normal[f] * area[f], ++size[chart[f]];
  // Faces around each vertex (CSR).
  std::vector<Index> start(mesh.positions.size() + 1, 0), around(3 * static_cast<std::size_t>(nf));
  for (const auto& t : mesh.faces)
    for (const Index v : t) ++start[v + 1];
  for (std::size_t v = 0; v + 1 < start.size(); ++v) start[v + 1] += start[v];
  {
    std::vector<Index> fill(start.begin(), start.end() - 1);
    for (Index f = 0; f < nf; ++f)
      for (const Index v : mesh.faces[f]) around[fill[v]++] = f;
  }
  for (int sweep = 0; sweep < 8; ++sweep) {
    bool moved = false;
    for (Index f = 0; f < nf; ++f) {
      const Index a = chart[f];
      Index nb[3];
      int in_a = 0, edge_a = -1;
      for (int i = 0; i < 3; ++i) {
        nb[i] = conn.across(3 * f + i);
        nb[i] = nb[i] == kNone ? kNone : chart[nb[i]];
        if (nb[i] == a) ++in_a, edge_a = i;
      }
      if (in_a > 1) continue;
      Index b = kNone;
      for (int i = 0; i < 3 && b == kNone; ++i)
        for (int j = i + 1; j < 3; ++j)
          if (nb[i] != kNone && nb[i] != a && nb[i] == nb[j]) b = nb[i];
      // Exactly two: a face with all three edges on B would close B (a small closed part).
      if (b == kNone || (nb[0] == b) + (nb[1] == b) + (nb[2] == b) != 2) continue;
      const Vec3 m = normalized(mean[b]);
      if (normal[f] != Vec3{} && m != Vec3{} && dot(normal[f], m) < cos_max) continue;
      if (in_a == 1) {
        const Index u = mesh.faces[f][(edge_a + 2) % 3];  // the corner off the edge on A
        bool ear = true;
        for (Index k = start[u]; k < start[u + 1] && ear; ++k) ear = around[k] == f || chart[around[k]] != a;
        if (!ear) continue;
      } else if (size[a] != 1) {
        continue;
      }
      chart[f] = b;
      mean[a] -= normal[f] * area[f], --size[a];
      mean[b] += normal[f] * area[f], ++size[b];
      moved = true;
    }
    if (!moved) break;
  }
  std::vector<Index> id(charts, kNone);
  Index next = 0;
  for (Index f = 0; f < nf; ++f) {
    if (id[chart[f]] == kNone) id[chart[f]] = next++;
    chart[f] = id[chart[f]];
  }
  charts = next;
}

}  // namespace

std::vector<Index> segment_charts(const TriMesh& mesh, double max_normal_angle_deg, Index* count) {
  if (!(max_normal_angle_deg > 0 && max_normal_angle_deg < 90))
    throw InvalidArgument("segment_charts: the normal cone must be between 0 and 90 degrees");
  const Connectivity conn(mesh);
  const Index nf = mesh.num_faces();
  const double cos_max = std::cos(max_normal_angle_deg * std::numbers::pi / 180);
  std::vector<Vec3> normal(nf);
  std::vector<double> area(nf);
  for (Index f = 0; f < nf; ++f) normal[f] = face_normal(mesh, f), area[f] = face_area(mesh, f);
  std::vector<Index> chart(nf, kNone), vertex_chart(mesh.positions.size(), kNone);
  Index charts = 0;
  using Item = std::pair<double, Index>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (Index seed = 0; seed < nf; ++seed) {
    if (chart[seed] != kNone) continue;
    const Index c = charts++;
    Vec3 mean{};
    auto join = [&](Index f) {
      chart[f] = c;
      mean += normal[f] * area[f];
      const Vec3 m = normalized(mean);
      for (int i = 0; i < 3; ++i) {
        vertex_chart[mesh.faces[f][i]] = c;
        const Index g = conn.across(3 * f + i);
        if (g != kNone && chart[g] == kNone) queue.push({1 - dot(normal[g], m), g});
      }
    };
    while (!queue.empty()) queue.pop();
    join(seed);
    while (!queue.empty()) {
      const Index g = queue.top().second;
      queue.pop();
      if (chart[g] != kNone) continue;
      const Vec3 m = normalized(mean);
      if (normal[g] != Vec3{} && m != Vec3{} && dot(normal[g], m) < cos_max) continue;
      // Disk test: along one edge with a new third vertex, or along two edges.
      int shared = 0, free_corner = -1;
      for (int i = 0; i < 3; ++i) {
        const Index h = conn.across(3 * g + i);
        if (h != kNone && chart[h] == c) ++shared;
        else free_corner = i;
      }
      (void)free_corner;
      bool ok = shared == 2;
      if (shared == 1) {
        for (int i = 0; i < 3; ++i) {
          const Index h = conn.across(3 * g + i);
          if (h != kNone && chart[h] == c) ok = vertex_chart[mesh.faces[g][(i + 2) % 3]] != c;  // the corner off edge i
        }
      }
      if (ok) join(g);
    }
  }
  smooth_chart_boundaries(mesh, conn, normal, area, cos_max, chart, charts);
  if (count) *count = charts;
  return chart;
}

namespace {

/// One layout (steps 1-3); `max_side` < 0: no merging (1b), else merged charts span at most
/// max_side times the side of the square they would fill at 60 % coverage.
CornerUVs make_layout(const TriMesh& mesh, const AtlasOptions& options, double max_side, AtlasReport* report,
                      std::vector<Index>* chart_of_face) {
  const auto t0 = std::chrono::steady_clock::now();
  if (mesh.faces.empty()) throw InvalidArgument("make_atlas: the mesh has no faces");
  if (options.texture_size < 16) throw InvalidArgument("make_atlas: texture_size must be at least 16");
  if (options.gutter_texels < 0) throw InvalidArgument("make_atlas: gutter_texels must be >= 0");
  Index nc = 0;
  std::vector<Index> chart_id = segment_charts(mesh, options.max_normal_angle_deg, &nc);
  AtlasReport rep;
  ChartSplitter splitter(mesh);

  // 2. Flatten each chart; split those far from convex (2b) and flatten the halves. With
  // merging (1b), this runs twice: the charts after splitting are merged, then flattened again.
  std::vector<Chart> charts;
  for (int pass = max_side >= 0 ? 0 : 1; pass < 2; ++pass) {
  if (pass == 1 && !charts.empty()) {
    std::sort(charts.begin(), charts.end(), [](const Chart& x, const Chart& y) { return x.faces[0] < y.faces[0]; });
    nc = static_cast<Index>(charts.size());
    for (Index ci = 0; ci < nc; ++ci)
      for (const Index f : charts[ci].faces) chart_id[f] = ci;
    charts.clear();
    const Index splits = rep.split_charts;  // the projections are counted again
    rep = AtlasReport{};
    rep.split_charts = splits;
    rep.merged_charts = merge_charts(mesh, splitter, options, max_side, chart_id, nc);
  }
  std::vector<Chart> work(nc);
  for (Index f = 0; f < mesh.num_faces(); ++f) work[chart_id[f]].faces.push_back(f);
  std::vector<Index> local_of(mesh.positions.size(), kNone);
  for (std::size_t w = 0; w < work.size(); ++w) {
    TriMesh sub;
    Chart c = build_chart(mesh, std::move(work[w].faces), local_of, sub);
    bool ok = flatten(sub, c);
    if (!ok) {
      project(mesh, c);
      ++rep.projected_charts;
      if (orientation(c) < 0) for (P2& p : c.uv) p[0] = -p[0];
    }
    // Same texel density everywhere: the chart's UV area becomes its 3-D area.
    const double a2 = uv_area(c);
    const double s = a2 > 0 && c.area3 > 0 ? std::sqrt(c.area3 / a2) : 1.0;
    for (P2& p : c.uv) p = {p[0] * s, p[1] * s};
    // 3. The turn with the smallest bounding box, lying flat (width >= height).
    double best = std::numeric_limits<double>::infinity(), best_angle = 0;
    for (int step = 0; step < 18; ++step) {
      const double a = step * 5.0 * std::numbers::pi / 180, ca = std::cos(a), sa = std::sin(a);
      double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
      for (const P2& p : c.uv) {
        const double q[2] = {ca * p[0] - sa * p[1], sa * p[0] + ca * p[1]};
        for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], q[k]), hi[k] = std::max(hi[k], q[k]);
      }
      const double box = (hi[0] - lo[0]) * (hi[1] - lo[1]);
      if (box < best * (1 - 1e-9)) best = box, best_angle = a;
    }
    double ca = std::cos(best_angle), sa = std::sin(best_angle);
    for (P2& p : c.uv) p = {ca * p[0] - sa * p[1], sa * p[0] + ca * p[1]};
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (const P2& p : c.uv)
      for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
    if (hi[1] - lo[1] > hi[0] - lo[0]) {  // a quarter turn (counter-clockwise keeps orientation)
      for (P2& p : c.uv) p = {-p[1], p[0]};
      lo[0] = INFINITY, lo[1] = INFINITY, hi[0] = -INFINITY, hi[1] = -INFINITY;
      for (const P2& p : c.uv)
        for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
    }
    for (P2& p : c.uv) p = {p[0] - lo[0], p[1] - lo[1]};
    c.width = hi[0] - lo[0];
    c.height = hi[1] - lo[1];
    std::vector<Index> a, b;
    if (static_cast<Index>(c.faces.size()) >= options.split_min_faces && convexity(c) < options.split_below_convexity &&
        splitter.split(c.faces, a, b)) {
      ++rep.split_charts;
      work.push_back({});
      work.back().faces = std::move(a);
      work.push_back({});
      work.back().faces = std::move(b);
      continue;
    }
    charts.push_back(std::move(c));
  }
  }
  // Charts in order of their first face; chart_id follows.
  std::sort(charts.begin(), charts.end(), [](const Chart& x, const Chart& y) { return x.faces[0] < y.faces[0]; });
  nc = static_cast<Index>(charts.size());
  rep.charts = nc;
  for (Index ci = 0; ci < nc; ++ci)
    for (const Index f : charts[ci].faces) chart_id[f] = ci;

  // 3. Pack at the largest density that fits. A chart's padded footprint is the set of cells
  // whose centre is within `reach` of it; disjoint footprints keep two charts' triangles at
  // least D = 2 (reach - half a cell's diagonal) = gutter + 1.5 texels apart (a point closer
  // to both would put its cell's centre in both footprints). The bake's conservative texel
  // footprints (centres within 0.7071 of a triangle, bake.h) grown by `gutter` / 2 texels each
  // then still do not meet (that needs D <= gutter + 1.4142): `gutter` texels lie between.
  const int n = options.texture_size;
  const int grid = 512;
  const double cell = static_cast<double>(n) / grid;  // texels per cell
  const double reach = ((options.gutter_texels + 1.5) / 2) / cell + 0.70711;
  double total3 = 0;
  for (const Chart& c : charts) total3 += c.area3;
  // Bisection on the scale k (texels per unit length): hi_k would cover the whole square;
  // most layouts fit at a quarter of it (lo_k), so 10 steps from there give k within 0.05 %.
  double hi_k = n / std::sqrt(std::max(total3, 1e-300)), lo_k = 0.5 * hi_k;
  std::vector<Placement> place, best_place;
  // Any order of the charts may pack tighter: the next is tried where one fails.
  std::vector<Masks> masks;
  const auto pack = [&](double k) {
    return chart_masks(charts, k, cell, reach, grid, masks) &&
           std::any_of(std::begin(kOrders), std::end(kOrders), [&](int order) { return bitmap_pack(masks, grid, order, place); });
  };
  if (pack(lo_k)) best_place = place;
  else hi_k = lo_k, lo_k = 0;  // many tiny charts (gutters dominate): search the whole range
  for (int it = 0; it < (lo_k > 0 ? 8 : 16); ++it) {
    const double k = 0.5 * (lo_k + hi_k);
    const bool ok = pack(k);
    if (ok) lo_k = k, best_place = place;
    else hi_k = k;
  }
  if (best_place.empty() || lo_k <= 0)
    throw InvalidArgument("make_atlas: " + std::to_string(nc) + " charts do not fit a " + std::to_string(n) +
                          " texture with their gutters; use a larger --texture-size");
  const double k = lo_k;
  const int r = static_cast<int>(std::ceil(reach));
  std::vector<std::array<P2, 3>> texel(mesh.faces.size());
  double lo2[2] = {INFINITY, INFINITY}, hi2[2] = {-INFINITY, -INFINITY};
  for (std::size_t ci = 0; ci < charts.size(); ++ci) {
    const Placement& b = best_place[ci];
    const Chart c = turned(charts[ci], 8 / kTurns * b.turn);
    for (std::size_t j = 0; j < c.faces.size(); ++j)
      for (int i = 0; i < 3; ++i) {
        const P2& p = c.uv[c.local[j][i]];
        // Cells and the chart both have y up, as v does.
        const P2 t = {(b.x + r) * cell + p[0] * k, (b.y + r) * cell + p[1] * k};
        texel[c.faces[j]][i] = t;
        for (int a = 0; a < 2; ++a) lo2[a] = std::min(lo2[a], t[a]), hi2[a] = std::max(hi2[a], t[a]);
      }
  }
  // The layout scaled about its lower corner until it reaches as close to the far edges as it
  // is to the near ones: a scale >= 1 only widens the gaps between charts, and the
  // bisection's last failure often leaves the top rows (or the right columns) empty. Each
  // axis has its own scale, the larger at most max_anisotropy times the smaller: every chart
  // keeps its area ratio (the density report is unchanged), a texel's footprint on the
  // surface differs by at most that factor between u and v, and an isometric layout's L2
  // stretch becomes sqrt((1 + 1 / 1.2^2) / 2) sqrt(1.2) = 1.0083 at 1.2.
  double sc[2];
  for (int a = 0; a < 2; ++a) sc[a] = hi2[a] > lo2[a] ? std::max(1.0, (n - 2 * lo2[a]) / (hi2[a] - lo2[a])) : 1.0;
  const double aniso = std::max(1.0, options.max_anisotropy);
  for (int a = 0; a < 2; ++a) sc[a] = std::min(sc[a], sc[1 - a] * aniso);
  CornerUVs uvs(mesh.faces.size());
  for (std::size_t f = 0; f < texel.size(); ++f)
    for (int i = 0; i < 3; ++i)
      uvs[f][i] = {static_cast<float>((lo2[0] + (texel[f][i][0] - lo2[0]) * sc[0]) / n),
                   static_cast<float>((lo2[1] + (texel[f][i][1] - lo2[1]) * sc[1]) / n)};

  // Report.
  double cover = 0, dsum = 0;
  int dn = 0;
  rep.density_min = INFINITY, rep.density_max = 0;
  std::vector<double> dens(nc, 0);
  for (Index ci = 0; ci < nc; ++ci) {
    double a2 = 0;
    for (const Index f : charts[ci].faces) {
      const auto& t = uvs[f];
      a2 += std::fabs(signed_area2({t[0][0], t[0][1]}, {t[1][0], t[1][1]}, {t[2][0], t[2][1]})) / 2;
    }
    cover += a2;
    if (charts[ci].area3 > 0) dens[ci] = std::sqrt(a2 / charts[ci].area3), dsum += dens[ci], ++dn;
  }
  const double dmean = dn ? dsum / dn : 1;
  for (Index ci = 0; ci < nc; ++ci)
    if (charts[ci].area3 > 0)
      rep.density_min = std::min(rep.density_min, dens[ci] / dmean), rep.density_max = std::max(rep.density_max, dens[ci] / dmean);
  rep.coverage = cover;
  rep.l2_stretch = l2_stretch(mesh, uvs);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = rep;
  if (chart_of_face) *chart_of_face = chart_id;
  return uvs;
}

}  // namespace

CornerUVs make_atlas(const TriMesh& mesh, const AtlasOptions& options, AtlasReport* report,
                     std::vector<Index>* chart_of_face) {
  const auto t0 = std::chrono::steady_clock::now();
  // Candidates: merged charts (1b) without and with a cap on their span (a few large charts
  // leave gaps a square cannot fill), or with merging off the charts as segmented. The
  // packing's coverage depends on the charts' shapes in ways no estimate predicts well, so
  // each is packed and the one that covers most is kept (the first among equals).
  std::vector<double> sides = {-1};
  if (options.merge_max_stretch > 0) sides = {1e9, 0.35};
  CornerUVs best;
  AtlasReport best_rep;
  std::vector<Index> best_chart;
  std::exception_ptr failure;
  for (const double side : sides) {
    AtlasOptions o = options;
    if (side >= 0) o.split_below_convexity = std::max(o.split_below_convexity, o.merge_min_convexity);
    AtlasReport rep;
    std::vector<Index> chart;
    CornerUVs uvs;
    try {
      uvs = make_layout(mesh, o, side, &rep, &chart);
    } catch (const InvalidArgument&) {  // bad options, or the charts do not fit
      if (!failure) failure = std::current_exception();
      continue;
    }
    if (best.empty() || rep.coverage > best_rep.coverage)
      best = std::move(uvs), best_rep = rep, best_chart = std::move(chart);
  }
  if (best.empty()) std::rethrow_exception(failure);
  best_rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = best_rep;
  if (chart_of_face) *chart_of_face = std::move(best_chart);
  return best;
}

double l2_stretch(const TriMesh& mesh, const CornerUVs& uvs) {
  if (uvs.size() != mesh.faces.size()) throw InvalidArgument("l2_stretch: one UV triple per face needed");
  double sum_a3 = 0, sum_a2 = 0, sum = 0;
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const auto& t = uvs[f];
    const double s1 = t[0][0], t1 = t[0][1], s2 = t[1][0], t2 = t[1][1], s3 = t[2][0], t3 = t[2][1];
    const double a2 = ((s2 - s1) * (t3 - t1) - (s3 - s1) * (t2 - t1)) / 2;  // signed UV area
    if (!(std::fabs(a2) > 0)) continue;
    const Vec3& q1 = mesh.positions[mesh.faces[f][0]];
    const Vec3& q2 = mesh.positions[mesh.faces[f][1]];
    const Vec3& q3 = mesh.positions[mesh.faces[f][2]];
    const Vec3 ss = (q1 * (t2 - t3) + q2 * (t3 - t1) + q3 * (t1 - t2)) / (2 * a2);
    const Vec3 st = (q1 * (s3 - s2) + q2 * (s1 - s3) + q3 * (s2 - s1)) / (2 * a2);
    const double a3 = face_area(mesh, f);
    sum += a3 * (dot(ss, ss) + dot(st, st)) / 2;
    sum_a3 += a3;
    sum_a2 += std::fabs(a2);
  }
  if (!(sum_a3 > 0)) return 0;
  return std::sqrt(sum / sum_a3) * std::sqrt(sum_a2 / sum_a3);
}

}  // namespace surftex
