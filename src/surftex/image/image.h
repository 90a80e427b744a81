// RGB images: loading (PNG, JPEG), saving (PNG), and the few resampling helpers the analysis
// side needs (paper section 4.6: the sample, cropped or resampled to m x m, and the sample
// turned by 90 degrees).
//
// Decoding and encoding are done by stb_image / stb_image_write (Debian libstb); this file only
// adds what stb does not: typed errors, refusal of truncated files (stb pads a cut JPEG with
// zeros and decodes garbage "successfully"), and an atomic write.
#pragma once

#include <cstdint>

#include <string>
#include <vector>

#include "surftex/core/limits.h"
#include "surftex/core/types.h"

namespace surftex {

/// A W x H RGB image, channels in [0, 1] (the file's own encoding: no gamma conversion).
/// Pixels are row-major, row 0 is the top row: pixel (x, y) is column x, row y and lives at
/// pixels[y * width + x].
struct Image {
  int width = 0;
  int height = 0;
  std::vector<RGB> pixels;

  Image() = default;
  /// A width x height image filled with `fill`. Throws InvalidArgument for a negative size.
  Image(int w, int h, RGB fill = {0.f, 0.f, 0.f});

  bool empty() const { return width <= 0 || height <= 0; }
  std::size_t size() const { return pixels.size(); }
  /// Column x, row y (row 0 = top). No bounds check beyond assert().
  RGB& at(int x, int y);
  const RGB& at(int x, int y) const;
};

/// Reads a PNG (8 or 16 bits per channel; grey, grey+alpha, RGB, RGBA, palette) or a baseline /
/// progressive JPEG. Grey is replicated to R = G = B. 16-bit values are scaled by 1/65535,
/// 8-bit values by 1/255. Alpha is ignored (dropped, not composited): a texture sample's colour
/// is what is synthesised, and compositing over an arbitrary background would invent colour.
/// \throw IoError     the file is missing, a directory, or cannot be read.
/// \throw FormatError the file is empty, not a PNG or JPEG, truncated (PNG without its IEND
///                    chunk, JPEG without its EOI marker), undecodable, or of zero size, or
///                    its header claims more than limits.max_pixels pixels (checked before
///                    any pixel is allocated).
Image load_image(const std::string& path, const InputLimits& limits = {});

/// load_image for the sample of a synthesis (or of its evaluation): also refuses, from the
/// header and before any pixel is decoded, an image whose centre square (min(w, h)^2, what
/// prepare_sample crops it to) has more than limits.max_sample_pixels pixels (core/limits.h).
/// \throw FormatError as load_image, and for a sample over that limit.
Image load_sample(const std::string& path, const InputLimits& limits = {});

/// Writes `img` as an 8-bit RGB PNG (channels clamped to [0, 1], then rounded to 0..255).
/// Atomic (core/atomic_file.h): the bytes go to a temporary file in the same directory, which is
/// then renamed over `path`, so a failure never leaves a half-written file (nor a replaced good
/// one) behind.
/// \throw InvalidArgument an empty image, or pixels.size() != width * height.
/// \throw IoError         the directory does not exist or is not writable, or the write fails.
void save_png(const Image& img, const std::string& path);

/// The image turned 90 degrees counter-clockwise as seen on screen (row 0 at the top): the
/// top-right pixel becomes the top-left one; out.width = in.height, out.height = in.width, and
/// out.at(y, in.width - 1 - x) = in.at(x, y). Four turns give the image back exactly.
Image rotate90(const Image& img);

/// Bilinear interpolation in pixel coordinates: x to the right, y down, pixel (i, j) has its
/// centre at (i + 0.5, j + 0.5). Coordinates outside the centres are clamped to the border
/// pixels (clamp-to-edge). \pre !img.empty()
RGB sample_bilinear(const Image& img, double x, double y);

/// The four pixels and weights sample_bilinear blends at (x, y) in a width x height image:
/// (i0, j0), (i1, j0), (i0, j1), (i1, j1), weighted by the fractions fx across and fy down.
/// (rasterise_level_inverse inverts exactly this resampling.) \pre width, height >= 1
struct BilinearTaps {
  int i0, j0, i1, j1;
  double fx, fy;
};
BilinearTaps bilinear_taps(int width, int height, double x, double y);

/// A channel value as save_png writes it: clamped to [0, 1] (NaN as 0), times 255, rounded.
std::uint8_t to_8bit(float v);

/// The centred min(W, H) x min(W, H) square (offset floor((W - side) / 2), floor((H - side) / 2)).
Image crop_square_centre(const Image& img);

/// Resampling to w x h, separably per axis: an axis that grows uses bilinear interpolation
/// (pixel centres aligned as in sample_bilinear), an axis that shrinks uses an exact box
/// (area) average of the source pixels under each target pixel, so a 2:1 reduction is the
/// mean of 2 x 2 blocks and no detail aliases. \throw InvalidArgument w or h < 1, empty image.
Image resize_bilinear(const Image& img, int w, int h);

/// Peak signal-to-noise ratio on the 0..255 scale over all three channels,
/// 10 log10(255^2 / MSE); +infinity for identical images.
/// \throw InvalidArgument images of different sizes, or empty ones.
double psnr(const Image& a, const Image& b);

}  // namespace surftex
