// The principal basis of the exact search's index (search_exact.h): the candidates' mean m
// and all dim principal directions V, sorted by variance. V is orthonormal, so distances are
// kept, |x - y|^2 = sum_j (V(x - y))_j^2, and any leading coordinates give lower bounds.
#pragma once

#include <cstddef>
#include <vector>

#include "surftex/exemplar/exemplar.h"

namespace surftex::exact {

struct PrincipalBasis {
  int dim = 0;                  ///< feature dimension
  int padded = 0;               ///< dim rounded up to 32 (the rows of `transposed`, project's output)
  std::vector<double> mean;     ///< dim
  std::vector<double> basis;    ///< dim x dim, row j = principal direction j
  std::vector<double> transposed;  ///< the same transposed, rows padded to `padded` (project)
  double explained = 0;         ///< share of the variance in the first `kept` directions

  /// Mean over all candidates, covariance over `sample` of them (evenly strided), all
  /// directions; `kept` only sets `explained`.
  static PrincipalBasis compute(const CandidateSet& C, std::size_t sample, int kept);

  /// y_r = V x_r for `rows` vectors x_r (x[r * dim + t], the mean already subtracted): their
  /// principal coordinates, y[r * padded + j] (zero padded), each sum taken in entry order.
  void project(const double* x, int rows, double* y) const;
};

}  // namespace surftex::exact
