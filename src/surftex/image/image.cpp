#include "surftex/image/image.h"

#include <stb/stb_image.h>
#include <stb/stb_image_write.h>
#include <zlib.h>

#include <algorithm>
#include <cassert>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <string_view>

#include "surftex/core/atomic_file.h"
#include "surftex/core/error.h"

namespace surftex {

namespace fs = std::filesystem;

Image::Image(int w, int h, RGB fill) : width(w), height(h) {
  if (w < 0 || h < 0)
    throw InvalidArgument("an image size must not be negative (got " + std::to_string(w) + " x " +
                          std::to_string(h) + ")");
  pixels.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill);
}

RGB& Image::at(int x, int y) {
  assert(x >= 0 && x < width && y >= 0 && y < height);
  return pixels[static_cast<std::size_t>(y) * width + x];
}

const RGB& Image::at(int x, int y) const {
  assert(x >= 0 && x < width && y >= 0 && y < height);
  return pixels[static_cast<std::size_t>(y) * width + x];
}

namespace {

using Bytes = std::vector<unsigned char>;

[[noreturn]] void format_error(const std::string& path, const std::string& what) {
  throw FormatError("cannot load image '" + path + "': " + what);
}

bool is_png(const Bytes& b) {
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  return b.size() >= 8 && std::memcmp(b.data(), sig, 8) == 0;
}

bool is_jpeg(const Bytes& b) { return b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF; }

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

// Walks the chunk list; true when the IEND chunk is reached inside the file.
bool png_complete(const Bytes& b) {
  std::size_t p = 8;
  while (p + 8 <= b.size()) {
    const std::uint32_t len = be32(&b[p]);
    if (len > 0x7FFFFFFFu) return false;  // PNG limits chunk lengths to 2^31 - 1
    if (p + 12 + std::size_t(len) > b.size()) return false;
    if (std::memcmp(&b[p + 4], "IEND", 4) == 0) return true;
    p += 12 + std::size_t(len);
  }
  return false;
}

// Walks the marker segments (skipping each by its length, so an EOI inside an embedded EXIF
// thumbnail does not count) and the entropy-coded data after each SOS (where 0xFF is stuffed
// as FF 00 and restart markers FF D0..D7 may occur); true when the EOI marker (FF D9) is reached.
// Bytes after EOI are ignored.
bool jpeg_complete(const Bytes& b, int* scans) {
  *scans = 0;
  const std::size_t n = b.size();
  std::size_t p = 2;  // after SOI
  while (p < n) {
    if (b[p] != 0xFF) {  // tolerate junk between segments, as decoders do
      ++p;
      continue;
    }
    while (p < n && b[p] == 0xFF) ++p;  // fill bytes
    if (p >= n) return false;
    const unsigned char m = b[p++];
    if (m == 0xD9) return true;
    if (m == 0x00 || m == 0x01 || (m >= 0xD0 && m <= 0xD7)) continue;  // no length field
    if (p + 2 > n) return false;
    const std::size_t len = (std::size_t(b[p]) << 8) | b[p + 1];
    if (len < 2 || p + len > n) return false;
    p += len;
    if (m == 0xDA) {
      ++*scans;
      // Entropy-coded data until the next marker that is neither stuffing nor a restart.
      while (true) {
        while (p < n && b[p] != 0xFF) ++p;
        if (p + 1 >= n) return false;
        const unsigned char c = b[p + 1];
        if (c == 0x00 || (c >= 0xD0 && c <= 0xD7) || c == 0xFF) {
          p += (c == 0xFF) ? 1 : 2;
          continue;
        }
        break;  // p points at the marker's 0xFF
      }
    }
  }
  return false;
}

// The size a PNG's IHDR (the first chunk, by the standard) or a JPEG's first SOF segment claims,
// read here rather than by stb, which refuses sizes over 2^31 bytes with only "unknown image
// type": the limit check then names the real problem. False when no header is found.
bool claimed_size(const Bytes& b, bool png, std::uint32_t* w, std::uint32_t* h) {
  if (png) {
    if (b.size() < 24 || std::memcmp(&b[12], "IHDR", 4) != 0) return false;
    *w = be32(&b[16]);
    *h = be32(&b[20]);
    return true;
  }
  std::size_t p = 2;
  while (p + 4 <= b.size()) {
    if (b[p] != 0xFF) return false;
    const unsigned char m = b[p + 1];
    if (m == 0xFF) {  // fill byte
      ++p;
      continue;
    }
    if (m == 0xD8 || m == 0x01 || (m >= 0xD0 && m <= 0xD7)) {
      p += 2;
      continue;
    }
    const std::size_t len = (std::size_t(b[p + 2]) << 8) | b[p + 3];
    const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof) {
      if (len < 7 || p + 9 > b.size()) return false;
      *h = (std::uint32_t(b[p + 5]) << 8) | b[p + 6];
      *w = (std::uint32_t(b[p + 7]) << 8) | b[p + 8];
      return true;
    }
    if (m == 0xDA || m == 0xD9 || len < 2) return false;  // scan data before any SOF
    p += 2 + len;
  }
  return false;
}

// A progressive JPEG decodes every scan over the whole image: a small file of many tiny scans
// costs (scans x pixels). Encoders write about 10 (libjpeg's progression), 20 at most.
constexpr int kMaxJpegScans = 100;

// The bytes a PNG's zlib stream inflates to, counted with zlib (into a small scratch buffer)
// up to `limit`: stb inflates into a buffer it doubles without bound (up to 4 GiB), so a
// "decompression bomb" of a few MB would otherwise take gigabytes. Returns limit + 1 when over.
std::uint64_t png_inflated_size(const Bytes& b, std::uint64_t limit) {
  z_stream z{};
  if (inflateInit(&z) != Z_OK) return limit + 1;
  unsigned char scratch[1 << 16];
  std::uint64_t total = 0;
  bool done = false;
  for (std::size_t p = 8; p + 8 <= b.size() && !done;) {
    const std::uint32_t len = be32(&b[p]);
    if (p + 12 + std::size_t(len) > b.size()) break;
    if (std::memcmp(&b[p + 4], "IDAT", 4) == 0) {
      z.next_in = const_cast<unsigned char*>(&b[p + 8]);
      z.avail_in = len;
      while (z.avail_in > 0 && !done) {
        z.next_out = scratch;
        z.avail_out = sizeof scratch;
        const int r = inflate(&z, Z_NO_FLUSH);
        total += sizeof scratch - z.avail_out;
        if (r == Z_STREAM_END || (r != Z_OK && r != Z_BUF_ERROR) || total > limit) done = true;
        if (r == Z_BUF_ERROR && z.avail_out != 0) break;  // needs more input: the next IDAT
      }
    }
    p += 12 + std::size_t(len);
  }
  inflateEnd(&z);
  return std::min(total, limit + 1);
}

Bytes read_file(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st))
    throw IoError("cannot load image '" + path + "': the file does not exist; check the path");
  if (fs::is_directory(st))
    throw IoError("cannot load image '" + path + "': it is a directory; give the path of a PNG or JPEG file");
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw IoError("cannot load image '" + path + "': " + std::strerror(errno) +
                  "; check the file's permissions");
  Bytes data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad())
    throw IoError("cannot load image '" + path + "': reading failed; check the file and the disk");
  return data;
}

// stb's reason for the last failure on this thread; it may be unset (null) or empty.
std::string stb_reason() {
  const char* r = stbi_failure_reason();
  return (r && *r) ? std::string("stb: ") + r : std::string("stb gave no reason");
}

struct StbFree {
  void operator()(void* p) const { stbi_image_free(p); }
};

}  // namespace

namespace {

/// The sample limit (core/limits.h): the square prepare_sample crops a w x h image to.
void check_sample_square(const std::string& path, std::int64_t w, std::int64_t h, const InputLimits& limits) {
  const std::int64_t side = std::min(w, h);
  if (side * side <= limits.max_sample_pixels) return;
  format_error(path, "as a sample it is " + std::to_string(side) + " x " + std::to_string(side) + " = " +
                         std::to_string(side * side) + " pixels (after cropping to a square), over the limit of " +
                         std::to_string(limits.max_sample_pixels) +
                         " sample pixels (synthesis needs about 7 KB of memory per sample pixel); use a smaller sample "
                         "(textures of 64 to 256 px work best), or raise the limit with --max-sample-pixels");
}

Image decode_image(const std::string& path, const InputLimits& limits, bool sample) {
  const Bytes data = read_file(path);
  if (data.empty()) format_error(path, "the file is empty; give a PNG or JPEG image");
  const bool png = is_png(data);
  const bool jpeg = is_jpeg(data);
  if (!png && !jpeg) format_error(path, "not a PNG or JPEG file; convert the image to PNG");
  if (data.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    format_error(path, "the file is larger than 2 GiB; use a smaller image");
  if (png && !png_complete(data))
    format_error(path, "the PNG is truncated or corrupt (no IEND chunk); re-export the image");
  int scans = 0;
  if (jpeg && !jpeg_complete(data, &scans))
    format_error(path, "the JPEG is truncated or corrupt (no EOI marker); re-export the image");
  if (scans > kMaxJpegScans)
    format_error(path, "the JPEG has " + std::to_string(scans) + " scans, more than the " + std::to_string(kMaxJpegScans) +
                           " any encoder writes (a file built to make decoding slow); re-save it as a baseline JPEG or PNG");

  std::uint32_t cw = 0, ch = 0;
  if (claimed_size(data, png, &cw, &ch) && static_cast<std::int64_t>(cw) * ch > limits.max_pixels)
    format_error(path, "its header claims " + std::to_string(cw) + " x " + std::to_string(ch) +
                           " pixels, over the limit of " + std::to_string(limits.max_pixels) +
                           " pixels; use a smaller image, or raise the limit with --max-pixels if it is genuine");
  if (sample && (cw > 0 || ch > 0)) check_sample_square(path, cw, ch, limits);  // before anything is decoded

  if (png && data.size() >= 26) {
    // What the pixels need (IHDR: bit depth, colour type; interlacing adds < 2x), and a margin.
    static const int channels[7] = {1, 0, 3, 1, 2, 0, 4};
    const int depth = data[24], type = data[25];
    const int c = type <= 6 ? std::max(channels[type], 1) : 4;
    const std::uint64_t row = (std::uint64_t(cw) * std::max(depth, 1) * c + 7) / 8 + 1;
    const std::uint64_t need = row * ch, allowed = 2 * need + (1u << 20);
    if (png_inflated_size(data, allowed) > allowed)
      format_error(path, "the PNG's compressed data inflates to more than twice what its " + std::to_string(cw) + " x " +
                             std::to_string(ch) + " pixels need (corrupt, or a decompression bomb); re-export the image");
  }

  const auto* buf = data.data();
  const int len = static_cast<int>(data.size());
  int w = 0, h = 0, n = 0;
  if (!stbi_info_from_memory(buf, len, &w, &h, &n))
    format_error(path, "cannot decode the header (" + stb_reason() +
                           "); re-export the image as an 8- or 16-bit PNG");
  if (w <= 0 || h <= 0) format_error(path, "the image has zero size; give a non-empty image");
  if (static_cast<std::int64_t>(w) * h > limits.max_pixels)
    format_error(path, "its header claims " + std::to_string(w) + " x " + std::to_string(h) + " pixels, over the limit of " +
                           std::to_string(limits.max_pixels) +
                           " pixels; use a smaller image, or raise the limit with --max-pixels if it is genuine");
  if (sample) check_sample_square(path, w, h, limits);

  // Another part of a program may have asked stb to flip images; this thread never does.
  stbi_set_flip_vertically_on_load_thread(0);
  const bool sixteen = stbi_is_16_bit_from_memory(buf, len) != 0;
  std::unique_ptr<void, StbFree> pix;
  if (sixteen)
    pix.reset(stbi_load_16_from_memory(buf, len, &w, &h, &n, 0));
  else
    pix.reset(stbi_load_from_memory(buf, len, &w, &h, &n, 0));
  if (!pix)
    format_error(path, "cannot decode the pixels (" + stb_reason() +
                           "); re-export the image as an 8- or 16-bit PNG");
  if (w <= 0 || h <= 0) format_error(path, "the image has zero size; give a non-empty image");
  if (n < 1 || n > 4) format_error(path, "unsupported number of channels (" + std::to_string(n) + ")");

  Image img(w, h);
  const std::size_t count = img.pixels.size();
  // Division, not multiplication by the reciprocal: v / 255 is then the correctly rounded value.
  const float denom = sixteen ? 65535.0f : 255.0f;
  auto convert = [&](const auto* src) {
    for (std::size_t i = 0; i < count; ++i) {
      const auto* s = src + i * n;
      RGB& d = img.pixels[i];
      if (n <= 2) {  // grey (+ alpha, ignored)
        d[0] = d[1] = d[2] = float(s[0]) / denom;
      } else {  // RGB (+ alpha, ignored)
        d = {float(s[0]) / denom, float(s[1]) / denom, float(s[2]) / denom};
      }
    }
  };
  if (sixteen)
    convert(static_cast<const stbi_us*>(pix.get()));
  else
    convert(static_cast<const stbi_uc*>(pix.get()));
  return img;
}

}  // namespace

Image load_image(const std::string& path, const InputLimits& limits) { return decode_image(path, limits, false); }

Image load_sample(const std::string& path, const InputLimits& limits) { return decode_image(path, limits, true); }

namespace {

void append_bytes(void* ctx, void* data, int size) {
  auto* out = static_cast<Bytes*>(ctx);
  const auto* p = static_cast<const unsigned char*>(data);
  out->insert(out->end(), p, p + size);
}


}  // namespace

std::uint8_t to_8bit(float v) {
  const float clamped = std::isnan(v) ? 0.f : std::clamp(v, 0.f, 1.f);
  return static_cast<std::uint8_t>(std::lround(clamped * 255.f));
}

void save_png(const Image& img, const std::string& path) {
  if (img.empty()) throw InvalidArgument("cannot write '" + path + "': the image is empty");
  if (img.pixels.size() != static_cast<std::size_t>(img.width) * img.height)
    throw InvalidArgument("cannot write '" + path + "': the image has " + std::to_string(img.pixels.size()) +
                          " pixels for a size of " + std::to_string(img.width) + " x " +
                          std::to_string(img.height));
  Bytes raw(img.pixels.size() * 3);
  for (std::size_t i = 0; i < img.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c) raw[3 * i + c] = to_8bit(img.pixels[i][c]);
  Bytes png;
  if (!stbi_write_png_to_func(append_bytes, &png, img.width, img.height, 3, raw.data(), img.width * 3))
    throw IoError("cannot write '" + path + "': PNG encoding failed (image too large?); write a smaller image");

  write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

Image rotate90(const Image& img) {
  Image out(img.height, img.width);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) out.at(y, img.width - 1 - x) = img.at(x, y);
  return out;
}

BilinearTaps bilinear_taps(int width, int height, double x, double y) {
  const double u = std::clamp(x - 0.5, 0.0, double(width - 1));
  const double v = std::clamp(y - 0.5, 0.0, double(height - 1));
  BilinearTaps t;
  t.i0 = std::min(static_cast<int>(u), width - 1);
  t.j0 = std::min(static_cast<int>(v), height - 1);
  t.i1 = std::min(t.i0 + 1, width - 1);
  t.j1 = std::min(t.j0 + 1, height - 1);
  t.fx = u - t.i0;
  t.fy = v - t.j0;
  return t;
}

RGB sample_bilinear(const Image& img, double x, double y) {
  assert(!img.empty());
  const BilinearTaps t = bilinear_taps(img.width, img.height, x, y);
  const float fx = static_cast<float>(t.fx), fy = static_cast<float>(t.fy);
  const RGB& a = img.at(t.i0, t.j0);
  const RGB& b = img.at(t.i1, t.j0);
  const RGB& c = img.at(t.i0, t.j1);
  const RGB& d = img.at(t.i1, t.j1);
  RGB r;
  for (int k = 0; k < 3; ++k) {
    const float top = a[k] + fx * (b[k] - a[k]);
    const float bottom = c[k] + fx * (d[k] - c[k]);
    r[k] = top + fy * (bottom - top);
  }
  return r;
}

Image crop_square_centre(const Image& img) {
  const int side = std::min(img.width, img.height);
  const int ox = (img.width - side) / 2, oy = (img.height - side) / 2;
  Image out(side, side);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) out.at(x, y) = img.at(ox + x, oy + y);
  return out;
}

namespace {

// Resampling weights of one axis: target pixel t reads source pixels first[t] .. first[t] +
// w[t].size() - 1 with weights w[t] (summing to 1).
struct AxisWeights {
  std::vector<int> first;
  std::vector<std::vector<float>> w;
};

AxisWeights axis_weights(int n_in, int n_out) {
  AxisWeights a;
  a.first.resize(n_out);
  a.w.resize(n_out);
  const double s = double(n_in) / n_out;  // source pixels per target pixel
  for (int t = 0; t < n_out; ++t) {
    if (s > 1.0) {
      // Box: overlap of source pixel [k, k+1) with the target footprint [t s, (t+1) s).
      const double lo = t * s, hi = (t + 1) * s;
      const int k0 = static_cast<int>(std::floor(lo));
      const int k1 = std::min(n_in - 1, static_cast<int>(std::ceil(hi)) - 1);
      a.first[t] = k0;
      for (int k = k0; k <= k1; ++k)
        a.w[t].push_back(static_cast<float>((std::min(hi, k + 1.0) - std::max(lo, double(k))) / s));
    } else {
      // Bilinear between the two source centres around the target centre, clamped at the edges.
      const double u = std::clamp((t + 0.5) * s - 0.5, 0.0, double(n_in - 1));
      const int k0 = std::min(static_cast<int>(u), n_in - 1);
      const double f = u - k0;
      a.first[t] = k0;
      a.w[t].push_back(static_cast<float>(1.0 - f));
      if (k0 + 1 < n_in) a.w[t].push_back(static_cast<float>(f));
    }
  }
  return a;
}

}  // namespace

Image resize_bilinear(const Image& img, int w, int h) {
  if (img.empty()) throw InvalidArgument("cannot resize an empty image");
  if (w < 1 || h < 1)
    throw InvalidArgument("a resized image needs at least 1 x 1 pixels (got " + std::to_string(w) + " x " +
                          std::to_string(h) + ")");
  const AxisWeights ax = axis_weights(img.width, w), ay = axis_weights(img.height, h);
  Image mid(w, img.height);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < w; ++x) {
      RGB acc{0.f, 0.f, 0.f};
      for (std::size_t i = 0; i < ax.w[x].size(); ++i) {
        const RGB& p = img.at(ax.first[x] + static_cast<int>(i), y);
        for (int c = 0; c < 3; ++c) acc[c] += ax.w[x][i] * p[c];
      }
      mid.at(x, y) = acc;
    }
  Image out(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      RGB acc{0.f, 0.f, 0.f};
      for (std::size_t i = 0; i < ay.w[y].size(); ++i) {
        const RGB& p = mid.at(x, ay.first[y] + static_cast<int>(i));
        for (int c = 0; c < 3; ++c) acc[c] += ay.w[y][i] * p[c];
      }
      out.at(x, y) = acc;
    }
  return out;
}

double psnr(const Image& a, const Image& b) {
  if (a.empty() || b.empty()) throw InvalidArgument("PSNR of an empty image");
  if (a.width != b.width || a.height != b.height)
    throw InvalidArgument("PSNR of images of different sizes (" + std::to_string(a.width) + " x " +
                          std::to_string(a.height) + " and " + std::to_string(b.width) + " x " +
                          std::to_string(b.height) + ")");
  double se = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double d = 255.0 * (double(a.pixels[i][c]) - double(b.pixels[i][c]));
      se += d * d;
    }
  const double mse = se / (3.0 * double(a.pixels.size()));
  if (mse == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace surftex
