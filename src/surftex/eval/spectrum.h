// The spectrum error: has the result the sample's power at every spatial frequency? Blur takes
// power off the high frequencies, blobs that grew or shrank move it between the low and the
// middle ones, speckle adds it at the top (docs/metrics.md, "Spectrum").
//
//  1. Both images are turned grey (mean of R, G, B, in [0, 1]).
//  2. The sample, and windows of the sample's size covering the result (as for the element-size
//     error: ceil(R / w) per axis, spread evenly from border to border), each get Welch's
//     estimate (Welch 1967): the 3 x 3 half-size sub-windows, half overlapping, each with its
//     mean taken off, multiplied by a separable Hann window (so that the borders add no cross
//     of power along the axes) and transformed (2-D DFT, Eigen's FFT module).
//  3. The power |F(u, v)|^2 / sum(hann^2) (white noise of variance s^2 has power s^2 at every
//     frequency) is averaged over rings of radius r = round(N * sqrt((u/w)^2 + (v/h)^2)),
//     N = the sub-window's smaller side, r = 1 .. N/2 (DC and the corners beyond Nyquist left
//     out), and over the sub-windows; the result's over its windows too.
//  4. Each spectrum is divided by its mean power over the disc (ring r weighted by r): the
//     shape is compared, not the level (the contrast is the histograms' business).
//  5. The score is the mean over the rings of |log2 P_result(r) - log2 P_sample(r)|: 0 is the
//     sample's spectrum, 1 is twice or half its share of power on average.
//
// The power spectrum ignores phase: a shifted copy of the sample scores (nearly) 0, a tiling
// what its seams add. Verbatim copying is what the reuse statistics of synth measure.
#pragma once

#include <vector>

#include "surftex/image/image.h"

namespace surftex {

struct SpectrumReport {
  std::vector<double> sample, result;  ///< normalised radial power, rings r = 1 .. N/2 (index r - 1)
  double error = 0;                    ///< mean |log2 result - log2 sample| over the rings
  double low = 0, high = 0;            ///< the same mean over r <= N/8 and over r > N/4 (signed: result - sample)
};

/// Step 3 on the window [x0, x0 + w) x [y0, y0 + h) of `img` (grey = mean of R, G, B).
/// \throw InvalidArgument a window smaller than 4 x 4 or outside the image.
std::vector<double> radial_power_spectrum(const Image& img, int x0, int y0, int w, int h);

/// Welch's estimate of the same on the window: the mean of radial_power_spectrum over the
/// 3 x 3 sub-windows of half its size, half overlapping (rings 1 .. min(w, h)/4).
std::vector<double> welch_power_spectrum(const Image& img, int x0, int y0, int w, int h);

/// The whole measure. \throw InvalidArgument an empty image, a sample smaller than 4 x 4, or a
/// result smaller than the sample.
SpectrumReport spectrum_error(const Image& sample, const Image& result);

}  // namespace surftex
