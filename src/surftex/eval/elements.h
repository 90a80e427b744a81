// The element-size error: do the result's elements (stones, veins, bricks, leaves) have the
// sample's sizes? (docs/metrics.md, "Element size".)
//
//  1. Both images are blurred (Gaussian, sigma 1 px) and turned grey (mean of R, G, B).
//  2. Both are thresholded at the sample's Otsu threshold (Otsu 1979: the grey level that
//     maximises the between-class variance of the blurred sample's 256-bin histogram).
//  3. For the bright phase and the dark phase, the area-weighted mean of log2 of the size in
//     pixels of its 4-connected regions: sum(a log2 a) / sum(a). The result is measured in
//     windows of the sample's size (regions cut at the window's border), averaged over the
//     windows, because a phase that spans the image is bounded by the image's size. The
//     windows cover the result: ceil(R / w) along each axis, spread evenly from border to
//     border (overlapping where R is not a multiple of w).
//  4. The score is the larger difference, result against sample, over the two phases: 0 means
//     the same element sizes, 1 twice or half as large.
#pragma once

#include <string>
#include <vector>

#include "surftex/image/image.h"

namespace surftex {

struct ElementSizes {
  double bright = 0, dark = 0;  ///< area-weighted mean log2 region size (pixels); 0 for an absent phase
};

struct ElementReport {
  float threshold = 0;  ///< the sample's Otsu threshold, grey in [0, 1]
  ElementSizes sample, result;
  double error = 0;  ///< max over the phases of |result - sample|
};

/// Otsu's threshold of a grey image (values in [0, 1]), 256 bins.
float otsu_threshold(const Image& grey);

/// The image blurred with a Gaussian of `sigma` pixels (clamped at the borders, separable) and
/// turned grey: every channel holds the mean of R, G, B.
Image blurred_grey(const Image& img, double sigma = 1.0);

/// Step 3 on one binarised window [x0, x0 + w) x [y0, y0 + h) of a grey image.
ElementSizes element_sizes(const Image& grey, float threshold, int x0, int y0, int w, int h);

/// Throws InvalidArgument ("<measure>: ...") for an empty image or a result smaller than the
/// sample: the windowed measures (element sizes, spectrum) compare windows of the sample's size.
void check_result_covers_sample(const std::string& measure, const Image& sample, const Image& result);

/// Windows of size w covering [0, R): ceil(R / w) of them, spread evenly from one border to
/// the other (overlapping where R is not a multiple of w); their first coordinates. R >= w.
std::vector<int> covering_window_starts(int R, int w);

/// The whole measure. \throw InvalidArgument an empty image, or a result smaller than the
/// sample (it then has no window of the sample's size).
ElementReport element_size_error(const Image& sample, const Image& result);

}  // namespace surftex
