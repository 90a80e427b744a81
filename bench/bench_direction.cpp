// Oriented synthesis benchmark (docs/direction.md "How it is measured"): planes at asked
// angles and a cylinder with the field along its axis, each against the isotropic run of the
// same sample, size and seed. Prints one JSON object per case on stdout: wall and CPU seconds
// (exemplar, search structures and synthesis; CPU summed over threads, steadier on a shared
// machine), W1 against the sample's pixels, angles and coherences (eval/orientation.h).
//
//   bench_direction [plane N (160)] [cylinder finest faces (50000)] [samples... (wood_grain bark)]
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <tuple>
#include <string>
#include <vector>

#include "../tests/test_util.h"

#include "surftex/eval/metrics.h"
#include "surftex/eval/orientation.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/image.h"
#include "surftex/synth/direction_field.h"
#include "surftex/synth/synthesize.h"
#include "surftex/synth/targets.h"

using namespace surftex;

namespace {

constexpr double kPi = 3.14159265358979323846;

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The cylinder's finest level unrolled as seen from outside: u = -angle * radius, v = height, one pixel per `px`
// mesh units; each pixel takes the face whose centroid falls in it (nearest filled pixel for
// the few left empty).
Image unroll(const HierarchyLevel& L, const FaceSignal& s, double px, double height) {
  const int W = static_cast<int>(2 * kPi / px), H = static_cast<int>(height / px);
  Image img(W, H);
  std::vector<char> filled(static_cast<std::size_t>(W) * H, 0);
  for (Index f = 0; f < L.num_faces(); ++f) {
    const Vec3& c = L.centroid[f];
    // Seen from outside (normals outward, y up), the angle grows to the left: mirror it, or
    // the unrolled image is the texture seen from inside (a mirror image).
    double t = -std::atan2(c.z, c.x);
    if (t < 0) t += 2 * kPi;
    const int x = std::min(W - 1, static_cast<int>(t / px)), y = std::min(H - 1, static_cast<int>(c.y / px));
    img.at(x, H - 1 - y) = s[f];
    filled[static_cast<std::size_t>(H - 1 - y) * W + x] = 1;
  }
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      if (!filled[static_cast<std::size_t>(y) * W + x])
        for (int d = 1; d < 4; ++d) {
          const int xs = (x + d) % W;
          if (filled[static_cast<std::size_t>(y) * W + xs]) {
            img.at(x, y) = img.at(xs, y);
            break;
          }
        }
  return img;
}

struct Case {
  double seconds = 0, w1 = 0, cpu = 0;
  OrientationReport o;
};

void print(const std::string& what, const std::string& sample, double asked, const Case& iso, const Case& dir) {
  std::printf(
      "{\"case\": \"%s\", \"sample\": \"%s\", \"asked_deg\": %.1f, \"seconds_iso\": %.2f, \"seconds_dir\": %.2f, "
      "\"time_ratio\": %.2f, \"w1_iso\": %.3f, \"w1_dir\": %.3f, \"angle_sample\": %.1f, \"angle_iso\": %.1f, "
      "\"angle_dir\": %.1f, \"angle_error_dir\": %.2f, \"coherence_sample\": %.3f, \"coherence_iso\": %.3f, "
      "\"coherence_dir\": %.3f, \"coherence_ratio_dir\": %.3f, \"cpu_iso\": %.2f, \"cpu_dir\": %.2f, \"cpu_ratio\": %.2f}\n",
      what.c_str(), sample.c_str(), asked, iso.seconds, dir.seconds, dir.seconds / iso.seconds, iso.w1, dir.w1,
      dir.o.angle_deg_sample, iso.o.angle_deg_result, dir.o.angle_deg_result, dir.o.angle_error_deg,
      dir.o.coherence_sample, iso.o.coherence_result, dir.o.coherence_result, dir.o.coherence_ratio, iso.cpu, dir.cpu,
      dir.cpu / iso.cpu);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 160;
  const std::int64_t cyl_faces = argc > 2 ? std::atoll(argv[2]) : 50000;
  std::vector<std::string> samples;
  for (int i = 3; i < argc; ++i) samples.push_back(argv[i]);
  if (samples.empty()) samples = {"wood_grain", "bark"};
  const int K0 = 4;
  for (const std::string& name : samples) {
    int K = K0;
    std::vector<std::string> warnings;
    const Image sample =
        prepare_sample(load_image(std::string(SURFTEX_REPO_DATA) + "/textures/" + name + ".png"), K, warnings);
    auto run = [&](const FaceHierarchy& target, const SynthesisOptions& opt) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::clock_t c0 = std::clock();
      ExemplarOptions eo;
      eo.levels = K;
      if (opt.direction.enabled()) eo.grid_angles = direction_grid_angles(opt.direction);
      const Exemplar ex(sample, eo);
      const PyramidOps ops(target);
      const PreparedSearches ps = prepare_searches(ex, opt.search, opt.direction.enabled());
      SynthesisResult R = synthesize(ex, target, ops, opt, &ps);
      const double s = seconds_since(t0);
      const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
      const double w1 = 255.0 * histogram_w1(R.G.back(), target.finest().area, sample.pixels, {});
      return std::make_pair(std::move(R), std::make_tuple(s, w1, cpu));
    };
    SynthesisOptions iso;
    auto levels_of = [](const SynthesisResult& R) {
      std::string s;
      for (const LevelRecord& l : R.levels)
        s += (s.empty() ? "" : ", ") + std::to_string(l.seconds) + " s / " + std::to_string(l.orientation_pairs) + " pairs";
      return s;
    };
    // Planes (n <= 0: none).
    for (int once = 0; once < (n > 0 ? 1 : 0); ++once) {
    const FaceHierarchy plane = plane_target(n, K);
    auto ri = run(plane, iso);
    Case ci{std::get<0>(ri.second), std::get<1>(ri.second), std::get<2>(ri.second), compare_orientation(plane_image(plane, ri.first.G.back(), n), sample, {})};
    for (double deg : {0.0, 30.0, 45.0, 90.0}) {
      SynthesisOptions o;
      o.direction.kind = DirectionKind::kAngle;
      o.direction.angle_deg = deg;
      o.direction.symmetry = 2;
      auto rd = run(plane, o);
      Case cd{std::get<0>(rd.second), std::get<1>(rd.second), std::get<2>(rd.second), compare_orientation(plane_image(plane, rd.first.G.back(), n), sample, deg)};
      print("plane " + std::to_string(n), name, deg, ci, cd);
      std::fprintf(stderr, "plane %s %.0f: levels %s | iso %s\n", name.c_str(), deg, levels_of(rd.first).c_str(),
                   levels_of(ri.first).c_str());
    }
    }
    // Cylinder, field along the axis (y): the sample's rightward axis runs along it.
    if (cyl_faces > 0) {
      const double height = 4.0;
      const int base_faces = static_cast<int>(cyl_faces >> (2 * (K - 1)));
      const int around = std::max(12, static_cast<int>(std::sqrt(base_faces * 2 * kPi / height * std::sqrt(3.0) / 4)));
      const FaceHierarchy cyl = FaceHierarchy::from_base(test::cylinder(around, height), K, SubdivisionRule::kButterfly);
      const double side = 2 * kPi / around / (1 << (K - 1));
      const double px = side * std::sqrt(3.0) / 2;  // one texel = one finest row, as in synthesis
      auto ri2 = run(cyl, iso);
      Case c1{std::get<0>(ri2.second), std::get<1>(ri2.second), std::get<2>(ri2.second),
              compare_orientation(unroll(cyl.finest(), ri2.first.G.back(), px, height), sample, 90.0)};
      SynthesisOptions o;
      o.direction.kind = DirectionKind::kAxis;
      o.direction.axis = 1;
      o.direction.symmetry = 2;
      auto rd2 = run(cyl, o);
      Case c2{std::get<0>(rd2.second), std::get<1>(rd2.second), std::get<2>(rd2.second),
              compare_orientation(unroll(cyl.finest(), rd2.first.G.back(), px, height), sample, 90.0)};
      std::fprintf(stderr, "cylinder %s: levels %s | iso %s\n", name.c_str(), levels_of(rd2.first).c_str(),
                   levels_of(ri2.first).c_str());
      // The same runs measured as eval measures mesh results: in the field's frames.
      const DirectionField field = compute_direction_field(cyl, o.direction);
      const OrientationReport mi = compare_mesh_orientation(cyl.finest(), ri2.first.G.back(), field.angle.back(), sample);
      const OrientationReport md = compare_mesh_orientation(cyl.finest(), rd2.first.G.back(), field.angle.back(), sample);
      std::fprintf(stderr, "cylinder %s in the field's frames (eval): error %.2f deg, coherence ratio %.3f (iso %.3f)\n",
                   name.c_str(), md.angle_error_deg, md.coherence_ratio, mi.coherence_ratio);
      print("cylinder " + std::to_string(cyl.finest().num_faces()) + " faces, --direction y (unrolled; asked = +90)",
            name, 90.0, c1, c2);
    }
  }
  return 0;
}
