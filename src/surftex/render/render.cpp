#include "surftex/render/render.h"

#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "surftex/core/error.h"

namespace surftex {
namespace {

// One OSMesa context bound to one colour buffer, current on this thread while it lives.
class OffscreenContext {
 public:
  OffscreenContext(int width, int height) : pixels_(static_cast<std::size_t>(width) * height * 4) {
    ctx_ = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (!ctx_) throw Error("render_preview: cannot create an OSMesa context (is Mesa's libOSMesa installed and working?)");
    if (!OSMesaMakeCurrent(ctx_, pixels_.data(), GL_UNSIGNED_BYTE, width, height)) {
      OSMesaDestroyContext(ctx_);
      throw Error("render_preview: cannot bind a " + std::to_string(width) + " x " + std::to_string(height) +
                  " OSMesa buffer (out of memory, or larger than Mesa allows: lower width/height/supersample)");
    }
  }
  ~OffscreenContext() {
    OSMesaMakeCurrent(nullptr, nullptr, GL_UNSIGNED_BYTE, 0, 0);
    OSMesaDestroyContext(ctx_);
  }
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  /// RGBA bytes, row 0 at the BOTTOM (OpenGL's convention).
  const std::vector<std::uint8_t>& pixels() const { return pixels_; }

 private:
  OSMesaContext ctx_ = nullptr;
  std::vector<std::uint8_t> pixels_;
};

void check_options(const RenderOptions& o) {
  auto bad = [](const std::string& what) { throw InvalidArgument("render_preview: " + what); };
  if (o.width < 1 || o.width > 8192 || o.height < 1 || o.height > 8192) {
    bad("width and height must be in 1..8192, got " + std::to_string(o.width) + " x " + std::to_string(o.height));
  }
  if (o.supersample < 1 || o.supersample > 4) bad("supersample must be in 1..4, got " + std::to_string(o.supersample));
  if (static_cast<long>(o.width) * o.supersample > 16384 || static_cast<long>(o.height) * o.supersample > 16384) {
    bad("width/height times supersample must be at most 16384 (Mesa's limit)");
  }
  if (!(o.fov_deg > 0 && o.fov_deg < 170)) bad("fov_deg must be in (0, 170), got " + std::to_string(o.fov_deg));
  if (!(o.fill > 0 && o.fill <= 1)) bad("fill must be in (0, 1], got " + std::to_string(o.fill));
  if (!(o.elevation_deg >= -90 && o.elevation_deg <= 90)) {
    bad("elevation_deg must be in [-90, 90], got " + std::to_string(o.elevation_deg));
  }
  if (!std::isfinite(o.azimuth_deg)) bad("azimuth_deg must be finite");
  if (!(o.ambient >= 0 && o.key >= 0 && o.ambient <= 1 && o.key <= 1)) bad("ambient and key must be in [0, 1]");
  for (const float c : o.background) {
    if (!(c >= 0 && c <= 1)) bad("background channels must be in [0, 1]");
  }
}

// Column-major 4 x 4 matrices, as glLoadMatrixd wants them.
using Mat4 = std::array<double, 16>;

Mat4 look_at(const Vec3& eye, const Vec3& target, const Vec3& up_hint) {
  const Vec3 f = normalized(target - eye);
  const Vec3 s = normalized(cross(f, up_hint));
  const Vec3 u = cross(s, f);
  return {s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0,
          -dot(s, eye), -dot(u, eye), dot(f, eye), 1};
}

Mat4 perspective(double fovy_rad, double aspect, double near, double far) {
  const double f = 1.0 / std::tan(fovy_rad / 2);
  Mat4 m{};
  m[0] = f / aspect;
  m[5] = f;
  m[10] = (far + near) / (near - far);
  m[11] = -1;
  m[14] = 2 * far * near / (near - far);
  return m;
}

}  // namespace

Image render_preview(const TriMesh& mesh, const FaceSignal& colours, const RenderOptions& options) {
  check_options(options);
  if (mesh.faces.empty()) throw InvalidArgument("render_preview: the mesh has no faces");
  if (colours.size() != mesh.faces.size()) {
    throw InvalidArgument("render_preview: " + std::to_string(colours.size()) + " colours for " +
                          std::to_string(mesh.faces.size()) + " faces (need one colour per face)");
  }
  if (mesh.faces.size() > static_cast<std::size_t>(std::numeric_limits<GLsizei>::max() / 3)) {
    throw InvalidArgument("render_preview: too many faces for one draw call");
  }
  const Index nv = mesh.num_vertices();
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (const Index v : mesh.faces[f]) {
      if (v < 0 || v >= nv) {
        throw InvalidArgument("render_preview: face " + std::to_string(f) + " has vertex index " +
                              std::to_string(v) + ", outside 0.." + std::to_string(nv - 1));
      }
      const Vec3& p = mesh.positions[v];
      if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) {
        throw InvalidArgument("render_preview: vertex " + std::to_string(v) + " has a NaN or infinite coordinate");
      }
      lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
      hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
    }
  }

  // Bounding sphere about the box centre; geometry is sent relative to it, so float is enough.
  const Vec3 centre = (lo + hi) * 0.5;
  double radius = 0;
  for (const auto& face : mesh.faces) {
    for (const Index v : face) radius = std::max(radius, distance(mesh.positions[v], centre));
  }
  if (!(radius > 0)) radius = 1;

  // Unwelded arrays: each corner carries its face's normal and colour (flat shading).
  const std::size_t nc = 3 * mesh.faces.size();
  std::vector<float> pos(3 * nc), nrm(3 * nc), col(3 * nc);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const Vec3 n = face_normal(mesh, static_cast<Index>(f));
    for (int i = 0; i < 3; ++i) {
      const std::size_t c = 3 * f + i;
      const Vec3 p = mesh.positions[mesh.faces[f][i]] - centre;
      for (int k = 0; k < 3; ++k) {
        pos[3 * c + k] = static_cast<float>(p[k]);
        nrm[3 * c + k] = static_cast<float>(n[k]);
        const float v = colours[f][k];
        col[3 * c + k] = v >= 0.f ? std::min(v, 1.f) : 0.f;  // NaN -> 0
      }
    }
  }

  // Camera: the sphere's angular radius is set so that it fills `fill` of the smaller side.
  const int s = options.supersample;
  const int w = options.width * s, h = options.height * s;
  const double aspect = static_cast<double>(options.width) / options.height;
  const double fovy = options.fov_deg * std::numbers::pi / 180;
  const double half_small = aspect >= 1 ? fovy / 2 : std::atan(std::tan(fovy / 2) * aspect);
  const double dist = radius / std::sin(std::atan(options.fill * std::tan(half_small)));
  const double az = options.azimuth_deg * std::numbers::pi / 180, el = options.elevation_deg * std::numbers::pi / 180;
  const Vec3 dir{std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az)};
  const Vec3 up = std::abs(std::cos(el)) < 1e-6 ? Vec3{-std::sin(az), 0, -std::cos(az)} * (el > 0 ? 1.0 : -1.0)
                                                 : Vec3{0, 1, 0};
  const Mat4 view = look_at(dir * dist, Vec3{}, up);
  const Mat4 proj = perspective(fovy, aspect, (dist - radius) * 0.99, (dist + radius) * 1.01);

  OffscreenContext context(w, h);
  glViewport(0, 0, w, h);
  glClearColor(options.background[0], options.background[1], options.background[2], 1.f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glDisable(GL_DITHER);  // dithering would make the bytes depend on more than the input
  glShadeModel(GL_FLAT);

  glMatrixMode(GL_PROJECTION);
  glLoadMatrixd(proj.data());
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  // Light position is transformed by the modelview at the time it is set: identity = eye space.
  const Vec3 l = normalized(Vec3{-0.4, 0.6, 1.0});
  const GLfloat light_dir[4] = {static_cast<GLfloat>(l.x), static_cast<GLfloat>(l.y), static_cast<GLfloat>(l.z), 0.f};
  const GLfloat key[4] = {options.key, options.key, options.key, 1.f};
  const GLfloat zero[4] = {0.f, 0.f, 0.f, 1.f};
  const GLfloat ambient[4] = {options.ambient, options.ambient, options.ambient, 1.f};
  glEnable(GL_LIGHTING);
  glEnable(GL_LIGHT0);
  glLightfv(GL_LIGHT0, GL_POSITION, light_dir);
  glLightfv(GL_LIGHT0, GL_DIFFUSE, key);
  glLightfv(GL_LIGHT0, GL_AMBIENT, zero);
  glLightfv(GL_LIGHT0, GL_SPECULAR, zero);
  glLightModelfv(GL_LIGHT_MODEL_AMBIENT, ambient);
  glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
  glEnable(GL_COLOR_MATERIAL);
  glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE);
  glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, zero);
  glMaterialfv(GL_FRONT_AND_BACK, GL_EMISSION, zero);
  glLoadMatrixd(view.data());

  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_NORMAL_ARRAY);
  glEnableClientState(GL_COLOR_ARRAY);
  glVertexPointer(3, GL_FLOAT, 0, pos.data());
  glNormalPointer(GL_FLOAT, 0, nrm.data());
  glColorPointer(3, GL_FLOAT, 0, col.data());
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(nc));
  glFinish();
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR) throw Error("render_preview: OpenGL error " + std::to_string(err) + " while drawing");

  // Box-average s x s blocks and flip rows (GL row 0 is the bottom, Image row 0 the top).
  Image img;
  img.width = options.width;
  img.height = options.height;
  img.pixels.resize(static_cast<std::size_t>(img.width) * img.height);
  const auto& px = context.pixels();
  // Division, not a reciprocal: each value is then the float nearest to sum / (255 s^2), so a
  // uniform block of byte b gives exactly b / 255.f.
  const float denom = 255.f * static_cast<float>(s * s);
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      unsigned sum[3] = {0, 0, 0};
      for (int dy = 0; dy < s; ++dy) {
        const std::size_t row = static_cast<std::size_t>(h - 1 - (y * s + dy)) * w;
        for (int dx = 0; dx < s; ++dx) {
          const std::uint8_t* p = &px[4 * (row + x * s + dx)];
          sum[0] += p[0];
          sum[1] += p[1];
          sum[2] += p[2];
        }
      }
      img.pixels[static_cast<std::size_t>(y) * img.width + x] = {sum[0] / denom, sum[1] / denom, sum[2] / denom};
    }
  }
  return img;
}

Image render_preview(const TriMesh& mesh, const std::vector<std::array<std::uint8_t, 3>>& colours,
                     const RenderOptions& options) {
  return render_preview(mesh, face_signal_from_8bit(colours), options);
}

}  // namespace surftex
