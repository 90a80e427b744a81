#include "surftex/exemplar/exemplar.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "surftex/core/error.h"
#include "surftex/image/raster.h"

namespace surftex {

namespace {
// The point of the unturned sample that grid point p of a grid turned by psi degrees shows:
// c + R(-psi) (p - c), c the sample's centre.
Vec3 turned_back(double psi, double m, const Vec3& p) {
  const double a = -psi * 3.14159265358979323846 / 180.0, ca = std::cos(a), sa = std::sin(a);
  const double h = m / 2.0;
  return {h + ca * (p.x - h) - sa * (p.y - h), h + sa * (p.x - h) + ca * (p.y - h), 0.0};
}
// Catmull-Rom bicubic interpolation at image point (x, y) (pixel centres at + 0.5, as
// sample_bilinear; clamp-to-edge), clamped to [0, 1]. Decision: turned grids use it rather than
// bilinear, which blurs a turned sample (every value a mix of four pixels) and so narrows its
// colour histogram.
RGB sample_bicubic(const Image& img, double x, double y) {
  const double u = x - 0.5, v = y - 0.5;
  const int i0 = static_cast<int>(std::floor(u)), j0 = static_cast<int>(std::floor(v));
  const double fx = u - i0, fy = v - j0;
  auto w = [](double t, double* k) {
    const double t2 = t * t, t3 = t2 * t;
    k[0] = 0.5 * (-t3 + 2 * t2 - t);
    k[1] = 0.5 * (3 * t3 - 5 * t2 + 2);
    k[2] = 0.5 * (-3 * t3 + 4 * t2 + t);
    k[3] = 0.5 * (t3 - t2);
  };
  double kx[4], ky[4];
  w(fx, kx);
  w(fy, ky);
  double acc[3] = {0, 0, 0};
  for (int b = 0; b < 4; ++b) {
    const int yy = std::clamp(j0 - 1 + b, 0, img.height - 1);
    for (int a = 0; a < 4; ++a) {
      const int xx = std::clamp(i0 - 1 + a, 0, img.width - 1);
      const RGB& p = img.at(xx, yy);
      for (int c = 0; c < 3; ++c) acc[c] += kx[a] * ky[b] * p[c];
    }
  }
  RGB out;
  for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(std::clamp(acc[c], 0.0, 1.0));
  return out;
}
}  // namespace

int smallest_valid_sample_size(int levels) { return kMinBaseRows << (levels - 1); }

std::vector<int> resolve_neighbourhood_sizes(const std::vector<int>& sizes, int levels) {
  std::vector<int> out;
  if (sizes.empty()) {
    for (int k = 0; k < levels; ++k) out.push_back(k == 0 ? 12 : 36);
    return out;
  }
  if (static_cast<int>(sizes.size()) != levels && static_cast<int>(sizes.size()) != 1)
    throw InvalidArgument("neighbourhood sizes: give one per level (" + std::to_string(levels) + ") or one for all");
  for (int s : sizes)
    if (s != 12 && s != 36 && s != 72)
      throw InvalidArgument("neighbourhood size must be 12, 36 or 72 (got " + std::to_string(s) + ")");
  if (static_cast<int>(sizes.size()) == 1) return std::vector<int>(levels, sizes[0]);
  return sizes;
}

Image prepare_sample(const Image& img, int& levels, std::vector<std::string>& warnings, int min_levels) {
  if (img.empty()) throw InvalidArgument("the sample image is empty");
  if (levels < 1) throw InvalidArgument("levels must be at least 1 (got " + std::to_string(levels) + ")");
  Image sq = img;
  if (img.width != img.height) {
    sq = crop_square_centre(img);
    warnings.push_back("sample is " + std::to_string(img.width) + " x " + std::to_string(img.height) +
                       ": centre-cropped to " + std::to_string(sq.width) + " x " + std::to_string(sq.height));
  }
  const int m0 = sq.width;
  while (levels > min_levels && m0 < smallest_valid_sample_size(levels)) {
    warnings.push_back("sample of " + std::to_string(m0) + " px is too small for " + std::to_string(levels) +
                       " levels (needs " + std::to_string(smallest_valid_sample_size(levels)) + " px): using " +
                       std::to_string(levels - 1) + " levels");
    --levels;
  }
  if (m0 < smallest_valid_sample_size(levels))
    throw InvalidArgument("sample of " + std::to_string(m0) + " px is too small for " + std::to_string(levels) +
                          " levels: the smallest valid size is " + std::to_string(smallest_valid_sample_size(levels)) +
                          " px; use a larger image or fewer --levels");
  const int unit = 1 << (levels - 1);
  const int r = std::max(kMinBaseRows, static_cast<int>(std::lround(static_cast<double>(m0) / unit)));
  const int m = r * unit;
  if (m != m0) {
    warnings.push_back("sample of " + std::to_string(m0) + " px resampled to " + std::to_string(m) +
                       " px (valid sizes are multiples of " + std::to_string(unit) + " for " + std::to_string(levels) +
                       " levels)");
    sq = resize_bilinear(sq, m, m);
  }
  return sq;
}

Exemplar::Exemplar(const Image& sample, const ExemplarOptions& options) {
  const int K = options.levels;
  if (K < 1) throw InvalidArgument("levels must be at least 1");
  if (sample.width != sample.height) throw InvalidArgument("the sample must be square (use prepare_sample)");
  const int unit = 1 << (K - 1);
  if (sample.width % unit != 0 || sample.width / unit < kMinBaseRows)
    throw InvalidArgument("sample size " + std::to_string(sample.width) + " is not r * 2^(K-1) with r >= " +
                          std::to_string(kMinBaseRows) + " (use prepare_sample)");
  size_px_ = sample.width;
  image_ = sample;
  sizes_ = resolve_neighbourhood_sizes(options.neighbourhood_sizes, K);
  const double m = sample.width;
  // Finest level: m rows of equilateral triangles over the image (row height one pixel).
  // Decision: the grid is wider than the image by one base triangle on each side. A grid of
  // only the lattice triangles inside [0, m]^2 has ragged sides as coarse as its base level and
  // leaves 17 % of a 64 px sample (8 % of a 128 px one) outside every face; wider, the whole
  // image is covered, and faces outside it (clamp-to-edge values) are kept out of the
  // candidates below.
  const double side0 = 2.0 * unit / std::sqrt(3.0);
  grid_ = FaceHierarchy::planar_grid(sample.width / unit, -side0, 0.0, m + side0, m, K);
  ops_ = std::make_unique<PyramidOps>(grid_);
  const HierarchyLevel& fine = grid_.finest();
  // valid[g][k][f]: face f of level k maps back onto the sample (turned grids only; the
  // isotropic pair covers the whole image).
  std::vector<std::vector<std::vector<char>>> valid;
  if (options.grid_angles.empty()) {
    pyramids_.push_back(laplacian_analysis(*ops_, sample_image_onto_level(sample, fine)));
    angles_.push_back(0.0);
    if (options.rotated_grid) {
      pyramids_.push_back(laplacian_analysis(*ops_, sample_image_onto_level(rotate90(sample), fine)));
      angles_.push_back(90.0);
    }
  } else {
    turned_ = true;
    // The sample turned by psi about its centre: grid point p takes the sample's value at
    // c + R(-psi) (p - c) (geometry y up, so counter-clockwise as seen in the image), bilinear.
    for (double psi : options.grid_angles) {
      if (!std::isfinite(psi)) throw InvalidArgument("grid angles must be finite");
      auto back = [&](const Vec3& p) { return turned_back(psi, m, p); };
      FaceSignal s(fine.num_faces());
      for (Index f = 0; f < fine.num_faces(); ++f) {
        const Vec3 q = back(fine.centroid[f]);
        s[f] = sample_bicubic(sample, q.x, m - q.y);
      }
      pyramids_.push_back(laplacian_analysis(*ops_, s));
      angles_.push_back(psi);
      auto& vg = valid.emplace_back(K);
      for (int k = 0; k < K; ++k) {
        const HierarchyLevel& L = grid_.level(k);
        vg[k].resize(L.num_faces());
        for (Index f = 0; f < L.num_faces(); ++f) {
          const Vec3 q = back(L.centroid[f]);
          vg[k][f] = q.x >= 0.0 && q.x <= m && q.y >= 0.0 && q.y <= m;
        }
      }
    }
  }

  nbhd_.resize(K);
  cands_.resize(K);
  for (int k = 0; k < K; ++k) {
    const HierarchyLevel& L = grid_.level(k);
    nbhd_[k] = build_neighbourhoods(L.conn, L.num_faces(), sizes_[k]);
    CandidateSet& cs = cands_[k];
    cs.neighbourhood = sizes_[k];
    cs.dim = 3 * sizes_[k];
    // Only faces with a complete neighbourhood are candidates (docs/method.md "Neighbourhoods", boundaries), and
    // only where that neighbourhood lies on the image.
    auto on_image = [&](Index f) {
      const Vec3& c = L.centroid[f];
      return c.x >= 0.0 && c.x <= m && c.y >= 0.0 && c.y <= m;
    };
    std::vector<Index> usable;
    for (Index f = 0; f < L.num_faces(); ++f) {
      if (!nbhd_[k].complete(f) || !on_image(f)) continue;
      const Index* nb = nbhd_[k].of(f);
      if (std::all_of(nb, nb + nbhd_[k].size, on_image)) usable.push_back(f);
    }
    for (int g = 0; g < num_grids(); ++g)
      for (Index f : usable) {
        if (!valid.empty()) {
          const std::vector<char>& v = valid[g][k];
          const Index* nb = nbhd_[k].of(f);
          if (!v[f] || !std::all_of(nb, nb + nbhd_[k].size, [&](Index x) { return v[x] != 0; })) continue;
        }
        cs.refs.push_back({g, f});
      }
    if (cs.refs.empty())
      throw InvalidArgument("the sample grid has no complete neighbourhood at level " + std::to_string(k) +
                            ": use a larger sample or fewer levels");
    cs.features.resize(cs.refs.size() * cs.dim);
    for (std::size_t c = 0; c < cs.refs.size(); ++c) {
      const FaceSignal& G = pyramids_[cs.refs[c].grid].G[k];
      const Index* nb = nbhd_[k].of(cs.refs[c].face);
      float* out = cs.features.data() + c * cs.dim;
      for (int t = 0; t < cs.neighbourhood; ++t)
        for (int ch = 0; ch < 3; ++ch) out[3 * t + ch] = G[nb[t]][ch];
    }
  }
}

std::vector<RGB> Exemplar::face_values(int k) const {
  const HierarchyLevel& L = grid_.level(k);
  const double m = size_px_;
  std::vector<RGB> out;
  for (int g = 0; g < num_grids(); ++g)
    for (Index f = 0; f < L.num_faces(); ++f) {
      const Vec3& c = L.centroid[f];
      if (!(c.x >= 0.0 && c.x <= m && c.y >= 0.0 && c.y <= m)) continue;
      if (turned_) {  // a turned grid's corners hold no sample
        const Vec3 q = turned_back(angles_[g], m, c);
        if (!(q.x >= 0.0 && q.x <= m && q.y >= 0.0 && q.y <= m)) continue;
      }
      out.push_back(pyramids_[g].G[k][f]);
    }
  return out;
}

}  // namespace surftex
