#include "surftex/pipeline/job.h"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "surftex/core/atomic_file.h"
#include "surftex/core/error.h"
#include "surftex/eval/metrics.h"
#include "surftex/image/image.h"
#include "surftex/mesh/export.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/mesh_stats.h"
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
  if (job.mesh && job.plane > 0) throw InvalidArgument("give either --mesh or --plane, not both");
  if (!job.mesh && job.plane <= 0) {
    if (job.plane < 0) throw InvalidArgument("--plane needs a positive size in pixels (got " + std::to_string(job.plane) + ")");
    throw InvalidArgument("nothing to texture: pass --mesh FILE or --plane N");
  }
  if (job.plane > 16384) throw InvalidArgument("--plane " + std::to_string(job.plane) + " is too large (at most 16384)");
  if (job.faces < 0) throw InvalidArgument("--faces must be positive (got " + std::to_string(job.faces) + ")");
  if (job.faces > 0 && job.scale > 0) throw InvalidArgument("give either --faces or --scale, not both");
  if (job.faces > 50'000'000) throw InvalidArgument("--faces " + std::to_string(job.faces) + " is too many (at most 50000000)");
  if (job.scale < 0 || !std::isfinite(job.scale)) throw InvalidArgument("--scale must be a positive length in mesh units");
  if (job.plane > 0 && (job.faces > 0 || job.scale > 0))
    throw InvalidArgument("--faces and --scale apply to --mesh; --plane N sets the size itself");
  if (job.levels < 1 || job.levels > 8)
    throw InvalidArgument("--levels must be between 1 and 8 (got " + std::to_string(job.levels) + ")");
  if (job.synthesis.passes < 1 || job.synthesis.passes > 16)
    throw InvalidArgument("--passes must be between 1 and 16 (got " + std::to_string(job.synthesis.passes) + ")");
  if (!(job.synthesis.penalty_base >= 1.0) || !std::isfinite(job.synthesis.penalty_base))
    throw InvalidArgument("--penalty must be a number >= 1 (1 turns the count penalty off)");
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
}

SynthJobReport run_synth_job(const SynthJob& job) {
  validate(job);
  const auto t_start = std::chrono::steady_clock::now();
  SynthJobReport rep;
  auto warn = [&](const std::string& w) {
    rep.warnings.push_back(w);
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
  rep.seconds_load = seconds_since(t0);

  // --- analysis, on a second thread while the surface is remeshed: the exemplar and its
  // search structures depend on the sample alone, and the remesh runs on one thread (CGAL,
  // then the regularisation). Its seconds are its own, spent alongside the remesh.
  ExemplarOptions eo;
  eo.levels = K;
  eo.neighbourhood_sizes = job.neighbourhood_sizes;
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
      a.searches = prepare_searches(*a.ex, job.synthesis.search);
    a.seconds = seconds_since(t);
    return a;
  });

  // --- remesh (and the target hierarchy)
  stage("remesh");
  t0 = std::chrono::steady_clock::now();
  FaceHierarchy target;
  std::optional<SurfaceReference> reference;  // the input surface, which every level samples
  if (job.mesh) {
    std::int64_t finest = job.faces;
    if (finest == 0 && job.scale > 0) finest = faces_for_scale(surface, job.scale, sample.width);
    if (finest == 0) finest = kDefaultFaces;
    RemeshOptions ro;
    ro.target_faces = base_target_faces(finest, K);
    TriMesh base = remesh_to_base(surface, ro);
    reference.emplace(surface);
    HierarchyOptions ho;
    ho.reference = &*reference;
    target = FaceHierarchy::from_base(std::move(base), K, SubdivisionRule::kButterfly, ho);
    if (target.base_colour_conflicts() > 0)
      warn("the remeshed base has " + std::to_string(target.base_colour_conflicts()) +
           " two-colouring conflicts (odd-valence vertices); their faces get an approximate pyramid");
  } else {
    target = plane_target(job.plane, K);
  }
  const PyramidOps target_ops(target);
  rep.seconds_remesh = seconds_since(t0);

  // --- analysis (usually done by now)
  stage("analysis");
  const Analysis A = analysis.get();
  const Exemplar& ex = *A.ex;
  rep.seconds_analysis = A.seconds;

  // --- synthesis
  stage("synthesis");
  t0 = std::chrono::steady_clock::now();
  const SynthesisResult R =
      synthesize(ex, target, target_ops, job.synthesis, A.searches.level.empty() ? nullptr : &A.searches);
  rep.seconds_synthesis = seconds_since(t0);

  rep.levels = K;
  for (int k = 0; k < K; ++k) {
    rep.faces_per_level.push_back(target.level(k).num_faces());
    rep.analysis_faces_per_level.push_back(static_cast<std::int64_t>(ex.candidates(k).size()));
  }
  rep.histogram_w1 = 255.0 * histogram_w1(R.G.back(), target.finest().area, ex.face_values(K - 1), {});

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
      save_png(plane_image(target, R.G.back(), job.plane), out);
    }
    rep.written.push_back(out);
  }
  rep.seconds_write = seconds_since(t0);
  rep.seconds_total = seconds_since(t_start);

  nlohmann::ordered_json j;
  j["levels"] = rep.levels;
  j["faces_per_level"] = rep.faces_per_level;
  j["analysis_faces_per_level"] = rep.analysis_faces_per_level;
  j["seconds"] = {{"load", rep.seconds_load},         {"remesh", rep.seconds_remesh},
                  {"analysis", rep.seconds_analysis}, {"synthesis", rep.seconds_synthesis},
                  {"write", rep.seconds_write},       {"total", rep.seconds_total}};
  j["histogram_w1"] = rep.histogram_w1;
  j["seed"] = job.synthesis.seed;
  j["method"] = to_string(job.synthesis.method);
  j["search"] = to_string(job.synthesis.search);
  if (job.synthesis.search == SearchKind::kApprox) j["approx_from_level"] = job.synthesis.coherent_from_level;
  j["penalty_base"] = job.synthesis.penalty_base;
  j["passes"] = job.synthesis.passes;
  j["sample"] = {{"path", job.sample}, {"width", raw.width}, {"height", raw.height}, {"used_px", sample.width}};
  if (job.mesh) j["mesh"] = *job.mesh; else j["plane"] = job.plane;
  // The finest level against the input surface (mesh/displace.h), measured only for the stats.
  if (reference && job.stats)
    j["finest"] = nlohmann::ordered_json::parse(surface_fit_json(measure_surface_fit(*reference, fine)));
  nlohmann::ordered_json reuse = nlohmann::ordered_json::array();
  for (int k = 0; k < K; ++k) {
    const auto& c = R.levels[k].counts;
    if (c.empty()) continue;
    std::uint32_t mx = 0;
    std::size_t unused = 0;
    double sum = 0;
    for (std::uint32_t x : c) mx = std::max(mx, x), unused += x == 0, sum += x;
    reuse.push_back({{"level", k}, {"max", mx}, {"mean", sum / c.size()}, {"never_used", static_cast<double>(unused) / c.size()}});
  }
  j["reuse"] = reuse;
  j["seconds_per_level"] = nlohmann::ordered_json::array();
  for (int k = 0; k < K; ++k) j["seconds_per_level"].push_back(R.levels[k].seconds);
  // One per face and pass, plus the speculative results searched again (docs/search.md).
  j["searches_per_level"] = nlohmann::ordered_json::array();
  for (int k = 0; k < K; ++k) j["searches_per_level"].push_back(R.levels[k].searches);
  j["warnings"] = rep.warnings;
  rep.stats_json = j.dump(2) + "\n";
  if (job.stats) {
    write_file_atomically(*job.stats, rep.stats_json);
    rep.written.push_back(*job.stats);
  }
  return rep;
}

}  // namespace surftex
