#include "surftex/pipeline/job.h"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <memory>

#include "surftex/core/atomic_file.h"
#include "surftex/core/error.h"
#include "surftex/core/limits.h"
#include "surftex/eval/metrics.h"
#include "surftex/image/image.h"
#include "surftex/mesh/export.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/remesh.h"
#include "surftex/render/render.h"
#include "surftex/synth/targets.h"

namespace surftex {

namespace {

std::string extension_of(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

void check_writable(const std::string& path) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IoError("cannot write '" + path + "': directory '" + dir.string() + "' does not exist (create it first)");
  if (::access(dir.c_str(), W_OK) != 0)
    throw IoError("cannot write '" + path + "': directory '" + dir.string() + "' is not writable");
  if (fs::is_directory(path, ec)) throw IoError("cannot write '" + path + "': it is a directory");
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void validate(const SynthJob& job) {
  if (job.sample.empty()) throw InvalidArgument("no sample image given: pass --sample IMAGE");
  if (job.mesh && job.plane) throw InvalidArgument("give either --mesh or --plane, not both");
  if (!job.mesh && !job.plane) throw InvalidArgument("nothing to texture: pass --mesh FILE or --plane N");
  if (job.plane) {
    if (*job.plane <= 0) throw InvalidArgument("--plane needs a positive size in pixels (got " + std::to_string(*job.plane) + ")");
    if (*job.plane > kMaxPlane)
      throw InvalidArgument("--plane " + std::to_string(*job.plane) + " is too large (at most " + std::to_string(kMaxPlane) + ")");
    if (job.faces || job.scale) throw InvalidArgument("--faces and --scale apply to --mesh; --plane N sets the size itself");
  }
  if (job.faces && job.scale) throw InvalidArgument("give either --faces or --scale, not both");
  if (job.faces) check_faces(*job.faces);
  if (job.scale && !(*job.scale > 0 && std::isfinite(*job.scale)))
    throw InvalidArgument("--scale must be a positive length in mesh units");
  check_levels(job.levels);
  check_range(job.synthesis.passes, 1, kMaxPasses, "--passes must be between 1 and " + std::to_string(kMaxPasses));
  check_range(job.synthesis.penalty_base, 1.0, kMaxPenaltyBase,
              "--penalty must be a number in [1, 1e6] (1 turns the count penalty off)");
  check_levels(job.synthesis.coherent_from_level, "--approx-from");
  if (job.outputs.empty()) throw InvalidArgument("no output given: pass --out FILE (.ply, .glb or .png)");
  for (const std::string& o : job.outputs) {
    const std::string e = extension_of(o);
    if (e != ".ply" && e != ".glb" && e != ".png")
      throw InvalidArgument("unknown output type '" + o + "': use a .ply, .glb or .png file name");
    check_writable(o);
  }
  if (job.stats) {
    if (extension_of(*job.stats) != ".json") throw InvalidArgument("--stats needs a .json file name (got '" + *job.stats + "')");
    check_writable(*job.stats);
  }
  resolve_neighbourhood_sizes(job.neighbourhood_sizes, job.levels);
  const DirectionSpec& d = job.synthesis.direction;
  if (d.enabled()) {
    check_symmetry(d.symmetry);
    if (d.kind == DirectionKind::kAngle && !job.plane)
      throw InvalidArgument("--direction DEG applies to --plane N; on a mesh use x, y, z or a FILE of vectors");
    const Method m = job.synthesis.method;
    if (m == Method::kTriplanar || m == Method::kWeiLevoy || m == Method::kNoReplacement)
      throw InvalidArgument("--direction works with the methods paper, greedy and random-init (not " + to_string(m) + ")");
  }
}

SynthJobReport run_synth_job(const SynthJob& job) {
  validate(job);
  const auto t_start = std::chrono::steady_clock::now();
  SynthJobReport rep;
  SynthStats& st = rep.stats;
  auto warn = [&](const std::string& w) {
    st.warnings.push_back(w);
    if (job.warn) job.warn(w);
  };
  auto stage = [&](const char* s) {
    if (job.stage) job.stage(s);
  };

  // --- load
  stage("load");
  auto t0 = std::chrono::steady_clock::now();
  const Image raw = load_image(job.sample);
  int K = job.levels;
  std::vector<std::string> sample_warnings;
  const Image sample = prepare_sample(raw, K, sample_warnings);
  for (const auto& w : sample_warnings) warn(w);
  TriMesh surface;
  if (job.mesh) {
    MeshReadReport mr;
    surface = load_mesh(*job.mesh, MeshReadOptions{}, &mr);
    for (const auto& w : mr.warnings) warn(*job.mesh + ": " + w);
  }
  st.seconds.load = seconds_since(t0);

  // --- analysis, on a second thread while the surface is remeshed: the exemplar and its
  // search structures depend on the sample alone, and the remesh runs on one thread (CGAL,
  // then the regularisation). Its seconds are its own, spent alongside the remesh.
  ExemplarOptions eo;
  eo.levels = K;
  eo.neighbourhood_sizes = job.neighbourhood_sizes;
  if (job.synthesis.direction.enabled()) eo.grid_angles = direction_grid_angles(job.synthesis.direction);
  struct Analysis {
    std::unique_ptr<Exemplar> ex;
    PreparedSearches searches;
    double seconds = 0;
  };
  // (A new thread starts from OMP_NUM_THREADS, not from the caller's omp_set_num_threads: pass
  // it on, so that a caller who asked for one thread gets no more.)
  const int threads = omp_get_max_threads();
  auto analysis = std::async(std::launch::async, [&sample, &eo, &job, threads] {
    omp_set_num_threads(threads);
    const auto t = std::chrono::steady_clock::now();
    Analysis a;
    a.ex = std::make_unique<Exemplar>(sample, eo);
    if (job.synthesis.method != Method::kTriplanar)  // (triplanar mapping searches nothing)
      a.searches = prepare_searches(*a.ex, job.synthesis.search, job.synthesis.direction.enabled());
    a.seconds = seconds_since(t);
    return a;
  });

  // --- remesh (and the target hierarchy)
  stage("remesh");
  t0 = std::chrono::steady_clock::now();
  FaceHierarchy target;
  if (job.mesh) {
    const std::int64_t finest =
        job.faces ? *job.faces : job.scale ? faces_for_scale(surface, *job.scale, sample.width) : kDefaultFaces;
    RemeshOptions ro;
    ro.target_faces = base_target_faces(finest, K);
    TriMesh base = remesh_to_base(surface, ro);
    target = FaceHierarchy::from_base(std::move(base), K, SubdivisionRule::kButterfly);
    if (target.base_colour_conflicts() > 0)
      warn("the remeshed base has " + std::to_string(target.base_colour_conflicts()) +
           " two-colouring conflicts (odd-valence vertices); their faces get an approximate pyramid");
  } else {
    target = plane_target(*job.plane, K);
  }
  const PyramidOps target_ops(target);
  st.seconds.remesh = seconds_since(t0);

  // --- analysis (usually done by now)
  stage("analysis");
  const Analysis A = analysis.get();
  const Exemplar& ex = *A.ex;
  st.seconds.analysis = A.seconds;

  // --- synthesis
  stage("synthesis");
  t0 = std::chrono::steady_clock::now();
  const bool prepared = !A.searches.level.empty() || !A.searches.oriented.empty();
  const SynthesisResult R = synthesize(ex, target, target_ops, job.synthesis, prepared ? &A.searches : nullptr);
  st.seconds.synthesis = seconds_since(t0);

  st.levels = K;
  for (int k = 0; k < K; ++k) {
    st.faces_per_level.push_back(target.level(k).num_faces());
    st.analysis_faces_per_level.push_back(static_cast<std::int64_t>(ex.candidates(k).size()));
  }
  st.histogram_w1 = 255.0 * histogram_w1(R.G.back(), target.finest().area, ex.face_values(K - 1), {});

  // --- write
  stage("write");
  t0 = std::chrono::steady_clock::now();
  const TriMesh& fine = target.finest().mesh;
  const FaceColours colours = to_face_colours(R.G.back());
  for (const std::string& out : job.outputs) {
    const std::string e = extension_of(out);
    if (e == ".ply") {
      write_ply(out, fine, colours);
    } else if (e == ".glb") {
      write_glb(out, fine, colours);
    } else if (job.mesh) {
      save_png(render_preview(fine, colours), out);
    } else {
      save_png(plane_image(target, R.G.back(), *job.plane), out);
    }
    rep.written.push_back(out);
  }
  st.seconds.write = seconds_since(t0);
  st.seconds.total = seconds_since(t_start);

  st.seed = job.synthesis.seed;
  st.method = to_string(job.synthesis.method);
  st.search = to_string(job.synthesis.search);
  if (job.synthesis.search == SearchKind::kApprox) st.approx_from_level = job.synthesis.coherent_from_level;
  st.penalty_base = job.synthesis.penalty_base;
  st.passes = job.synthesis.passes;
  st.sample = {job.sample, raw.width, raw.height, sample.width};
  st.mesh = job.mesh;
  st.plane = job.plane.value_or(0);
  for (int k = 0; k < K; ++k) {
    const auto& c = R.levels[k].counts;
    if (c.empty()) continue;
    std::uint32_t mx = 0;
    std::size_t unused = 0;
    double sum = 0;
    for (std::uint32_t x : c) mx = std::max(mx, x), unused += x == 0, sum += x;
    st.reuse.push_back({k, static_cast<double>(mx), sum / c.size(), static_cast<double>(unused) / c.size()});
  }
  for (int k = 0; k < K; ++k) {
    st.seconds_per_level.push_back(R.levels[k].seconds);
    st.searches_per_level.push_back(R.levels[k].searches);
  }
  rep.stats_json = to_json(st);
  if (job.stats) {
    write_file_atomically(*job.stats, rep.stats_json);
    rep.written.push_back(*job.stats);
  }
  return rep;
}

}  // namespace surftex
