#include "surftex/synth/appearance.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "surftex/core/error.h"

namespace surftex {

namespace {

// The raw local vector of face f (appearance.h): own colour, then per sector position q and
// channel the sector mean and the first harmonic's magnitude. `out` has 3 + 6 p entries.
void local_vector(const FaceSignal& G, const Index* nb, int p, Index f, double* out) {
  const RGB& own = G[f];
  for (int c = 0; c < 3; ++c) out[c] = own[c];
  const double h = std::sqrt(3.0) / 2.0;  // w = -1/2 + i sqrt(3)/2, w^2 = -1/2 - i sqrt(3)/2
  for (int q = 0; q < p; ++q)
    for (int c = 0; c < 3; ++c) {
      double v[3];
      for (int s = 0; s < 3; ++s) {
        const Index g = nb[s * p + q];
        v[s] = g == kNone ? own[c] : G[g][c];
      }
      const double re = v[0] - 0.5 * (v[1] + v[2]), im = h * (v[1] - v[2]);
      out[3 + 6 * q + 2 * c] = (v[0] + v[1] + v[2]) / 3.0;
      out[3 + 6 * q + 2 * c + 1] = std::sqrt(re * re + im * im) / 3.0;
    }
}

}  // namespace

AppearanceSpace::AppearanceSpace(const Exemplar& ex, int k, const AppearanceOptions& options) : opt_(options) {
  if (opt_.dims < 3 || opt_.dims > 24 || opt_.dims % 3 != 0)
    throw InvalidArgument("--appearance-dims must be 3, 6, ..., 24 (a multiple of 3)");
  if (!(opt_.weight > 0) || !std::isfinite(opt_.weight))
    throw InvalidArgument("--appearance-weight must be a positive number");
  if (k < 0 || k >= ex.num_levels()) throw InvalidArgument("appearance space: no level " + std::to_string(k));
  const Neighbourhoods& N = ex.neighbourhoods(k);
  const CandidateSet& C = ex.candidates(k);
  p_ = N.size / 3;
  if (p_ < kAppearancePerSector) throw InvalidArgument("appearance space: neighbourhoods of 12 or 36 faces");
  na_ = ex.grid().level(k).num_faces();
  const int G = ex.num_grids(), raw = 3 + 6 * p_, d = opt_.dims;

  // PCA of the candidates' raw local vectors (sequential sums in a fixed order: deterministic).
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(raw);
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(raw, raw);
  std::vector<double> x(raw);
  for (std::size_t c = 0; c < C.size(); ++c) {
    local_vector(ex.pyramid(C.refs[c].grid).G[k], N.of(C.refs[c].face), p_, C.refs[c].face, x.data());
    mean += Eigen::Map<const Eigen::VectorXd>(x.data(), raw);
  }
  mean /= static_cast<double>(C.size());
  for (std::size_t c = 0; c < C.size(); ++c) {
    local_vector(ex.pyramid(C.refs[c].grid).G[k], N.of(C.refs[c].face), p_, C.refs[c].face, x.data());
    const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(x.data(), raw) - mean;
    cov.selfadjointView<Eigen::Lower>().rankUpdate(y);
  }
  cov = cov.selfadjointView<Eigen::Lower>();
  cov /= static_cast<double>(C.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  const Eigen::VectorXd& w = eig.eigenvalues();  // ascending
  Eigen::MatrixXd P(d, raw);                     // rows: the d leading directions
  const double scale = opt_.weight / std::sqrt(1.0 + 2.0 * p_);
  double total = 0, kept = 0;
  for (int j = 0; j < raw; ++j) total += std::max(0.0, w[j]);
  for (int j = 0; j < d; ++j) {
    const int col = raw - 1 - j;
    Eigen::VectorXd v = eig.eigenvectors().col(col);
    Eigen::Index big = 0;
    v.cwiseAbs().maxCoeff(&big);
    if (v[big] < 0) v = -v;
    P.row(j) = scale * v.transpose();
    kept += std::max(0.0, w[col]);
  }
  kept_ = total > 0 ? kept / total : 1.0;

  // Every face of every grid (sources may lie off the candidates).
  desc_.assign(static_cast<std::size_t>(G) * na_ * d, 0.f);
  const Eigen::VectorXd off = P * mean;
  for (int g = 0; g < G; ++g) {
    const FaceSignal& S = ex.pyramid(g).G[k];
    for (Index f = 0; f < na_; ++f) {
      local_vector(S, N.of(f), p_, f, x.data());
      const Eigen::VectorXd y = P * Eigen::Map<const Eigen::VectorXd>(x.data(), raw) - off;
      float* out = desc_.data() + (static_cast<std::size_t>(g) * na_ + f) * d;
      for (int j = 0; j < d; ++j) out[j] = static_cast<float>(y[j]);
    }
  }

  // Candidates: the colour part as the exemplar's, then the one-distant neighbours' vectors.
  const int a = C.dim, n1 = 3 * kAppearancePerSector;
  cands_.neighbourhood = C.neighbourhood;
  cands_.dim = a + n1 * d;
  cands_.refs = C.refs;
  cands_.features.resize(cands_.refs.size() * cands_.dim);
  for (std::size_t c = 0; c < C.size(); ++c) {
    float* out = cands_.features.data() + c * cands_.dim;
    std::copy(C.feature(c), C.feature(c) + a, out);
    const Index* nb = N.of(C.refs[c].face);
    for (int s = 0; s < 3; ++s)
      for (int q = 0; q < kAppearancePerSector; ++q) {
        const float* v = of(C.refs[c].grid, nb[s * p_ + q]);
        std::copy(v, v + d, out + a + (s * kAppearancePerSector + q) * d);
      }
  }
}

void AppearanceSpace::build_query(const Neighbourhoods& N, const FaceSignal& G, const std::vector<Source>& src,
                                  Index f, Query& q) const {
  const int n = N.size, p = n / 3, d = opt_.dims, a = 3 * n, n1 = kAppearancePerSector;
  q.dim = cands_.dim;
  q.rotated.resize(3 * static_cast<std::size_t>(q.dim));
  q.weight.resize(3 * static_cast<std::size_t>(q.dim));
  q.has_wildcards = false;
  q.face = f;
  const Index* nb = N.of(f);
  float* v0 = q.rotated.data();
  float* w0 = q.weight.data();
  // Rotation 0: colours in the neighbourhood's order, then the appearance vectors.
  for (int t = 0; t < n; ++t) {
    const Index g = nb[t];
    const bool has = g != kNone;
    q.has_wildcards |= !has;
    for (int c = 0; c < 3; ++c) v0[3 * t + c] = has ? G[g][c] : 0.f, w0[3 * t + c] = has ? 1.f : 0.f;
  }
  for (int s = 0; s < 3; ++s)
    for (int i = 0; i < n1; ++i) {
      const Index g = nb[s * p + i];
      const bool has = g != kNone && src[g].grid >= 0;
      q.has_wildcards |= !has;
      const float* v = has ? of(src[g].grid, src[g].face) : nullptr;
      float* out = v0 + a + (s * n1 + i) * d;
      float* wo = w0 + a + (s * n1 + i) * d;
      for (int j = 0; j < d; ++j) out[j] = has ? v[j] : 0.f, wo[j] = has ? 1.f : 0.f;
    }
  // Rotation r: query sector (s + r) % 3 where candidate sector s is, in both parts.
  for (int r = 1; r < 3; ++r)
    for (int s = 0; s < 3; ++s) {
      const int from = (s + r) % 3;
      const std::size_t base = static_cast<std::size_t>(r) * q.dim;
      std::copy_n(v0 + 3 * from * p, 3 * p, q.rotated.data() + base + 3 * s * p);
      std::copy_n(w0 + 3 * from * p, 3 * p, q.weight.data() + base + 3 * s * p);
      std::copy_n(v0 + a + from * n1 * d, n1 * d, q.rotated.data() + base + a + s * n1 * d);
      std::copy_n(w0 + a + from * n1 * d, n1 * d, q.weight.data() + base + a + s * n1 * d);
    }
}

}  // namespace surftex
