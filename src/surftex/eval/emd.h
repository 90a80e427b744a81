// Exact earth mover's distance (optimal transport cost) between discrete distributions, and
// the 3-D colour histogram EMD of eval (see docs/metrics.md).
//
// This work is based on:
//   Y. Rubner, C. Tomasi, L. J. Guibas, "The Earth Mover's Distance as a Metric for Image
//   Retrieval", IJCV 40(2), 2000 (the histogram EMD);
//   the network simplex method as implemented by LEMON (Debian liblemon-dev,
//   lemon::NetworkSimplex), the solver that POT's ot.emd also uses.
//
// Decision: LEMON rather than OpenCV's cv::EMD (libopencv-imgproc-dev): measured here on the
// 16^3 histograms of the shared textures, cv::EMD (float, Rubner's transportation simplex) was
// 4x slower at 511 x 513 bins and stopped 0.3 % above the optimum on a 152 x 91 case, where
// LEMON's integer network simplex is exact; LEMON is header-only for this use (no link).
#pragma once

#include <cstddef>
#include <vector>

#include "surftex/core/types.h"

namespace surftex {

/// The minimum of sum_ij f_ij cost[i * m + j] over transport plans f >= 0 with row sums
/// supply[i] / S_a and column sums demand[j] / S_b (S_a, S_b: the sums of the weights, so both
/// sides carry unit mass). Exact up to the rounding of the masses to multiples of 2^-40 and of
/// the costs to multiples of 2^-20 inside the solver (for costs up to a few hundred: an error
/// below 1e-5; the plan found is priced with the given costs).
/// \throw InvalidArgument empty sides, a negative or non-finite weight, weights summing to 0,
///                        cost.size() != n * m, or a negative or non-finite cost.
double transport_cost(const std::vector<double>& supply, const std::vector<double>& demand,
                      const std::vector<double>& cost);

/// The non-empty bins of a bins^3 RGB histogram. Value v (channels in [0, 1]) goes to bin
/// (b_R, b_G, b_B) with b_c = min(bins - 1, floor(clamp(255 v_c, 0, 255) * bins / 256)), so for
/// 8-bit values with bins = 16 each bin holds 16 consecutive codes.
struct ColourHistogram {
  int bins = 0;
  std::vector<int> bin;        ///< flat index (b_R * bins + b_G) * bins + b_B, increasing
  std::vector<double> weight;  ///< summed weight of the values in the bin (not normalised)

  /// The bin's centre in 0-255 units (channel c): (b_c + 0.5) * 256 / bins - 0.5.
  std::array<double, 3> centre(std::size_t i) const;
};

/// \throw InvalidArgument bins outside [1, 256], weights of another size than values (empty
///                        weights: all 1), or no value with a positive weight.
ColourHistogram colour_histogram(const std::vector<RGB>& values, const std::vector<double>& weights, int bins);

/// The EMD between the bins^3 colour histograms of two weighted sets of colours, ground distance
/// the Euclidean distance between bin centres in 0-255 RGB units; result in 0-255 units.
/// Both histograms are normalised to unit mass. Exact (transport_cost over the non-empty bins).
double histogram_emd_rgb(const std::vector<RGB>& a, const std::vector<double>& wa, const std::vector<RGB>& b,
                         const std::vector<double>& wb, int bins = 16);

/// histogram_emd_rgb of two histograms already built with the same number of bins.
double histogram_emd_rgb(const ColourHistogram& a, const ColourHistogram& b);

}  // namespace surftex
