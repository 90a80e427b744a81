#include "surftex/synth/direction_field.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <limits>
#include <cmath>
#include <complex>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "surftex/core/error.h"

namespace surftex {

namespace {
using C = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

C unit_or_zero(C z) {
  const double a = std::abs(z);
  return a > 1e-12 ? z / a : C{0, 0};
}

// Per level: the frames and, per halfedge h of face f, the factor that carries an n-direction
// of the face across h into f's frame, exp(i n (theta_f(E) - theta_g(E))) with E the shared
// edge (the discrete Levi-Civita connection), 0 on a boundary.
struct LevelFrames {
  std::vector<Vec3> e0, e1;
  std::vector<C> across;
};

LevelFrames level_frames(const HierarchyLevel& L, int n) {
  const Index nf = L.num_faces();
  LevelFrames F;
  F.e0.resize(nf);
  F.e1.resize(nf);
  F.across.assign(static_cast<std::size_t>(3) * nf, C{0, 0});
  for (Index f = 0; f < nf; ++f) {
    Vec3 nn;
    face_frame(L, f, F.e0[f], F.e1[f], nn);
  }
  #pragma omp parallel for schedule(static)
  for (Index f = 0; f < nf; ++f)
    for (int i = 0; i < 3; ++i) {
      const Index h = 3 * f + i;
      const Index g = L.conn.across(h);
      if (g == kNone) continue;
      const Vec3 E = L.mesh.positions[L.conn.target(h)] - L.mesh.positions[L.conn.source(h)];
      const double tf = std::atan2(dot(E, F.e1[f]), dot(E, F.e0[f]));
      const double tg = std::atan2(dot(E, F.e1[g]), dot(E, F.e0[g]));
      F.across[h] = std::polar(1.0, n * (tf - tg));
    }
  return F;
}

// Smoothing sweeps (Jacobi, so the result does not depend on the threads): every face takes
// the unit sum of its data term and its edge neighbours' directions carried into its frame.
void sweep(const HierarchyLevel& L, const LevelFrames& F, const std::vector<C>& data, double w, int sweeps,
           std::vector<C>& z) {
  const Index nf = L.num_faces();
  std::vector<C> next(z.size());
  for (int it = 0; it < sweeps; ++it) {
    #pragma omp parallel for schedule(static)
    for (Index f = 0; f < nf; ++f) {
      C s = w * data[f], first{0, 0};
      for (int i = 0; i < 3; ++i) {
        const Index g = L.conn.across(3 * f + i);
        if (g == kNone) continue;
        const C t = F.across[3 * f + i] * z[g];
        s += t;
        if (first == C{0, 0}) first = t;
      }
      // Where the sum cancels (a singularity the data forces, e.g. opposite a single vector on
      // a symmetric sphere), the face keeps its direction so far, or, without one yet, takes
      // its first neighbour's.
      next[f] = std::abs(s) > 1e-9 ? s / std::abs(s) : z[f] != C{0, 0} ? z[f] : first;
    }
    z.swap(next);
  }
}
// The finest face nearest a point (by centroid; ties to the lowest index, as a scan in index
// order gives): a uniform grid of about one centroid per cell, searched in growing shells.
class CentroidGrid {
 public:
  explicit CentroidGrid(const HierarchyLevel& L) : L_(L) {
    const Index nf = L.num_faces();
    lo_ = hi_ = L.centroid[0];
    for (const Vec3& c : L.centroid) {
      lo_ = {std::min(lo_.x, c.x), std::min(lo_.y, c.y), std::min(lo_.z, c.z)};
      hi_ = {std::max(hi_.x, c.x), std::max(hi_.y, c.y), std::max(hi_.z, c.z)};
    }
    const Vec3 ext = hi_ - lo_;
    // Cells of side (extent product / faces)^(1 / d) over the d axes the centroids span (a
    // plane spans two), so about one centroid per cell.
    const double eps = 1e-9 * norm(ext);
    double prod = 1;
    int d = 0;
    for (int a = 0; a < 3; ++a)
      if (comp(ext, a) > eps) prod *= comp(ext, a), ++d;
    cell_ = d == 0 ? 1.0 : std::max(std::pow(prod / std::max<Index>(nf, 1), 1.0 / d), 1e-300);
    for (int a = 0; a < 3; ++a) n_[a] = static_cast<int>(std::clamp(comp(ext, a) / cell_ + 1.0, 1.0, 4096.0));
    start_.assign(static_cast<std::size_t>(n_[0]) * n_[1] * n_[2] + 1, 0);
    std::vector<std::size_t> cell_of(nf);
    for (Index f = 0; f < nf; ++f) ++start_[(cell_of[f] = flat(L.centroid[f])) + 1];
    for (std::size_t i = 1; i < start_.size(); ++i) start_[i] += start_[i - 1];
    faces_.resize(nf);
    std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
    for (Index f = 0; f < nf; ++f) faces_[fill[cell_of[f]]++] = f;  // in index order per cell
  }

  Index nearest(const Vec3& p) const {
    int c[3];
    for (int a = 0; a < 3; ++a) c[a] = coord(p, a);
    Index best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int r = 0;; ++r) {
      // Cells not visited yet lie outside the block of shells 0 .. r - 1: on some axis at or
      // beyond index c - r or c + r, where cells exist. Their least distance to p bounds them.
      double bound = std::numeric_limits<double>::infinity();
      for (int a = 0; a < 3; ++a) {
        if (c[a] - r >= 0) bound = std::min(bound, std::max(0.0, comp(p, a) - (comp(lo_, a) + (c[a] - r + 1) * cell_)));
        if (c[a] + r <= n_[a] - 1) bound = std::min(bound, std::max(0.0, comp(lo_, a) + (c[a] + r) * cell_ - comp(p, a)));
      }
      if (bound == std::numeric_limits<double>::infinity() || (best >= 0 && bound > bd)) break;
      // Shell r (Chebyshev index distance r from c), clipped to the grid: only its surface.
      const int i0 = std::max(0, c[0] - r), i1 = std::min(n_[0] - 1, c[0] + r);
      const int j0 = std::max(0, c[1] - r), j1 = std::min(n_[1] - 1, c[1] + r);
      const int k0 = std::max(0, c[2] - r), k1 = std::min(n_[2] - 1, c[2] + r);
      for (int i = i0; i <= i1; ++i)
        for (int j = j0; j <= j1; ++j) {
          const bool side = std::abs(i - c[0]) == r || std::abs(j - c[1]) == r;
          for (int k = k0; k <= k1; ++k) {
            if (!side && std::abs(k - c[2]) != r) {
              if (k < c[2] + r && c[2] + r <= k1) k = c[2] + r - 1;  // jump to the far face
              else if (c[2] + r > k1) break;
              continue;
            }
            const std::size_t cell = (static_cast<std::size_t>(i) * n_[1] + j) * n_[2] + k;
            for (std::size_t q = start_[cell]; q < start_[cell + 1]; ++q) {
              const Index f = faces_[q];
              const double d = distance(L_.centroid[f], p);
              if (d < bd || (d == bd && f < best)) bd = d, best = f;
            }
          }
        }
    }
    return best;
  }

 private:
  static double comp(const Vec3& v, int a) { return a == 0 ? v.x : a == 1 ? v.y : v.z; }
  int coord(const Vec3& p, int a) const {
    const double t = std::floor((comp(p, a) - comp(lo_, a)) / cell_);
    return static_cast<int>(std::clamp(t, 0.0, static_cast<double>(n_[a] - 1)));
  }
  std::size_t flat(const Vec3& p) const {
    return (static_cast<std::size_t>(coord(p, 0)) * n_[1] + coord(p, 1)) * n_[2] + coord(p, 2);
  }
  const HierarchyLevel& L_;
  Vec3 lo_, hi_;
  double cell_ = 1;
  int n_[3] = {1, 1, 1};
  std::vector<std::size_t> start_;
  std::vector<Index> faces_;
};

// Per-face curvature (Rusinkiewicz 2004, section 3): the second fundamental form in the face's
// frame from the change of the vertex normals along its edges, then its principal direction of
// smaller |curvature| (angle in the frame) and the anisotropy weight (direction_field.h).
struct CurvatureData {
  double angle = 0, weight = 0;
};

std::vector<CurvatureData> curvature_data(const HierarchyLevel& L, const LevelFrames& F) {
  const Index nf = L.num_faces();
  const auto& P = L.mesh.positions;
  std::vector<Vec3> vn(P.size(), Vec3{0, 0, 0});
  Vec3 lo = P[0], hi = P[0];
  for (const Vec3& p : P) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  const double k0 = 1.0 / std::max(norm(hi - lo), 1e-300);
  for (Index f = 0; f < nf; ++f) {  // area-weighted: the unnormalised cross product
    const auto& t = L.mesh.faces[f];
    const Vec3 c = cross(P[t[1]] - P[t[0]], P[t[2]] - P[t[0]]);
    for (int i = 0; i < 3; ++i) vn[t[i]] = vn[t[i]] + c;
  }
  for (Vec3& v : vn) {
    const double l = norm(v);
    if (l > 0) v = v * (1.0 / l);
  }
  std::vector<CurvatureData> out(nf);
  #pragma omp parallel for schedule(static)
  for (Index f = 0; f < nf; ++f) {
    const auto& t = L.mesh.faces[f];
    const Vec3& u = F.e0[f];
    const Vec3& v = F.e1[f];
    // Unknowns (e, f, g); per edge i -> j two equations:
    //   eu e + ev f = dn.u,   eu f + ev g = dn.v   (eu, ev: the edge in the frame).
    double A[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, b[3] = {0, 0, 0};
    for (int i = 0; i < 3; ++i) {
      const Index a = t[i], c = t[(i + 1) % 3];
      const Vec3 e = P[c] - P[a], dn = vn[c] - vn[a];
      const double eu = dot(e, u), ev = dot(e, v), nu = dot(dn, u), nv = dot(dn, v);
      const double r1[3] = {eu, ev, 0}, r2[3] = {0, eu, ev};
      for (int p = 0; p < 3; ++p) {
        for (int q = 0; q < 3; ++q) A[p][q] += r1[p] * r1[q] + r2[p] * r2[q];
        b[p] += r1[p] * nu + r2[p] * nv;
      }
    }
    // Cramer's rule on the 3 x 3 normal equations.
    auto det3 = [](const double M[3][3]) {
      return M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
             M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
    };
    const double d = det3(A);
    if (!(std::abs(d) > 1e-300)) continue;
    double x[3];
    for (int col = 0; col < 3; ++col) {
      double M[3][3];
      for (int p = 0; p < 3; ++p)
        for (int q = 0; q < 3; ++q) M[p][q] = q == col ? b[p] : A[p][q];
      x[col] = det3(M) / d;
    }
    const double e = x[0], ff = x[1], g = x[2];
    const double m = 0.5 * (e + g), r = std::hypot(0.5 * (e - g), ff);
    const double k1 = m + r, k2 = m - r;          // k1 along theta1, k2 across it
    const double theta1 = 0.5 * std::atan2(2 * ff, e - g);
    const bool first_smaller = std::abs(k1) < std::abs(k2);
    const double ks = first_smaller ? std::abs(k1) : std::abs(k2), kb = first_smaller ? std::abs(k2) : std::abs(k1);
    out[f].angle = first_smaller ? theta1 : theta1 + 0.5 * kPi;
    out[f].weight = (kb - ks) / (kb + ks + k0);
  }
  return out;
}
}  // namespace

void check_symmetry(int s) {
  if (s != 1 && s != 2 && s != 4 && s != 6)
    throw InvalidArgument("--symmetry " + std::to_string(s) +
                          ": the sample's rotational symmetry must be 1, 2, 4 or 6 (wood grain 2, bricks 2 or 4, a hexagonal weave 6)");
}

DirectionSpec parse_direction(const std::string& arg, int symmetry) {
  check_symmetry(symmetry);
  DirectionSpec s;
  s.symmetry = symmetry;
  if (arg == "curvature") {
    s.kind = DirectionKind::kCurvature;
    return s;
  }
  if (arg == "x" || arg == "y" || arg == "z") {
    s.kind = DirectionKind::kAxis;
    s.axis = arg[0] - 'x';
    return s;
  }
  double deg = 0;
  const char* b = arg.data();
  const char* e = b + arg.size();
  const auto [ptr, ec] = std::from_chars(b, e, deg);
  if (!arg.empty() && ec == std::errc() && ptr == e) {
    if (!std::isfinite(deg)) throw InvalidArgument("--direction " + arg + ": the angle must be a finite number of degrees");
    s.kind = DirectionKind::kAngle;
    s.angle_deg = deg;
    return s;
  }
  std::ifstream in(arg, std::ios::binary);
  if (!in)
    throw InvalidArgument("--direction '" + arg +
                          "': not x, y, z, curvature, a number of degrees, nor a readable JSON file of {point, vector} "
                          "entries or PLY of per-vertex vx vy vz");
  if (arg.size() > 4) {
    std::string ext = arg.substr(arg.size() - 4);
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".ply") {
      in.close();
      s.vectors = read_ply_vertex_vectors(arg, &s.vertex_count);
      if (s.vectors.empty()) throw FormatError("--direction " + arg + ": every vertex's vector (vx, vy, vz) is zero");
      s.kind = DirectionKind::kVectors;
      return s;
    }
  }
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string what = "--direction " + arg + ": ";
  const std::string shape = "expected a JSON list of {\"point\": [x, y, z], \"vector\": [x, y, z]}";
  nlohmann::json j = nlohmann::json::parse(ss.str(), nullptr, false);
  if (j.is_discarded()) throw FormatError(what + "not valid JSON; " + shape);
  if (!j.is_array() || j.empty()) throw FormatError(what + shape + " with at least one entry");
  auto vec3 = [&](const nlohmann::json& v, std::size_t i, const char* key) {
    if (!v.is_object() || !v.contains(key) || !v[key].is_array() || v[key].size() != 3)
      throw FormatError(what + "entry " + std::to_string(i) + " has no \"" + key + "\" of three numbers; " + shape);
    Vec3 out;
    for (int c = 0; c < 3; ++c) {
      const auto& x = v[key][c];
      if (!x.is_number() || !std::isfinite(x.get<double>()))
        throw FormatError(what + "entry " + std::to_string(i) + ": \"" + key + "\" holds something that is not a finite number");
      (c == 0 ? out.x : c == 1 ? out.y : out.z) = x.get<double>();
    }
    return out;
  };
  for (std::size_t i = 0; i < j.size(); ++i) {
    DirectionVector dv{vec3(j[i], i, "point"), vec3(j[i], i, "vector")};
    if (!(norm(dv.vector) > 0)) throw FormatError(what + "entry " + std::to_string(i) + " has a zero vector");
    s.vectors.push_back(dv);
  }
  s.kind = DirectionKind::kVectors;
  return s;
}

void check_vertex_count(const DirectionSpec& spec, std::int64_t mesh_vertices) {
  if (spec.vertex_count >= 0 && spec.vertex_count != mesh_vertices)
    throw InvalidArgument("--direction: the PLY of vectors has " + std::to_string(spec.vertex_count) +
                          " vertices, the input mesh " + std::to_string(mesh_vertices) +
                          "; give one vector per vertex of the input, in its order");
}

void face_frame(const HierarchyLevel& L, Index f, Vec3& e0, Vec3& e1, Vec3& n) {
  const auto& t = L.mesh.faces[f];
  const Vec3& c = L.centroid[f];
  const Vec3 mid = (L.mesh.positions[t[0]] + L.mesh.positions[t[1]]) * 0.5;
  n = face_normal(L.mesh, f);
  const Vec3 d = mid - c;
  e0 = normalized(d - n * dot(d, n));
  e1 = cross(n, e0);
}

double angle_in_frame(const HierarchyLevel& L, Index f, const Vec3& v) {
  Vec3 e0, e1, n;
  face_frame(L, f, e0, e1, n);
  return std::atan2(dot(v, e1), dot(v, e0));
}

Vec3 DirectionField::vector(const FaceHierarchy& H, int k, Index f) const {
  const float a = angle[k][f];
  if (std::isnan(a)) return {};
  Vec3 e0, e1, n;
  face_frame(H.level(k), f, e0, e1, n);
  return e0 * std::cos(a) + e1 * std::sin(a);
}

DirectionField compute_direction_field(const FaceHierarchy& H, const DirectionSpec& spec,
                                       const DirectionFieldOptions& opt) {
  if (!spec.enabled()) throw InvalidArgument("no direction given");
  check_symmetry(spec.symmetry);
  const int K = H.num_levels();
  const int n = spec.symmetry;
  std::vector<LevelFrames> F;
  for (int k = 0; k < K; ++k) F.push_back(level_frames(H.level(k), n));

  // Data on the finest level: exp(i n t) scaled by the strength of the given direction there.
  const HierarchyLevel& fine = H.finest();
  const Index nff = fine.num_faces();
  std::vector<std::vector<C>> D(K);
  D[K - 1].assign(nff, C{0, 0});
  auto put = [&](Index f, const Vec3& v, double weight) {
    const Vec3& e0 = F[K - 1].e0[f];
    const Vec3& e1 = F[K - 1].e1[f];
    const double x = dot(v, e0), y = dot(v, e1);
    const double s = std::hypot(x, y);
    if (s > 1e-12) D[K - 1][f] += weight * std::polar(s / norm(v), n * std::atan2(y, x));
  };
  if (spec.kind == DirectionKind::kAxis || spec.kind == DirectionKind::kAngle) {
    Vec3 a;
    if (spec.kind == DirectionKind::kAxis) {
      a = {spec.axis == 0 ? 1.0 : 0.0, spec.axis == 1 ? 1.0 : 0.0, spec.axis == 2 ? 1.0 : 0.0};
    } else {
      for (Index f = 0; f < nff; ++f)
        if (std::abs(face_normal(fine.mesh, f).z) < 1.0 - 1e-6)
          throw InvalidArgument("--direction DEG applies to planes (--plane N); on a surface use x, y, z or a FILE");
      const double r = spec.angle_deg * kPi / 180.0;
      a = {std::cos(r), std::sin(r), 0.0};
    }
    for (Index f = 0; f < nff; ++f) put(f, a, 1.0);
  } else if (spec.kind == DirectionKind::kCurvature) {
    if (n % 2) throw InvalidArgument("--direction curvature: principal directions have no sign; use --symmetry 2, 4 or 6");
    const std::vector<CurvatureData> cd = curvature_data(fine, F[K - 1]);
    bool any = false;
    for (Index f = 0; f < nff; ++f)
      if (cd[f].weight > 0) {
        D[K - 1][f] = std::polar(cd[f].weight, n * cd[f].angle);
        any = true;
      }
    if (!any) throw InvalidArgument("--direction curvature: the surface is flat (or equally curved) everywhere; give x, y, z or a FILE");
  } else {
    if (spec.vectors.empty()) throw InvalidArgument("--direction FILE: the file holds no vectors");
    const CentroidGrid grid(fine);
    for (const DirectionVector& dv : spec.vectors) put(grid.nearest(dv.point), dv.vector, 1.0);
  }

  // Pull (Turk 2001): a parent sums its children's data, carried into its frame by the angle
  // of the child's e0 there.
  auto child_factor = [&](int k, Index c) {  // child (level k) -> parent (level k - 1)
    const Index p = parent_of(c);
    const Vec3& e0 = F[k].e0[c];
    return std::polar(1.0, n * std::atan2(dot(e0, F[k - 1].e1[p]), dot(e0, F[k - 1].e0[p])));
  };
  for (int k = K - 1; k >= 1; --k) {
    const Index nc = H.level(k - 1).num_faces();
    D[k - 1].assign(nc, C{0, 0});
    #pragma omp parallel for schedule(static)
    for (Index p = 0; p < nc; ++p)
      for (int s = 0; s < 4; ++s) {
        const Index c = 4 * p + s;
        D[k - 1][p] += child_factor(k, c) * D[k][c];
      }
  }
  // The data term of a face: its summed data, at most unit length (a face under many
  // consistent vectors is held firmly, one where the axis nearly vanishes weakly).
  for (auto& d : D)
    for (C& z : d) {
      const double a = std::abs(z);
      if (a > 1.0) z /= a;
    }

  // Diffuse on the coarsest level, then push up and smooth.
  std::vector<C> z(D[0].size());
  for (std::size_t f = 0; f < z.size(); ++f) z[f] = unit_or_zero(D[0][f]);
  sweep(H.level(0), F[0], D[0], opt.data_weight, opt.coarsest_sweeps, z);
  DirectionField out;
  out.symmetry = n;
  out.angle.resize(K);
  auto store = [&](int k, const std::vector<C>& zz) {
    auto& a = out.angle[k];
    a.resize(zz.size());
    const double period = 2.0 * kPi / n;
    for (std::size_t f = 0; f < zz.size(); ++f) {
      if (std::abs(zz[f]) < 1e-9) {
        a[f] = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      double t = std::arg(zz[f]) / n;
      t = std::fmod(t, period);
      if (t < 0) t += period;
      a[f] = static_cast<float>(t);
    }
  };
  store(0, z);
  for (int k = 1; k < K; ++k) {
    const Index nk = H.level(k).num_faces();
    std::vector<C> zk(nk);
    #pragma omp parallel for schedule(static)
    for (Index c = 0; c < nk; ++c) zk[c] = std::conj(child_factor(k, c)) * z[parent_of(c)];
    sweep(H.level(k), F[k], D[k], opt.data_weight, opt.level_sweeps, zk);
    store(k, zk);
    z.swap(zk);
  }
  return out;
}

}  // namespace surftex
