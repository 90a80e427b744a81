// surftex command-line tool: a thin layer that maps flags onto the library's options structs
// (src/surftex/pipeline/job.h and friends). The only translation unit that includes CLI11.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>

#include "surftex/core/error.h"
#include "surftex/eval/evaluate.h"
#include "surftex/hierarchy/base_stats.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/mesh_stats.h"
#include "surftex/mesh/remesh.h"
#include "surftex/pipeline/job.h"

namespace {

using Clock = std::chrono::steady_clock;

// Progress on stderr: a bar per level on a terminal, one line per level otherwise.
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), tty_(::isatty(STDERR_FILENO) != 0) {}

  void stage(const std::string& s) {
    if (quiet_) return;
    if (s == "synthesis") return;  // levels report themselves
    std::fprintf(stderr, "surftex: %s...\n", s.c_str());
  }

  void warn(const std::string& w) {
    if (!quiet_) std::fprintf(stderr, "surftex: warning: %s\n", w.c_str());
  }

  void operator()(const surftex::ProgressEvent& e) {
    if (quiet_) return;
    if (e.level != level_ || e.done == 0) {  // every level starts with a done == 0 event
      level_ = e.level;
      start_ = Clock::now();
    }
    const double t = std::chrono::duration<double>(Clock::now() - start_).count();
    const double rate = t > 0 ? e.done / t : 0.0;
    const bool last = e.done >= e.total;
    if (tty_) {
      const int width = 30;
      const int fill = e.total > 0 ? static_cast<int>(width * e.done / e.total) : width;
      const double eta = rate > 0 ? (e.total - e.done) / rate : 0.0;
      std::fprintf(stderr, "\r  level %d/%d [%-*s] %lld/%lld faces  %.0f faces/s  ETA %.0fs   ", e.level + 1, e.levels,
                   width, std::string(fill, '#').c_str(), static_cast<long long>(e.done),
                   static_cast<long long>(e.total), rate, eta);
      if (last) std::fprintf(stderr, "\n");
    } else if (last) {
      std::fprintf(stderr, "  level %d/%d: %lld faces in %.2f s (%.0f faces/s)\n", e.level + 1, e.levels,
                   static_cast<long long>(e.total), t, rate);
    }
    std::fflush(stderr);
  }

 private:
  bool quiet_, tty_;
  int level_ = -1;
  Clock::time_point start_ = Clock::now();
};

int run_synth(const surftex::SynthJob& job_in, bool quiet) {
  surftex::SynthJob job = job_in;
  auto progress = std::make_shared<Progress>(quiet);
  job.synthesis.progress = [progress](const surftex::ProgressEvent& e) { (*progress)(e); };
  job.warn = [progress](const std::string& w) { progress->warn(w); };
  job.stage = [progress](const std::string& s) { progress->stage(s); };
  const surftex::SynthJobReport r = surftex::run_synth_job(job);
  if (!quiet) {
    std::fprintf(stderr, "surftex: done in %.2f s (histogram W1 %.2f)\n", r.seconds_total, r.histogram_w1);
    for (const std::string& w : r.written) std::printf("%s\n", w.c_str());
  }
  return 0;
}

int run_info(const std::string& path, std::int64_t faces, int levels, bool json) {
  using namespace surftex;
  auto t0 = Clock::now();
  const TriMesh mesh = load_mesh(path);
  MeshStats in = compute_base_stats(mesh);
  in.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  MeshStats out;
  SurfaceFit fit;
  const bool remeshed = faces > 0;
  if (remeshed) {
    if (levels < 1 || levels > 8) throw InvalidArgument("--levels must be between 1 and 8");
    t0 = Clock::now();
    RemeshOptions ro;
    ro.target_faces = base_target_faces(faces, levels);
    TriMesh base = remesh_to_base(mesh, ro);
    out = compute_base_stats(base);
    out.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    // The finest level of the hierarchy the synthesis would texture, displaced onto the input.
    const SurfaceReference reference(mesh);
    HierarchyOptions ho;
    ho.reference = &reference;
    const FaceHierarchy H = FaceHierarchy::from_base(std::move(base), levels, SubdivisionRule::kButterfly, ho);
    fit = measure_surface_fit(reference, H.finest().mesh);
  }
  const SurfaceFit* finest = remeshed ? &fit : nullptr;
  const std::string s = json ? info_json(in, remeshed ? &out : nullptr, 2, finest)
                             : info_text(in, remeshed ? &out : nullptr, finest);
  std::fputs(s.c_str(), stdout);
  if (!s.empty() && s.back() != '\n') std::fputc('\n', stdout);
  return 0;
}

int run_eval(const surftex::EvalJob& job, bool json) {
  const surftex::EvalReport r = surftex::run_eval_job(job);
  const std::string s = json ? surftex::eval_json(r) : surftex::eval_text(r);
  std::fputs(s.c_str(), stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"surftex: grow a texture directly on a 3-D surface from a small sample image (no UV map)"};
  app.set_version_flag("--version", std::string("surftex ") + SURFTEX_VERSION);
  app.require_subcommand(1);

  // surftex synth
  surftex::SynthJob job;
  std::string mesh_path, method = "paper", search = "exact";
  std::vector<int> nsizes;
  bool quiet = false;
  CLI::App* synth = app.add_subcommand("synth", "synthesise a texture on a mesh or a plane");
  synth->add_option("--sample", job.sample, "sample image (PNG or JPEG)")->required();
  auto* o_mesh = synth->add_option("--mesh", mesh_path, "surface to texture (OBJ, PLY, OFF, STL, glTF, GLB)");
  auto* o_plane = synth->add_option("--plane", job.plane, "synthesise an N x N planar texture instead")->check(CLI::PositiveNumber);
  o_mesh->excludes(o_plane);
  auto* o_faces = synth->add_option("--faces", job.faces, "faces at the finest level (default 100000)")->check(CLI::PositiveNumber);
  auto* o_scale = synth->add_option("--scale", job.scale, "the sample's width on the surface, in mesh units")->check(CLI::PositiveNumber);
  o_faces->excludes(o_scale);
  synth->add_option("--levels", job.levels, "pyramid levels K")->check(CLI::Range(1, 8))->capture_default_str();
  synth->add_option("--seed", job.synthesis.seed, "random seed (same seed, same output)")->capture_default_str();
  synth->add_option("--method", method, "paper")->capture_default_str();
  synth->add_option("--search", search, "nearest-neighbour search: exact, brute (reference) or approx")->capture_default_str();
  synth->add_option("--approx-from", job.synthesis.coherent_from_level,
                    "--search approx: levels from this one on choose among coherent candidates only")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  synth->add_option("--passes", job.synthesis.passes, "matching passes per level")->check(CLI::Range(1, 16))->capture_default_str();
  synth->add_option("--penalty", job.synthesis.penalty_base, "count penalty base (1: off)")->check(CLI::Range(1.0, 1e6))->capture_default_str();
  synth->add_option("--neighbourhood", nsizes, "faces per neighbourhood, one per level or one for all (12 or 36)");
  synth->add_option("--out", job.outputs, "output file(s): .ply, .glb, .png (repeatable)")->required();
  std::string stats;
  synth->add_option("--stats", stats, "write run statistics as JSON");
  synth->add_flag("--quiet,-q", quiet, "no progress or messages");

  // surftex info
  std::string info_path;
  std::int64_t info_faces = 0;
  int info_levels = 4;
  bool info_json = false;
  CLI::App* info = app.add_subcommand("info", "mesh statistics, and those of the remeshed base with --faces");
  info->add_option("mesh", info_path, "mesh file")->required();
  info->add_option("--faces", info_faces, "finest face count to remesh for")->check(CLI::PositiveNumber);
  info->add_option("--levels", info_levels, "levels K (base target = faces / 4^(K-1))")->check(CLI::Range(1, 8))->capture_default_str();
  info->add_flag("--json", info_json, "print JSON");

  // surftex eval
  surftex::EvalJob ejob;
  std::string eval_stats;
  std::vector<int> eval_nsizes;
  bool eval_json = false;
  CLI::App* eval = app.add_subcommand("eval", "measure a result against its sample (histograms, band energies, neighbourhoods)");
  eval->add_option("--sample", ejob.sample, "the sample image given to synth")->required();
  eval->add_option("--result", ejob.result, "result: PLY with face colours (from synth) or planar PNG")->required();
  eval->add_option("--stats", eval_stats, "synth --stats JSON of the run (copies reuse; sets --levels)");
  eval->add_option("--levels", ejob.levels, "pyramid levels K (default: the stats file's, else 4)")->check(CLI::Range(1, 8));
  eval->add_option("--neighbourhood", eval_nsizes, "faces per neighbourhood, as given to synth");
  eval->add_option("--queries", ejob.options.max_queries, "neighbourhood error: at most N result faces per level (0: all)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  eval->add_option("--bins", ejob.options.emd_bins, "colour histogram bins per channel for the EMD")->check(CLI::Range(1, 64))->capture_default_str();
  eval->add_flag("--json", eval_json, "print JSON");

  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({})) known |= sub->get_name() == argv[1];
    if (!known) {
      std::fprintf(stderr, "surftex: error: unknown command '%s': use synth, info or eval (see 'surftex --help')\n", argv[1]);
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "surftex: error: %s (see 'surftex %s--help')\n", e.what(),
                 app.get_subcommands().empty() ? "" : (app.get_subcommands()[0]->get_name() + " ").c_str());
    return 2;
  }

  try {
    if (synth->parsed()) {
      if (!mesh_path.empty()) job.mesh = mesh_path;
      if (!stats.empty()) job.stats = stats;
      job.neighbourhood_sizes = nsizes;
      job.synthesis.method = surftex::parse_method(method);
      job.synthesis.search = surftex::parse_search_kind(search);
      return run_synth(job, quiet);
    }
    if (info->parsed()) return run_info(info_path, info_faces, info_levels, info_json);
    if (eval->parsed()) {
      if (!eval_stats.empty()) ejob.stats = eval_stats;
      ejob.neighbourhood_sizes = eval_nsizes;
      return run_eval(ejob, eval_json);
    }
  } catch (const surftex::Error& e) {
    std::fprintf(stderr, "surftex: error: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "surftex: error: out of memory (try fewer --faces or a smaller sample)\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "surftex: internal error: %s (please report it)\n", e.what());
    return 3;
  }
  return 0;
}
