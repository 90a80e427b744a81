#include "surftex/image/raster.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "surftex/core/error.h"

namespace surftex {

FaceSignal sample_image_onto_level(const Image& img, const HierarchyLevel& level) {
  if (img.empty()) throw InvalidArgument("cannot sample an empty image onto a grid");
  const Index nf = level.num_faces();
  FaceSignal out(nf);
  const double H = img.height;
  for (Index f = 0; f < nf; ++f) {
    const Vec3& c = level.centroid[f];
    out[f] = sample_bilinear(img, c.x, H - c.y);
  }
  return out;
}

namespace {

struct P2 {
  double x, y;
};

bool lex_less(const P2& a, const P2& b) { return a.x < b.x || (a.x == b.x && a.y < b.y); }

double orient(const P2& a, const P2& b, double px, double py) {
  return (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
}

// One directed edge a -> b of a counter-clockwise (y up) triangle.
struct Edge {
  P2 a, b;
  bool flip;      // endpoints stored in canonical (lexicographic) order, value negated
  bool top_left;  // left edge (going down) or top edge (horizontal, going left)

  Edge(P2 from, P2 to) {
    const double dx = to.x - from.x, dy = to.y - from.y;
    top_left = dy < 0 || (dy == 0 && dx < 0);
    flip = !lex_less(from, to);
    a = flip ? to : from;
    b = flip ? from : to;
  }
  // Exactly the negation of the same edge seen from the neighbouring face.
  bool covers(double px, double py) const {
    double e = orient(a, b, px, py);
    if (flip) e = -e;
    return e > 0 || (e == 0 && top_left);
  }
};

}  // namespace

Image rasterise_level(const HierarchyLevel& level, const FaceSignal& signal, int width, int height,
                      double x0, double y0, std::vector<std::uint8_t>* covered) {
  const Index nf = level.num_faces();
  if (static_cast<Index>(signal.size()) != nf)
    throw InvalidArgument("the signal has " + std::to_string(signal.size()) + " values for a level of " +
                          std::to_string(nf) + " faces");
  if (width < 1 || height < 1)
    throw InvalidArgument("a raster needs at least 1 x 1 pixels (got " + std::to_string(width) + " x " +
                          std::to_string(height) + ")");
  const std::size_t npix = static_cast<std::size_t>(width) * height;
  std::vector<Index> owner(npix, kNone);
  const double top = y0 + height;  // geometry y of the raster's upper border

  for (Index f = 0; f < nf; ++f) {
    const auto& tri = level.mesh.faces[f];
    P2 p[3];
    for (int i = 0; i < 3; ++i) {
      const Vec3& v = level.mesh.positions[tri[i]];
      p[i] = {v.x, v.y};
    }
    const double area2 = (p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[1].y - p[0].y) * (p[2].x - p[0].x);
    if (area2 == 0 || !std::isfinite(area2)) continue;
    if (area2 < 0) std::swap(p[1], p[2]);  // seen from -z: make it counter-clockwise in (x, y)
    const Edge e[3] = {Edge(p[0], p[1]), Edge(p[1], p[2]), Edge(p[2], p[0])};
    const double minx = std::min({p[0].x, p[1].x, p[2].x}), maxx = std::max({p[0].x, p[1].x, p[2].x});
    const double miny = std::min({p[0].y, p[1].y, p[2].y}), maxy = std::max({p[0].y, p[1].y, p[2].y});
    // Pixel centres: x = x0 + i + 0.5, y = top - j - 0.5.
    const double ilo = std::ceil(minx - x0 - 0.5), ihi = std::floor(maxx - x0 - 0.5);
    const double jlo = std::ceil(top - 0.5 - maxy), jhi = std::floor(top - 0.5 - miny);
    if (ihi < 0 || jhi < 0 || ilo > width - 1 || jlo > height - 1) continue;
    const int i0 = static_cast<int>(std::max(0.0, ilo)), i1 = static_cast<int>(std::min(width - 1.0, ihi));
    const int j0 = static_cast<int>(std::max(0.0, jlo)), j1 = static_cast<int>(std::min(height - 1.0, jhi));
    for (int j = j0; j <= j1; ++j) {
      const double py = top - j - 0.5;
      for (int i = i0; i <= i1; ++i) {
        Index& o = owner[static_cast<std::size_t>(j) * width + i];
        if (o != kNone) continue;
        const double px = x0 + i + 0.5;
        if (e[0].covers(px, py) && e[1].covers(px, py) && e[2].covers(px, py)) o = f;
      }
    }
  }

  Image out(width, height);
  std::vector<std::size_t> queue;
  queue.reserve(npix);
  for (std::size_t q = 0; q < npix; ++q)
    if (owner[q] != kNone) {
      out.pixels[q] = signal[owner[q]];
      queue.push_back(q);
    }
  if (queue.empty())
    throw InvalidArgument("no face of the level covers a pixel centre of the " + std::to_string(width) + " x " +
                          std::to_string(height) + " raster; check the window origin and size");
  if (covered) {
    covered->resize(npix);
    for (std::size_t q = 0; q < npix; ++q) (*covered)[q] = owner[q] != kNone ? 1 : 0;
  }
  // Breadth-first dilation: each uncovered pixel copies the pixel that reaches it first.
  std::vector<std::uint8_t> done(npix, 0);
  for (std::size_t q : queue) done[q] = 1;
  for (std::size_t h = 0; h < queue.size(); ++h) {
    const std::size_t q = queue[h];
    const int x = static_cast<int>(q % width), y = static_cast<int>(q / width);
    const int nx[4] = {x - 1, x + 1, x, x};
    const int ny[4] = {y, y, y - 1, y + 1};
    for (int k = 0; k < 4; ++k) {
      if (nx[k] < 0 || nx[k] >= width || ny[k] < 0 || ny[k] >= height) continue;
      const std::size_t r = static_cast<std::size_t>(ny[k]) * width + nx[k];
      if (done[r]) continue;
      done[r] = 1;
      out.pixels[r] = out.pixels[q];
      queue.push_back(r);
    }
  }
  return out;
}

Image rasterise_level_inverse(const HierarchyLevel& level, const FaceSignal& signal, int width, int height,
                              int max_iterations) {
  const Image start = rasterise_level(level, signal, width, height);  // (checks the arguments)
  // The resampling operator A: one row per face with its centroid on the window, the four
  // bilinear weights of sample_bilinear (image pixel coordinates: x, height - y).
  struct Row {
    std::size_t p[4];
    double w[4];
    Index face;
  };
  std::vector<Row> rows;
  const double W = width, H = height;
  for (Index f = 0; f < level.num_faces(); ++f) {
    const Vec3& c = level.centroid[f];
    const double x = c.x, y = H - c.y;
    if (!(x >= 0 && x <= W && y >= 0 && y <= H)) continue;
    const BilinearTaps t = bilinear_taps(width, height, x, y);
    auto at = [&](int i, int j) { return static_cast<std::size_t>(j) * width + i; };
    rows.push_back({{at(t.i0, t.j0), at(t.i1, t.j0), at(t.i0, t.j1), at(t.i1, t.j1)},
                    {(1 - t.fx) * (1 - t.fy), t.fx * (1 - t.fy), (1 - t.fx) * t.fy, t.fx * t.fy},
                    f});
  }
  if (rows.empty())
    throw InvalidArgument("no face centroid of the level lies on the " + std::to_string(width) + " x " +
                          std::to_string(height) + " raster; check the window");
  const std::size_t npix = static_cast<std::size_t>(width) * height, nr = rows.size();
  auto apply = [&](const std::vector<double>& x, std::vector<double>& y) {  // y = A x
    for (std::size_t r = 0; r < nr; ++r) {
      const Row& R = rows[r];
      y[r] = R.w[0] * x[R.p[0]] + R.w[1] * x[R.p[1]] + R.w[2] * x[R.p[2]] + R.w[3] * x[R.p[3]];
    }
  };
  auto apply_t = [&](const std::vector<double>& y, std::vector<double>& x) {  // x = A^T y
    std::fill(x.begin(), x.end(), 0.0);
    for (std::size_t r = 0; r < nr; ++r)
      for (int k = 0; k < 4; ++k) x[rows[r].p[k]] += rows[r].w[k] * y[r];
  };
  auto dot = [](const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0;
    for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
    return s;
  };
  Image out(width, height);
  std::vector<double> x(npix), s(npix), p(npix), res(nr), q(nr);
  for (int ch = 0; ch < 3; ++ch) {
    for (std::size_t i = 0; i < npix; ++i) x[i] = start.pixels[i][ch];
    // CGLS: r = b - A x, s = A^T r, p = s; per step q = A p, alpha = |s|^2 / |q|^2,
    // x += alpha p, r -= alpha q, s' = A^T r, beta = |s'|^2 / |s|^2, p = s' + beta p.
    apply(x, q);
    for (std::size_t r = 0; r < nr; ++r) res[r] = signal[rows[r].face][ch] - q[r];
    apply_t(res, s);
    p = s;
    double gamma = dot(s, s);
    const double stop = gamma * 1e-14;  // |A^T r| below 1e-7 of its start
    for (int it = 0; it < max_iterations && gamma > stop && gamma > 0; ++it) {
      apply(p, q);
      const double qq = dot(q, q);
      if (!(qq > 0)) break;
      const double alpha = gamma / qq;
      for (std::size_t i = 0; i < npix; ++i) x[i] += alpha * p[i];
      for (std::size_t r = 0; r < nr; ++r) res[r] -= alpha * q[r];
      apply_t(res, s);
      const double g = dot(s, s);
      const double beta = g / gamma;
      gamma = g;
      for (std::size_t i = 0; i < npix; ++i) p[i] = s[i] + beta * p[i];
    }
    for (std::size_t i = 0; i < npix; ++i) out.pixels[i][ch] = static_cast<float>(std::clamp(x[i], 0.0, 1.0));
  }
  return out;
}

}  // namespace surftex
