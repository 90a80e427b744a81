// Image I/O, resampling helpers and image <-> planar-grid conversion (paper section 4.6).
#include <gtest/gtest.h>
#include <png.h>
// libjpeg after <cstdio>: jpeglib.h needs FILE and size_t.
#include <cstdio>
#include <jpeglib.h>
#include <stb/stb_image_write.h>
#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "surftex/core/error.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/image/image.h"
#include "surftex/image/raster.h"

namespace surftex {
namespace {

namespace fs = std::filesystem;

const std::string kTextures = std::string(SURFTEX_REPO_DATA) + "/textures";
std::string texture(const std::string& name) { return kTextures + "/" + name; }

// A fresh directory under the system temp dir, removed with everything in it at the end.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("surftex-test-image-" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }
  std::vector<std::string> listing() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(path_)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }

 private:
  fs::path path_;
};

std::vector<unsigned char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<unsigned char>& b) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

std::vector<std::string> all_textures() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(kTextures))
    if (e.path().extension() == ".png") names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

unsigned char to8(float v) { return static_cast<unsigned char>(std::lround(v * 255.f)); }

// Independent decode with libpng's simplified API, 8-bit RGB.
std::vector<unsigned char> libpng_rgb8(const std::string& path, int* w, int* h) {
  png_image im{};
  im.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&im, path.c_str())) return {};
  im.format = PNG_FORMAT_RGB;
  std::vector<unsigned char> buf(PNG_IMAGE_SIZE(im));
  if (!png_image_finish_read(&im, nullptr, buf.data(), 0, nullptr)) return {};
  *w = static_cast<int>(im.width);
  *h = static_cast<int>(im.height);
  return buf;
}

// Writes a 16-bit PNG with libpng's classic API (stb_image_write has no 16-bit PNG).
// `samples` holds w * h * channels values, row-major; colour type from the channel count.
bool write_png16(const std::string& path, int w, int h, int channels, const std::vector<std::uint16_t>& samples) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  std::vector<std::vector<png_byte>> rows(h, std::vector<png_byte>(static_cast<std::size_t>(w) * channels * 2));
  for (int y = 0; y < h; ++y)
    for (int i = 0; i < w * channels; ++i) {
      const std::uint16_t v = samples[static_cast<std::size_t>(y) * w * channels + i];
      rows[y][2 * i] = static_cast<png_byte>(v >> 8);  // PNG is big-endian
      rows[y][2 * i + 1] = static_cast<png_byte>(v & 0xFF);
    }
  std::vector<png_bytep> ptrs(h);
  for (int y = 0; y < h; ++y) ptrs[y] = rows[y].data();
  const int type[5] = {0, PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB, PNG_COLOR_TYPE_RGBA};
  bool ok = false;
  if (setjmp(png_jmpbuf(png)) == 0) {
    png_init_io(png, f);
    png_set_IHDR(png, info, w, h, 16, type[channels], PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    png_write_image(png, ptrs.data());
    png_write_end(png, nullptr);
    ok = true;
  }
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
  return ok;
}

// Writes a progressive JPEG with libjpeg (stb_image_write only writes baseline ones), with an
// APP1 "Exif" segment holding a fake thumbnail that ends in FF D9, as cameras write them.
std::vector<unsigned char> progressive_jpeg_with_exif(const Image& img, int quality) {
  jpeg_compress_struct cinfo{};
  jpeg_error_mgr jerr{};
  cinfo.err = jpeg_std_error(&jerr);
  jpeg_create_compress(&cinfo);
  unsigned char* mem = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&cinfo, &mem, &size);
  cinfo.image_width = static_cast<JDIMENSION>(img.width);
  cinfo.image_height = static_cast<JDIMENSION>(img.height);
  cinfo.input_components = 3;
  cinfo.in_color_space = JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, quality, TRUE);
  jpeg_simple_progression(&cinfo);
  jpeg_start_compress(&cinfo, TRUE);
  const unsigned char exif[] = {'E', 'x', 'i', 'f', 0, 0, 0xFF, 0xD8, 0xFF, 0xDB, 1, 2, 3, 0xFF, 0xD9};
  jpeg_write_marker(&cinfo, JPEG_APP0 + 1, exif, sizeof exif);
  std::vector<unsigned char> row(static_cast<std::size_t>(img.width) * 3);
  while (cinfo.next_scanline < cinfo.image_height) {
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c) row[3 * x + c] = to8(img.at(x, static_cast<int>(cinfo.next_scanline))[c]);
    JSAMPROW r = row.data();
    jpeg_write_scanlines(&cinfo, &r, 1);
  }
  jpeg_finish_compress(&cinfo);
  std::vector<unsigned char> out(mem, mem + size);
  jpeg_destroy_compress(&cinfo);
  std::free(mem);
  return out;
}

// Expects `fn` to throw exactly E with a message naming `path`.
template <class E, class Fn>
void expect_error_naming(Fn fn, const std::string& path) {
  try {
    fn();
    ADD_FAILURE() << "no exception for " << path;
  } catch (const E& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type for " << path << ": " << e.what();
  }
}

// ---------------------------------------------------------------------------------------------
// Loading

extern "C" unsigned char* stbi_load_from_memory(const unsigned char*, int, int*, int*, int*, int);

TEST(LoadImage, DecoderIsDebiansLibstb) {
  // libdraco (an assimp dependency) exports its own, older stb_image build; the link order must
  // bind stbi_* to libstb (CMakeLists.txt), the copy Debian keeps patched.
  Dl_info info{};
  ASSERT_NE(dladdr(reinterpret_cast<void*>(&stbi_load_from_memory), &info), 0);
  ASSERT_NE(info.dli_fname, nullptr);
  EXPECT_NE(std::string(info.dli_fname).find("libstb"), std::string::npos) << info.dli_fname;
}

TEST(LoadImage, EveryTextureMatchesLibpng) {
  const auto names = all_textures();
  ASSERT_EQ(names.size(), 12u);
  for (const auto& name : names) {
    SCOPED_TRACE(name);
    const Image img = load_image(texture(name));
    int w = 0, h = 0;
    const auto ref = libpng_rgb8(texture(name), &w, &h);
    ASSERT_FALSE(ref.empty());
    ASSERT_EQ(img.width, w);
    ASSERT_EQ(img.height, h);
    EXPECT_EQ(img.width, img.height);  // every texture is square (data/SOURCES.md)
    ASSERT_EQ(img.pixels.size(), static_cast<std::size_t>(w) * h);
    std::size_t mismatches = 0;
    float lo = 1, hi = 0;
    for (std::size_t i = 0; i < img.pixels.size(); ++i)
      for (int c = 0; c < 3; ++c) {
        if (to8(img.pixels[i][c]) != ref[3 * i + c]) ++mismatches;
        lo = std::min(lo, img.pixels[i][c]);
        hi = std::max(hi, img.pixels[i][c]);
      }
    EXPECT_EQ(mismatches, 0u);
    EXPECT_GE(lo, 0.f);
    EXPECT_LE(hi, 1.f);
    EXPECT_GT(hi - lo, 0.05f);  // a real texture, not a flat image
  }
}

class Variants : public ::testing::Test {
 protected:
  void SetUp() override {
    src = load_image(texture("marble_pink.png"));
    w = src.width;
    h = src.height;
  }
  Image src;
  int w = 0, h = 0;
  TempDir dir;
};

TEST_F(Variants, Grey8AndGreyAlpha8) {
  std::vector<unsigned char> g(static_cast<std::size_t>(w) * h), ga(2 * g.size());
  for (std::size_t i = 0; i < g.size(); ++i) {
    g[i] = to8(src.pixels[i][0]);
    ga[2 * i] = g[i];
    ga[2 * i + 1] = static_cast<unsigned char>((i * 37) % 256);  // alpha varies: must not leak in
  }
  ASSERT_TRUE(stbi_write_png(dir.file("g.png").c_str(), w, h, 1, g.data(), w));
  ASSERT_TRUE(stbi_write_png(dir.file("ga.png").c_str(), w, h, 2, ga.data(), 2 * w));
  for (const char* name : {"g.png", "ga.png"}) {
    SCOPED_TRACE(name);
    const Image img = load_image(dir.file(name));
    ASSERT_EQ(img.width, w);
    ASSERT_EQ(img.height, h);
    for (std::size_t i = 0; i < g.size(); ++i)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(img.pixels[i][c], g[i] / 255.f) << "pixel " << i;
  }
}

TEST_F(Variants, Rgba8IgnoresAlpha) {
  std::vector<unsigned char> rgba(static_cast<std::size_t>(w) * h * 4);
  for (std::size_t i = 0; i < src.pixels.size(); ++i) {
    for (int c = 0; c < 3; ++c) rgba[4 * i + c] = to8(src.pixels[i][c]);
    rgba[4 * i + 3] = static_cast<unsigned char>(i % 3 == 0 ? 0 : 128);
  }
  ASSERT_TRUE(stbi_write_png(dir.file("rgba.png").c_str(), w, h, 4, rgba.data(), 4 * w));
  const Image img = load_image(dir.file("rgba.png"));
  ASSERT_EQ(img.width, w);
  EXPECT_EQ(img.pixels, src.pixels);
}

TEST_F(Variants, SixteenBitKeepsFullPrecision) {
  // Low bytes that an 8-bit path would lose: v16 = v8 * 257 + (pattern), clamped.
  for (int channels : {1, 2, 3, 4}) {
    SCOPED_TRACE(channels);
    std::vector<std::uint16_t> s(static_cast<std::size_t>(w) * h * channels);
    for (std::size_t i = 0; i < src.pixels.size(); ++i)
      for (int c = 0; c < channels; ++c) {
        const int base = to8(src.pixels[i][std::min(c, 2)]) * 257;
        s[i * channels + c] = static_cast<std::uint16_t>(std::clamp(base + int((i * 7 + c * 13) % 200) - 100, 0, 65535));
      }
    const std::string path = dir.file("p16_" + std::to_string(channels) + ".png");
    ASSERT_TRUE(write_png16(path, w, h, channels, s));
    const Image img = load_image(path);
    ASSERT_EQ(img.width, w);
    ASSERT_EQ(img.height, h);
    const bool grey = channels <= 2;
    std::size_t bad = 0;
    for (std::size_t i = 0; i < img.pixels.size(); ++i)
      for (int c = 0; c < 3; ++c) {
        const std::uint16_t expect = s[i * channels + (grey ? 0 : c)];
        if (std::lround(img.pixels[i][c] * 65535.0) != expect) ++bad;
      }
    EXPECT_EQ(bad, 0u);
  }
}

TEST_F(Variants, JpegColourAndGrey) {
  std::vector<unsigned char> rgb(static_cast<std::size_t>(w) * h * 3), g(static_cast<std::size_t>(w) * h);
  for (std::size_t i = 0; i < src.pixels.size(); ++i) {
    for (int c = 0; c < 3; ++c) rgb[3 * i + c] = to8(src.pixels[i][c]);
    g[i] = rgb[3 * i + 1];
  }
  ASSERT_TRUE(stbi_write_jpg(dir.file("c.jpg").c_str(), w, h, 3, rgb.data(), 95));
  ASSERT_TRUE(stbi_write_jpg(dir.file("g.jpg").c_str(), w, h, 1, g.data(), 95));
  const Image c = load_image(dir.file("c.jpg"));
  ASSERT_EQ(c.width, w);
  ASSERT_EQ(c.height, h);
  const double p = psnr(c, src);
  EXPECT_GT(p, 30.0) << "JPEG q95 of marble_pink";
  const Image gi = load_image(dir.file("g.jpg"));
  Image gref(w, h);
  for (std::size_t i = 0; i < g.size(); ++i) gref.pixels[i] = {g[i] / 255.f, g[i] / 255.f, g[i] / 255.f};
  for (const RGB& px : gi.pixels) ASSERT_TRUE(px[0] == px[1] && px[1] == px[2]);
  EXPECT_GT(psnr(gi, gref), 30.0);
  // Trailing bytes after the EOI marker are ignored.
  auto bytes = read_bytes(dir.file("c.jpg"));
  bytes.insert(bytes.end(), {'t', 'r', 'a', 'i', 'l', 0, 1, 2});
  write_bytes(dir.file("trail.jpg"), bytes);
  EXPECT_EQ(load_image(dir.file("trail.jpg")).pixels, c.pixels);
}

// ---------------------------------------------------------------------------------------------
// Load errors

TEST(LoadErrors, MissingAndDirectoryAreIoErrors) {
  TempDir dir;
  const std::string missing = dir.file("does_not_exist.png");
  expect_error_naming<IoError>([&] { load_image(missing); }, missing);
  expect_error_naming<IoError>([&] { load_image(dir.path().string()); }, dir.path().string());
}

TEST(LoadErrors, EmptyGarbageAndOtherFormatsAreFormatErrors) {
  TempDir dir;
  write_bytes(dir.file("empty.png"), {});
  std::mt19937 rng(12345);
  std::vector<unsigned char> garbage(4096);
  for (auto& b : garbage) b = static_cast<unsigned char>(rng());
  write_bytes(dir.file("garbage.png"), garbage);
  // Garbage behind a valid PNG signature and behind a JPEG SOI.
  std::vector<unsigned char> fake_png = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  fake_png.insert(fake_png.end(), garbage.begin(), garbage.end());
  write_bytes(dir.file("fake.png"), fake_png);
  std::vector<unsigned char> fake_jpg = {0xFF, 0xD8, 0xFF};
  fake_jpg.insert(fake_jpg.end(), garbage.begin(), garbage.end());
  write_bytes(dir.file("fake.jpg"), fake_jpg);
  // A real image in a format surftex does not read (BMP).
  const Image tex = load_image(texture("granite.png"));
  std::vector<unsigned char> rgb;
  for (const RGB& p : tex.pixels)
    for (float v : p) rgb.push_back(to8(v));
  ASSERT_TRUE(stbi_write_bmp(dir.file("granite.bmp").c_str(), tex.width, tex.height, 3, rgb.data()));
  for (const char* name : {"empty.png", "garbage.png", "fake.png", "fake.jpg", "granite.bmp"}) {
    SCOPED_TRACE(name);
    expect_error_naming<FormatError>([&] { load_image(dir.file(name)); }, dir.file(name));
  }
}

TEST(LoadErrors, TruncatedPngAndJpegAreRefused) {
  TempDir dir;
  const auto png = read_bytes(texture("bricks.png"));
  ASSERT_GT(png.size(), 1000u);
  write_bytes(dir.file("half.png"), {png.begin(), png.begin() + png.size() / 2});
  // Only the 12-byte IEND chunk missing: all pixel data present, still refused.
  write_bytes(dir.file("no_iend.png"), {png.begin(), png.end() - 12});
  // Cut inside the IEND chunk's CRC: stb alone decodes this one without complaint.
  write_bytes(dir.file("cut_iend.png"), {png.begin(), png.end() - 2});

  const Image tex = load_image(texture("bricks.png"));
  std::vector<unsigned char> rgb;
  for (const RGB& p : tex.pixels)
    for (float v : p) rgb.push_back(to8(v));
  ASSERT_TRUE(stbi_write_jpg(dir.file("bricks.jpg").c_str(), tex.width, tex.height, 3, rgb.data(), 90));
  const auto jpg = read_bytes(dir.file("bricks.jpg"));
  ASSERT_NO_THROW(load_image(dir.file("bricks.jpg")));
  write_bytes(dir.file("half.jpg"), {jpg.begin(), jpg.begin() + jpg.size() / 2});
  write_bytes(dir.file("no_eoi.jpg"), {jpg.begin(), jpg.end() - 2});
  for (const char* name : {"half.png", "no_iend.png", "cut_iend.png", "half.jpg", "no_eoi.jpg"}) {
    SCOPED_TRACE(name);
    expect_error_naming<FormatError>([&] { load_image(dir.file(name)); }, dir.file(name));
  }
}

TEST(LoadErrors, ProgressiveJpegWithExifLoadsAndIsRefusedWhenCut) {
  TempDir dir;
  const Image tex = load_image(texture("walnut_burl.png"));
  const auto jpg = progressive_jpeg_with_exif(tex, 92);
  write_bytes(dir.file("prog.jpg"), jpg);
  const Image img = load_image(dir.file("prog.jpg"));
  ASSERT_EQ(img.width, tex.width);
  EXPECT_GT(psnr(img, tex), 30.0);
  // Cuts: in the middle (some scans missing), and just after the Exif segment, whose embedded
  // thumbnail holds an FF D9 that a plain search for the EOI marker would take for the end.
  write_bytes(dir.file("prog_half.jpg"), {jpg.begin(), jpg.begin() + jpg.size() / 2});
  const std::size_t app1 = 2 + 2 + (std::size_t(jpg[4]) << 8 | jpg[5]);  // SOI, then APP0 (JFIF)
  ASSERT_EQ(jpg[app1 + 1], 0xE1);
  const std::size_t after_app1 = app1 + 2 + (std::size_t(jpg[app1 + 2]) << 8 | jpg[app1 + 3]);
  write_bytes(dir.file("prog_exif_only.jpg"), {jpg.begin(), jpg.begin() + after_app1});
  for (const char* name : {"prog_half.jpg", "prog_exif_only.jpg"}) {
    SCOPED_TRACE(name);
    expect_error_naming<FormatError>([&] { load_image(dir.file(name)); }, dir.file(name));
  }
}

TEST(LoadErrors, ZeroSizePngIsFormatError) {
  TempDir dir;
  const unsigned char px[3] = {10, 20, 30};
  ASSERT_TRUE(stbi_write_png(dir.file("one.png").c_str(), 1, 1, 3, px, 3));
  auto b = read_bytes(dir.file("one.png"));
  ASSERT_EQ(load_image(dir.file("one.png")).width, 1);
  // IHDR data starts at byte 16: width (4 bytes, big-endian), then height.
  for (int i = 16; i < 20; ++i) b[i] = 0;
  write_bytes(dir.file("zero.png"), b);
  expect_error_naming<FormatError>([&] { load_image(dir.file("zero.png")); }, dir.file("zero.png"));
}

// ---------------------------------------------------------------------------------------------
// Saving

TEST(SavePng, RoundTripClampsAndRounds) {
  TempDir dir;
  Image img = load_image(texture("leaves.png"));
  const std::string path = dir.file("out.png");
  save_png(img, path);
  EXPECT_EQ(load_image(path).pixels, img.pixels);
  EXPECT_EQ(dir.listing(), std::vector<std::string>{"out.png"});  // no temporary left behind

  Image odd(4, 1);
  odd.pixels = {{-0.5f, 1.7f, 0.5f}, {0.4f / 255.f, 0.6f / 255.f, 254.5f / 255.f}, {NAN, 1.f, 0.f},
                {100.f / 255.f, 100.4f / 255.f, 100.6f / 255.f}};
  save_png(odd, path);  // replaces the previous file
  const Image back = load_image(path);
  ASSERT_EQ(back.width, 4);
  const int expect[4][3] = {{0, 255, 128}, {0, 1, 255}, {0, 255, 0}, {100, 100, 101}};
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(to8(back.pixels[i][c]), expect[i][c]) << i << "," << c;
  EXPECT_EQ(dir.listing(), std::vector<std::string>{"out.png"});
}

TEST(SavePng, UnwritablePathThrowsAndLeavesNothing) {
  TempDir dir;
  const Image img = load_image(texture("granite.png"));
  const std::string path = (dir.path() / "no_such_dir" / "out.png").string();
  expect_error_naming<IoError>([&] { save_png(img, path); }, path);
  EXPECT_FALSE(fs::exists(dir.path() / "no_such_dir"));
  EXPECT_TRUE(dir.listing().empty());
  // A directory in the way of the file: refused, the directory untouched, no temporary left.
  fs::create_directory(dir.path() / "taken.png");
  expect_error_naming<IoError>([&] { save_png(img, dir.file("taken.png")); }, dir.file("taken.png"));
  EXPECT_TRUE(fs::is_directory(dir.path() / "taken.png"));
  EXPECT_EQ(dir.listing(), std::vector<std::string>{"taken.png"});
  EXPECT_THROW(save_png(Image(), dir.file("empty.png")), InvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// Helpers

Image patch(const Image& img, int x0, int y0, int w, int h) {
  Image out(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) out.at(x, y) = img.at(x0 + x, y0 + y);
  return out;
}

TEST(Helpers, Rotate90IsCounterClockwiseAndFourTurnsAreIdentity) {
  const Image tex = load_image(texture("bark.png"));
  const Image a = patch(tex, 3, 5, 37, 23);
  const Image r = rotate90(a);
  ASSERT_EQ(r.width, 23);
  ASSERT_EQ(r.height, 37);
  EXPECT_EQ(r.at(0, 0), a.at(36, 0));    // top-right -> top-left
  EXPECT_EQ(r.at(0, 36), a.at(0, 0));    // top-left -> bottom-left
  EXPECT_EQ(r.at(22, 36), a.at(0, 22));  // bottom-left -> bottom-right
  EXPECT_NE(rotate90(rotate90(a)).pixels, a.pixels);
  EXPECT_EQ(rotate90(rotate90(rotate90(r))).pixels, a.pixels);
  const Image four = rotate90(rotate90(rotate90(rotate90(tex))));
  EXPECT_EQ(four.pixels, tex.pixels);
}

TEST(Helpers, SampleBilinear) {
  const Image tex = load_image(texture("burlwood.png"));
  for (int j : {0, 17, 63})
    for (int i : {0, 30, 63}) EXPECT_EQ(sample_bilinear(tex, i + 0.5, j + 0.5), tex.at(i, j));
  const RGB mid = sample_bilinear(tex, 11.0, 20.5);  // between centres of (10,20) and (11,20)
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(mid[c], 0.5f * (tex.at(10, 20)[c] + tex.at(11, 20)[c]), 1e-6);
  const RGB q = sample_bilinear(tex, 5.75, 8.25);
  for (int c = 0; c < 3; ++c) {
    const float top = 0.75f * tex.at(5, 7)[c] + 0.25f * tex.at(6, 7)[c];
    const float bot = 0.75f * tex.at(5, 8)[c] + 0.25f * tex.at(6, 8)[c];
    EXPECT_NEAR(q[c], 0.25f * top + 0.75f * bot, 1e-6);
  }
  EXPECT_EQ(sample_bilinear(tex, -10, -3), tex.at(0, 0));  // clamped
  EXPECT_EQ(sample_bilinear(tex, 64.0, 0.2), tex.at(63, 0));
  EXPECT_EQ(sample_bilinear(tex, 1e9, 1e9), tex.at(63, 63));
}

TEST(Helpers, CropSquareCentre) {
  const Image tex = load_image(texture("bark.png"));
  const Image a = patch(tex, 0, 0, 37, 23);
  const Image c = crop_square_centre(a);
  ASSERT_EQ(c.width, 23);
  ASSERT_EQ(c.height, 23);
  EXPECT_EQ(c.pixels, patch(a, 7, 0, 23, 23).pixels);
  const Image tall = rotate90(a);
  EXPECT_EQ(crop_square_centre(tall).pixels, patch(tall, 0, 7, 23, 23).pixels);
  EXPECT_EQ(crop_square_centre(tex).pixels, tex.pixels);
}

TEST(Helpers, ResizeIsAreaCorrectWhenShrinking) {
  const Image tex = load_image(texture("gravel.png"));
  EXPECT_EQ(resize_bilinear(tex, 256, 256).pixels, tex.pixels);
  const Image half = resize_bilinear(tex, 128, 128);
  float worst = 0;
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x)
      for (int c = 0; c < 3; ++c) {
        const float m = 0.25f * (tex.at(2 * x, 2 * y)[c] + tex.at(2 * x + 1, 2 * y)[c] +
                                 tex.at(2 * x, 2 * y + 1)[c] + tex.at(2 * x + 1, 2 * y + 1)[c]);
        worst = std::max(worst, std::abs(half.at(x, y)[c] - m));
      }
  EXPECT_LT(worst, 1e-5f);
  // Any shrink keeps the mean (every source pixel's area is counted once).
  auto mean = [](const Image& im) {
    double s = 0;
    for (const RGB& p : im.pixels) s += p[0] + p[1] + p[2];
    return s / (3.0 * im.pixels.size());
  };
  const Image odd = resize_bilinear(tex, 100, 77);
  EXPECT_EQ(odd.width, 100);
  EXPECT_EQ(odd.height, 77);
  EXPECT_NEAR(mean(odd), mean(tex), 1e-4);
  // Growing interpolates: 2x up then 2x down gives back the image closely.
  const Image small = load_image(texture("marble_pink.png"));
  const Image up = resize_bilinear(small, 256, 256);
  EXPECT_GT(psnr(resize_bilinear(up, 128, 128), small), 35.0);
  EXPECT_THROW(resize_bilinear(small, 0, 5), InvalidArgument);
}

TEST(Helpers, Psnr) {
  const Image tex = load_image(texture("sand.png"));
  EXPECT_TRUE(std::isinf(psnr(tex, tex)));
  Image shifted = tex;
  for (RGB& p : shifted.pixels)
    for (float& v : p) v += 2.f / 255.f;  // MSE = 4 on the 0..255 scale
  EXPECT_NEAR(psnr(tex, shifted), 10.0 * std::log10(255.0 * 255.0 / 4.0), 1e-3);
  EXPECT_THROW(psnr(tex, resize_bilinear(tex, 10, 10)), InvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// Image <-> planar grid

// The analysis grid of section 4.6 for an m x m sample: K levels, base r = m / 2^(K-1) rows.
FaceHierarchy sample_grid(int m, int K) {
  return FaceHierarchy::planar_grid(m >> (K - 1), 0, 0, m, m, K);
}

TEST(Raster, RoundTripOnRealTexturesKeepsDetail) {
  const int K = 4;
  for (const std::string name : {"marble_pink.png", "walnut_burl.png", "leaves.png", "burlwood.png",
                                 "wood_grain.png", "granite.png", "gravel.png"}) {
    SCOPED_TRACE(name);
    const Image img = load_image(texture(name));
    const FaceHierarchy H = sample_grid(img.width, K);
    const HierarchyLevel& L = H.finest();
    const FaceSignal s = sample_image_onto_level(img, L);
    std::vector<std::uint8_t> cov;
    const Image back = rasterise_level(L, s, img.width, img.height, 0, 0, &cov);
    const double p = psnr(back, img);
    // PSNR over the pixels that a face covers (the rest is the zig-zag border, filled).
    double se = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < cov.size(); ++i)
      if (cov[i]) {
        ++n;
        for (int c = 0; c < 3; ++c) se += std::pow(255.0 * (back.pixels[i][c] - img.pixels[i][c]), 2);
      }
    const double p_cov = 10 * std::log10(255.0 * 255.0 / (se / (3.0 * n)));
    std::printf("[ round trip ] %-16s %3d px  finest %6d faces  PSNR %.2f dB (covered %.1f%%: %.2f dB)\n",
                name.c_str(), img.width, L.num_faces(), p, 100.0 * n / cov.size(), p_cov);
    if (name == "marble_pink.png") EXPECT_GE(p, 30.0);
    EXPECT_GE(p_cov, p);
    EXPECT_GT(n, cov.size() * 8 / 10);
  }
}

TEST(Raster, SamplingFollowsTheGeometryConvention) {
  // Image value = row / (H - 1) in red, column / (W - 1) in green.
  const int W = 64, Hh = 64;
  Image ramp(W, Hh);
  for (int y = 0; y < Hh; ++y)
    for (int x = 0; x < W; ++x) ramp.at(x, y) = {float(y) / (Hh - 1), float(x) / (W - 1), 0.5f};
  const FaceHierarchy H = sample_grid(W, 3);
  const HierarchyLevel& L = H.finest();
  const FaceSignal s = sample_image_onto_level(ramp, L);
  ASSERT_EQ(s.size(), static_cast<std::size_t>(L.num_faces()));
  int checked = 0;
  for (Index f = 0; f < L.num_faces(); ++f) {
    const Vec3& c = L.centroid[f];
    if (c.x < 1 || c.x > W - 1 || c.y < 1 || c.y > Hh - 1) continue;
    // y up: the top row (y near H) is image row 0.
    EXPECT_NEAR(s[f][0], (Hh - c.y - 0.5) / (Hh - 1), 1e-5);
    EXPECT_NEAR(s[f][1], (c.x - 0.5) / (W - 1), 1e-5);
    ++checked;
  }
  EXPECT_GT(checked, L.num_faces() / 2);
}

TEST(Raster, SharedEdgesThroughPixelCentresGoToExactlyOneFace) {
  // A 4 x 4 square cut along each diagonal; four pixel centres lie on each diagonal.
  for (int diag = 0; diag < 2; ++diag) {
    SCOPED_TRACE(diag);
    TriMesh m;
    m.positions = {{0, 0, 0}, {4, 0, 0}, {4, 4, 0}, {0, 4, 0}};
    if (diag == 0)
      m.faces = {{0, 1, 2}, {0, 2, 3}};  // lower-right, upper-left
    else
      m.faces = {{0, 1, 3}, {1, 2, 3}};  // lower-left, upper-right
    const FaceHierarchy H = FaceHierarchy::from_base(m, 1, SubdivisionRule::kMidpoint);
    const FaceSignal s = {{1, 0, 0}, {0, 1, 0}};
    std::vector<std::uint8_t> cov;
    const Image img = rasterise_level(H.level(0), s, 4, 4, 0, 0, &cov);
    EXPECT_EQ(std::count(cov.begin(), cov.end(), 1), 16);
    int red = 0;
    for (const RGB& p : img.pixels) red += p[0] == 1.f;
    // Top-left rule with y up: the face to whose left/top edge the diagonal is gets the centres.
    // Diagonal 0 (0,0)-(4,4): 6 strictly below + 4 on it go to the lower-right face.
    // Diagonal 1 (4,0)-(0,4): 6 strictly below go to the lower-left face, the 4 on it not.
    EXPECT_EQ(red, diag == 0 ? 10 : 6);
    // Reversing the face order does not change who wins on the shared edge.
    std::swap(m.faces[0], m.faces[1]);
    const FaceHierarchy H2 = FaceHierarchy::from_base(m, 1, SubdivisionRule::kMidpoint);
    const Image img2 = rasterise_level(H2.level(0), {s[1], s[0]}, 4, 4);
    EXPECT_EQ(img2.pixels, img.pixels);
  }
}

TEST(Raster, ConstantSignalFillsTheBorderAndWindowOffsets) {
  const FaceHierarchy H = sample_grid(32, 3);
  const HierarchyLevel& L = H.finest();
  const FaceSignal s(L.num_faces(), RGB{0.25f, 0.5f, 0.75f});
  std::vector<std::uint8_t> cov;
  const Image img = rasterise_level(L, s, 32, 32, 0, 0, &cov);
  EXPECT_LT(std::count(cov.begin(), cov.end(), 1), 32 * 32);  // zig-zag borders exist
  for (const RGB& p : img.pixels) ASSERT_EQ(p, (RGB{0.25f, 0.5f, 0.75f}));
  // A window shifted by (8, -4) shows the same faces shifted: pixel (i, j) of the shifted
  // raster is pixel (i + 8, j + 4) of the full one (y up, so -4 in y is 4 rows down).
  FaceSignal idx(L.num_faces());
  for (Index f = 0; f < L.num_faces(); ++f) idx[f] = {float(f), 0, 0};
  std::vector<std::uint8_t> cov_full, cov_win;
  const Image full = rasterise_level(L, idx, 32, 32, 0, 0, &cov_full);
  const Image win = rasterise_level(L, idx, 16, 16, 8, 12, &cov_win);
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 16; ++i) {
      ASSERT_EQ(cov_win[j * 16 + i], cov_full[(j + 4) * 32 + i + 8]);
      if (cov_win[j * 16 + i]) ASSERT_EQ(win.at(i, j), full.at(i + 8, j + 4));
    }
  // Every covered pixel's face contains the pixel centre (check against the centroid distance).
  for (int j = 0; j < 32; ++j)
    for (int i = 0; i < 32; ++i)
      if (cov_full[j * 32 + i]) {
        const Vec3& c = L.centroid[static_cast<Index>(full.at(i, j)[0])];
        ASSERT_LT(std::hypot(c.x - (i + 0.5), c.y - (32 - j - 0.5)), 2.0 / std::sqrt(3.0));
      }
}

// The inverse render (rasterise_level_inverse) undoes the section-4.6 resampling: the image
// comes back, where the nearest face (rasterise_level) loses the top octave. On the grid of a
// `synth --plane m` result (plane_target: one base triangle wider on each side, so that every
// pixel has face centroids around it).
TEST(Raster, InverseRenderReturnsTheResampledImage) {
  const int K = 4;
  for (const std::string name : {"marble_pink.png", "gravel.png"}) {
    SCOPED_TRACE(name);
    Image img = load_image(texture(name));
    if (img.width > 128) {  // a 128 px crop keeps the test fast
      Image c(128, 128);
      for (int y = 0; y < 128; ++y)
        for (int x = 0; x < 128; ++x) c.at(x, y) = img.at(x, y);
      img = c;
    }
    const int m = img.width;
    const double side0 = 2.0 * (1 << (K - 1)) / std::sqrt(3.0);
    {
      const FaceHierarchy H = FaceHierarchy::planar_grid(m >> (K - 1), -side0, 0, m + side0, m, K);
      const FaceSignal s = sample_image_onto_level(img, H.finest());
      const Image inv = rasterise_level_inverse(H.finest(), s, m, m);
      const Image near = rasterise_level(H.finest(), s, m, m);
      double worst = 0;
      for (std::size_t i = 0; i < img.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) worst = std::max(worst, double(std::abs(inv.pixels[i][c] - img.pixels[i][c])));
      EXPECT_LT(255 * worst, 0.05) << "the inverse render is the image to well under one code";
      EXPECT_GT(psnr(inv, img), psnr(near, img) + 20) << "the nearest face is far from it";
      // Resampling the inverse render gives the signal back.
      const FaceSignal again = sample_image_onto_level(inv, H.finest());
      double d = 0;
      for (std::size_t f = 0; f < s.size(); ++f)
        for (int c = 0; c < 3; ++c) d = std::max(d, double(std::abs(again[f][c] - s[f][c])));
      EXPECT_LT(255 * d, 0.05);
    }
  }
}

TEST(Raster, InverseRenderOfAnArbitrarySignalIsBoundedAndDeterministic) {
  const FaceHierarchy H = sample_grid(32, 3);
  const HierarchyLevel& L = H.finest();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  FaceSignal s(L.num_faces());
  for (RGB& v : s) v = {u(rng), u(rng), u(rng)};
  const Image a = rasterise_level_inverse(L, s, 32, 32), b = rasterise_level_inverse(L, s, 32, 32);
  EXPECT_EQ(a.pixels, b.pixels);
  for (const RGB& p : a.pixels)
    for (float v : p) ASSERT_TRUE(v >= 0.f && v <= 1.f);
  // A constant stays that constant.
  const Image c = rasterise_level_inverse(L, FaceSignal(L.num_faces(), RGB{0.25f, 0.5f, 0.75f}), 32, 32);
  for (const RGB& p : c.pixels) ASSERT_NEAR(p[1], 0.5f, 1e-5f);
  EXPECT_THROW(rasterise_level_inverse(L, FaceSignal(3), 32, 32), InvalidArgument);
  EXPECT_THROW(rasterise_level_inverse(L, s, 0, 32), InvalidArgument);
}

TEST(Raster, Errors) {
  const FaceHierarchy H = sample_grid(16, 2);
  const HierarchyLevel& L = H.finest();
  const FaceSignal s(L.num_faces(), RGB{0, 0, 0});
  EXPECT_THROW(rasterise_level(L, FaceSignal(3), 16, 16), InvalidArgument);
  EXPECT_THROW(rasterise_level(L, s, 0, 16), InvalidArgument);
  EXPECT_THROW(rasterise_level(L, s, 16, 16, 100, 100), InvalidArgument);
  EXPECT_THROW(sample_image_onto_level(Image(), L), InvalidArgument);
}

}  // namespace
}  // namespace surftex
