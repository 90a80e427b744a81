#include "surftex/bake/atlas.h"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <chrono>
#include <cmath>
#include <numbers>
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

struct Placement {
  int x = 0, y = 0;  // the profile's origin, in cells
  int turn = 0;      // quarter turns (counter-clockwise) applied to the chart
};

/// The chart turned by `turns` quarter turns counter-clockwise, back in [0, w] x [0, h].
Chart turned(const Chart& c, int turns) {
  Chart t = c;
  for (int q = 0; q < turns; ++q) {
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

/// Bottom-left-fill packing on an occupancy bitmap (the footprints' exact shapes, so charts
/// nest into each other's concavities and holes, which a horizon cannot): charts, largest
/// footprint first (or longest side first: by_length), each at the lowest row, then the leftmost column, where its footprint
/// (any of four quarter turns) meets no occupied cell. False when one does not fit.
/// The four quarter turns' footprints of every chart; false when one is wider than the grid.
bool chart_masks(const std::vector<Chart>& charts, double k, double cell, double reach, int grid,
                 std::vector<std::array<Mask, 4>>& masks) {
  masks.assign(charts.size(), {});
  for (std::size_t i = 0; i < charts.size(); ++i)
    for (int q = 0; q < 4; ++q) {
      masks[i][q] = chart_mask(q == 0 ? charts[i] : turned(charts[i], q), k, cell, reach);
      if (masks[i][q].width > grid || masks[i][q].height > grid) return false;
    }
  return true;
}

bool bitmap_pack(const std::vector<std::array<Mask, 4>>& masks, int grid, bool by_length, std::vector<Placement>& place) {
  std::vector<std::size_t> order(masks.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  const auto key = [&](std::size_t i) {
    const Mask& m = masks[i][0];
    return by_length ? static_cast<std::int64_t>(std::max(m.width, m.height)) : m.cells;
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
  const auto fits = [&](const Mask& m, int x, int y) {
    const int w0 = x / 64, sh = x % 64;
    for (int r = 0; r < m.height; ++r) {
      const std::uint64_t* o = &occ[static_cast<std::size_t>(y + r) * gw + w0];
      const std::uint64_t* b = &m.bits[static_cast<std::size_t>(r) * m.words];
      std::uint64_t carry = 0;
      for (int j = 0; j < m.words; ++j) {
        const std::uint64_t v = (b[j] << sh) | carry;
        if (v & o[j]) return false;
        carry = sh ? b[j] >> (64 - sh) : 0;
      }
      if (carry & o[m.words]) return false;
    }
    return true;
  };
  place.assign(masks.size(), {});
  for (const std::size_t i : order) {
    int best_y = grid, best_x = grid, best_q = -1;
    for (int q = 0; q < 4; ++q) {
      const Mask& m = masks[i][q];
      for (int y = 0; y + m.height <= grid && y <= best_y; ++y) {
        int x = grid;
        for (int r = 0; r < m.height; ++r) x = std::min(x, first_free[y + r]);
        bool found = false;
        for (x = std::max(0, x - m.width); x + m.width <= grid; ++x)
          if (fits(m, x, y)) {
            found = true;
            break;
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
  std::vector<Index> queue;
  for (Index seed = 0; seed < nf; ++seed) {
    if (chart[seed] != kNone) continue;
    const Index c = charts++;
    Vec3 mean{};
    auto join = [&](Index f) {
      chart[f] = c;
      mean += normal[f] * area[f];
      for (int i = 0; i < 3; ++i) {
        vertex_chart[mesh.faces[f][i]] = c;
        const Index g = conn.across(3 * f + i);
        if (g != kNone && chart[g] == kNone) queue.push_back(g);
      }
    };
    queue.clear();
    join(seed);
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const Index g = queue[q];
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
  if (count) *count = charts;
  return chart;
}

CornerUVs make_atlas(const TriMesh& mesh, const AtlasOptions& options, AtlasReport* report,
                     std::vector<Index>* chart_of_face) {
  const auto t0 = std::chrono::steady_clock::now();
  if (mesh.faces.empty()) throw InvalidArgument("make_atlas: the mesh has no faces");
  if (options.texture_size < 16) throw InvalidArgument("make_atlas: texture_size must be at least 16");
  if (options.gutter_texels < 0) throw InvalidArgument("make_atlas: gutter_texels must be >= 0");
  Index nc = 0;
  const std::vector<Index> chart_id = segment_charts(mesh, options.max_normal_angle_deg, &nc);
  AtlasReport rep;
  rep.charts = nc;

  // 2. Flatten each chart.
  std::vector<Chart> charts(nc);
  for (Index f = 0; f < mesh.num_faces(); ++f) charts[chart_id[f]].faces.push_back(f);
  std::vector<Index> local_of(mesh.positions.size(), kNone);
  for (Chart& c : charts) {
    TriMesh sub;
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
    bool ok = c.faces.size() > 1 && atlas_detail::flatten_lscm(sub, c.uv);
    if (ok) {
      const int o = orientation(c);
      if (o < 0) for (P2& p : c.uv) p[0] = -p[0];
      ok = o != 0 && uv_area(c) > 0;
    }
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
  }

  // 3. Pack at the largest density that fits. A chart's padded footprint is the set of cells
  // whose centre is within `reach` of it; disjoint footprints keep two charts' triangles at
  // least D = 2 (reach - half a cell's diagonal) = gutter + 1.5 texels apart (a point closer
  // to both would put its cell's centre in both footprints). The bake's conservative texel
  // footprints (centres within 0.7071 of a triangle, bake.h) grown by `gutter` / 2 texels each
  // then still do not meet (that needs D <= gutter + 1.4142): `gutter` texels lie between.
  const int n = options.texture_size;
  const int grid = std::min(n, 512);
  const double cell = static_cast<double>(n) / grid;  // texels per cell
  const double reach = ((options.gutter_texels + 1.5) / 2) / cell + 0.70711;
  double total3 = 0;
  for (const Chart& c : charts) total3 += c.area3;
  // Bisection on the scale k (texels per unit length): hi_k would cover the whole square;
  // most layouts fit at a quarter of it (lo_k), so 10 steps from there give k within 0.05 %.
  double hi_k = n / std::sqrt(std::max(total3, 1e-300)), lo_k = 0.5 * hi_k;
  std::vector<Placement> place, best_place;
  // Either order of the charts may pack tighter: the second is tried where the first fails.
  std::vector<std::array<Mask, 4>> masks;
  const auto pack = [&](double k) {
    return chart_masks(charts, k, cell, reach, grid, masks) &&
           (bitmap_pack(masks, grid, false, place) || bitmap_pack(masks, grid, true, place));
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
  CornerUVs uvs(mesh.faces.size());
  for (std::size_t ci = 0; ci < charts.size(); ++ci) {
    const Placement& b = best_place[ci];
    const Chart c = turned(charts[ci], b.turn);
    for (std::size_t j = 0; j < c.faces.size(); ++j)
      for (int i = 0; i < 3; ++i) {
        const P2& p = c.uv[c.local[j][i]];
        // Cells and the chart both have y up, as v does.
        const double tx = (b.x + r) * cell + p[0] * k;
        const double ty = (b.y + r) * cell + p[1] * k;
        uvs[c.faces[j]][i] = {static_cast<float>(tx / n), static_cast<float>(ty / n)};
      }
  }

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
