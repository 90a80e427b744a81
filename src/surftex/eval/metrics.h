// Quality metrics of a synthesised texture against its sample (see docs/metrics.md).
#pragma once

#include <vector>

#include "surftex/core/types.h"

namespace surftex {

/// Mean over R, G, B of the 1-D Wasserstein distance (earth mover's distance) between two
/// weighted distributions of channel values, in the units of the values (multiply by 255 for
/// 8-bit units). Weights need not be normalised; empty weights mean all equal.
double histogram_w1(const std::vector<RGB>& a, const std::vector<double>& wa, const std::vector<RGB>& b,
                    const std::vector<double>& wb);

/// The 1-D Wasserstein distance between two weighted samples of a scalar.
double wasserstein_1d(std::vector<std::pair<double, double>> a, std::vector<std::pair<double, double>> b);

}  // namespace surftex
