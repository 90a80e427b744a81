#include "surftex/synth/search_exact_basis.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <omp.h>

namespace surftex::exact {

namespace {

// Eigen-decomposition of a symmetric n x n matrix (row-major; destroyed) by cyclic Jacobi
// rotations: eigenvalues in w, eigenvectors in the columns of v (orthonormal to rounding).
void symmetric_eigen(std::vector<double>& a, int n, std::vector<double>& w, std::vector<double>& v) {
  v.assign(static_cast<std::size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i) v[i * n + i] = 1.0;
  double scale = 0;
  for (int i = 0; i < n; ++i) scale += a[i * n + i] * a[i * n + i];
  for (int sweep = 0; sweep < 60; ++sweep) {
    double off = 0;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) off += a[i * n + j] * a[i * n + j];
    if (off <= 1e-30 * scale || off == 0) break;
    for (int p = 0; p < n; ++p)
      for (int q = p + 1; q < n; ++q) {
        const double apq = a[p * n + q];
        if (std::abs(apq) < 1e-300) continue;
        const double theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < n; ++k) {  // columns p, q
          const double akp = a[k * n + p], akq = a[k * n + q];
          a[k * n + p] = c * akp - s * akq;
          a[k * n + q] = s * akp + c * akq;
        }
        for (int k = 0; k < n; ++k) {  // rows p, q
          const double apk = a[p * n + k], aqk = a[q * n + k];
          a[p * n + k] = c * apk - s * aqk;
          a[q * n + k] = s * apk + c * aqk;
        }
        for (int k = 0; k < n; ++k) {
          const double vkp = v[k * n + p], vkq = v[k * n + q];
          v[k * n + p] = c * vkp - s * vkq;
          v[k * n + q] = s * vkp + c * vkq;
        }
      }
  }
  w.resize(n);
  for (int i = 0; i < n; ++i) w[i] = a[i * n + i];
}

// project for R rows: 32 coordinates of every row at a time, so that the accumulators stay in
// registers and each column of the basis is read once for all rows.
template <int R>
void project_rows(const double* basis_t, int D, int pd, const double* x, double* y) {
  typedef double Doubles __attribute__((vector_size(64)));  // 8 doubles
  constexpr int kChunk = 4;                                  // 32 coordinates at a time
  for (int j0 = 0; j0 < pd; j0 += 8 * kChunk) {
    Doubles acc[R][kChunk] = {};
    for (int t = 0; t < D; ++t) {
      Doubles c[kChunk];
      std::memcpy(c, &basis_t[static_cast<std::size_t>(t) * pd + j0], sizeof c);
      for (int r = 0; r < R; ++r) {
        const double xt = x[static_cast<std::size_t>(r) * D + t];
        for (int k = 0; k < kChunk; ++k) acc[r][k] += c[k] * xt;
      }
    }
    for (int r = 0; r < R; ++r) std::memcpy(&y[static_cast<std::size_t>(r) * pd + j0], acc[r], sizeof acc[r]);
  }
}

}  // namespace

PrincipalBasis PrincipalBasis::compute(const CandidateSet& C, std::size_t sample, int kept_dims) {
  PrincipalBasis B;
  const std::size_t n = C.size();
  const int D = C.dim;
  const std::int64_t N = static_cast<std::int64_t>(n);
  B.dim = D;
  B.mean.assign(D, 0.0);
  for (std::int64_t c = 0; c < N; ++c) {
    const float* x = C.feature(c);
    for (int t = 0; t < D; ++t) B.mean[t] += x[t];
  }
  for (double& m : B.mean) m /= static_cast<double>(N);
  const std::size_t S = std::min<std::size_t>(n, std::max<std::size_t>(sample, 1));
  std::vector<double> cov(static_cast<std::size_t>(D) * D, 0.0);
  #pragma omp parallel
  {
    std::vector<double> local(static_cast<std::size_t>(D) * D, 0.0), x(D);
    #pragma omp for schedule(static) nowait
    for (std::int64_t s = 0; s < static_cast<std::int64_t>(S); ++s) {
      const float* f = C.feature(static_cast<std::size_t>(s) * n / S);
      for (int t = 0; t < D; ++t) x[t] = f[t] - B.mean[t];
      for (int i = 0; i < D; ++i) {
        const double xi = x[i];
        double* row = &local[static_cast<std::size_t>(i) * D];
        for (int j = i; j < D; ++j) row[j] += xi * x[j];
      }
    }
    // The basis need not be reproducible bit for bit (any orthonormal basis gives valid
    // bounds); the sum order only affects speed.
    #pragma omp critical(surftex_exact_cov)
    for (std::size_t i = 0; i < cov.size(); ++i) cov[i] += local[i];
  }
  for (int i = 0; i < D; ++i)
    for (int j = 0; j < i; ++j) cov[i * D + j] = cov[j * D + i];
  std::vector<double> w, v;
  symmetric_eigen(cov, D, w, v);
  std::vector<int> rank(D);
  std::iota(rank.begin(), rank.end(), 0);
  std::stable_sort(rank.begin(), rank.end(), [&](int a, int b) { return w[a] > w[b]; });
  B.basis.assign(static_cast<std::size_t>(D) * D, 0.0);
  double total = 0, kept = 0;
  for (int i = 0; i < D; ++i) total += std::max(0.0, w[i]);
  for (int j = 0; j < D; ++j) {
    if (j < kept_dims) kept += std::max(0.0, w[rank[j]]);
    for (int t = 0; t < D; ++t) B.basis[static_cast<std::size_t>(j) * D + t] = v[t * D + rank[j]];
  }
  B.explained = total > 0 ? kept / total : 1.0;
  B.padded = (D + 31) / 32 * 32;
  B.transposed.assign(static_cast<std::size_t>(D) * B.padded, 0.0);
  for (int j = 0; j < D; ++j)
    for (int t = 0; t < D; ++t)
      B.transposed[static_cast<std::size_t>(t) * B.padded + j] = B.basis[static_cast<std::size_t>(j) * D + t];
  return B;
}

void PrincipalBasis::project(const double* x, int rows, double* y) const {
  if (rows == 3) return project_rows<3>(transposed.data(), dim, padded, x, y);
  for (int r = 0; r < rows; ++r)
    project_rows<1>(transposed.data(), dim, padded, x + static_cast<std::size_t>(r) * dim,
                    y + static_cast<std::size_t>(r) * padded);
}

}  // namespace surftex::exact
