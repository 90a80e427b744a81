// surftex command-line tool: a thin layer that maps flags onto the library's job structs
// (src/surftex/pipeline/job.h, info.h, eval/evaluate.h). The only translation unit that
// includes CLI11. It checks no ranges: the library validates every number once
// (core/limits.h) and its message is printed as it is.
#include <cmath>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>

#include "surftex/core/error.h"
#include "surftex/eval/evaluate.h"
#include "surftex/pipeline/info.h"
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
    std::fprintf(stderr, "surftex: done in %.2f s (histogram W1 %.2f)\n", r.stats.seconds.total, r.stats.histogram_w1);
    for (const std::string& w : r.written) std::printf("%s\n", w.c_str());
  }
  return 0;
}

int run_info(const surftex::InfoJob& job, bool json) {
  const surftex::InfoReport r = surftex::run_info_job(job);
  std::fputs((json ? surftex::to_json(r) : surftex::to_text(r)).c_str(), stdout);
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
  std::string mesh_path, method, search = "exact";
  std::vector<int> nsizes;
  bool quiet = false;
  CLI::App* synth = app.add_subcommand("synth", "synthesise a texture on a mesh or a plane");
  synth->add_option("--sample", job.sample, "sample image (PNG or JPEG)")->required();
  int plane = 0;
  std::int64_t faces = 0;
  double scale = 0;
  auto* o_mesh = synth->add_option("--mesh", mesh_path, "surface to texture (OBJ, PLY, OFF, STL, glTF, GLB)");
  auto* o_plane = synth->add_option("--plane", plane, "synthesise an N x N planar texture instead");
  o_mesh->excludes(o_plane);
  auto* o_faces = synth->add_option("--faces", faces, "faces at the finest level (default 100000)");
  auto* o_scale = synth->add_option("--scale", scale, "the sample's width on the surface, in mesh units");
  o_faces->excludes(o_scale);
  synth->add_option("--levels", job.levels, "pyramid levels K")->capture_default_str();
  synth->add_option("--seed", job.synthesis.seed, "random seed (same seed, same output)")->capture_default_str();
  synth->add_option("--method", method,
                    "appearance (the default; paper with --direction), paper, greedy, no-replacement, random-init, "
                    "wei-levoy or triplanar");
  synth->add_option("--search", search, "nearest-neighbour search: exact, brute (reference) or approx")->capture_default_str();
  synth->add_option("--approx-from", job.synthesis.coherent_from_level,
                    "--search approx: levels from this one on choose among coherent candidates only")
      ->capture_default_str();
  synth->add_option("--passes", job.synthesis.passes,
                    "matching passes, one per level or one for all (default: appearance 2 at the two coarsest "
                    "levels and 1 above; the other methods 1)");
  double coherence = 0, coherence_slope = 1;
  auto* o_coherence = synth->add_option("--coherence", coherence,
                                        "coherence bias kappa: prefer the neighbours' coherent candidates (keeps "
                                        "elements whole; 0: off; default: appearance 0.25, the other methods 0)");
  synth->add_option("--optimise", job.synthesis.optimise,
                    "texture optimisation (Kwatra et al. 2005): E/M iterations after the passes, one per level or one for all (0: off)");
  auto* o_slope = synth->add_option("--coherence-slope", coherence_slope,
                                    "kappa at level k is kappa 2^(slope (k - K + 1)): 1 halves it per coarser level, 0 "
                                    "keeps it, -1 doubles it (default: appearance 0, the other methods 1)");
  synth->add_option("--appearance-dims", job.synthesis.appearance.dims,
                    "--method appearance: appearance coordinates per face (3, 6, ..., 24)")->capture_default_str();
  synth->add_option("--appearance-weight", job.synthesis.appearance.weight,
                    "--method appearance: weight of the appearance part against the colours")->capture_default_str();
  synth->add_option("--penalty", job.synthesis.penalty_base, "count penalty base (1: off)")->capture_default_str();
  synth->add_option("--neighbourhood", nsizes, "faces per neighbourhood, one per level or one for all (12, 36 or 72: one, two or three rings; "
                    "default: appearance 72 at the two coarsest levels and 36 above, the other methods 12 at level 0 "
                    "and 36 above)");
  std::string render;
  auto* o_render = synth->add_option("--render", render,
                                     "--plane PNG: inverse (the default: the image whose grid resampling is the faces) "
                                     "or nearest (each pixel the face under it; blurs the finest detail)");
  std::string direction;
  int symmetry = 1;
  auto* o_symmetry = synth->add_option("--symmetry", symmetry, "with --direction: the sample's rotational symmetry, 1, 2, 4 or 6");
  synth->add_option("--direction", direction,
                    "orient the texture: x, y or z (a world axis on the surface), DEG (planes: the sample's "
                    "rightward axis turned DEG degrees counter-clockwise) or a JSON FILE of {point, vector}");
  synth->add_option("--out", job.outputs,
                    "output file(s), repeatable: X.obj (+ X.mtl, X.png) or X.glb: your mesh with its UVs (or a new "
                    "atlas) and the baked texture; X.ply: the synthesis surface, face + vertex colours; "
                    "X.surface.glb: the synthesis surface, face colours; X.png: a render (or the --plane texture)")
      ->required();
  synth->add_option("--texture-size", job.texture_size,
                    "texture width = height for .obj / .glb: a power of two up to 8192 (default: about one texel "
                    "per finest face)");
  synth->add_option("--texture-jpeg", job.texture_jpeg,
                    "embed the .glb's texture as a JPEG of this quality, 1-100 (smaller than PNG; 0: PNG)");
  std::string stats;
  synth->add_option("--stats", stats, "write run statistics as JSON");
  synth->add_flag("--quiet,-q", quiet, "no progress or messages");
  // Input limits (core/limits.h), checked before anything is allocated.
  auto add_limits = [](CLI::App* sub, surftex::InputLimits& l) {
    sub->add_option("--max-pixels", l.max_pixels, "refuse images with more pixels")->capture_default_str();
    sub->add_option("--max-faces-in", l.max_faces, "refuse mesh files with more faces")->capture_default_str();
  };
  add_limits(synth, job.limits);
  auto add_sample_limit = [](CLI::App* sub, surftex::InputLimits& l) {
    sub->add_option("--max-sample-pixels", l.max_sample_pixels, "refuse samples whose centre square has more pixels")
        ->capture_default_str();
  };
  add_sample_limit(synth, job.limits);

  // surftex info
  surftex::InfoJob ijob;
  std::int64_t info_faces = 0;
  bool info_json = false;
  CLI::App* info = app.add_subcommand("info", "mesh statistics, and those of the remeshed base with --faces");
  info->add_option("mesh", ijob.mesh, "mesh file")->required();
  auto* o_info_faces = info->add_option("--faces", info_faces, "finest face count to remesh for");
  info->add_option("--levels", ijob.levels, "levels K (base target = faces / 4^(K-1))")->capture_default_str();
  info->add_flag("--json", info_json, "print JSON");
  add_limits(info, ijob.limits);

  // surftex eval
  surftex::EvalJob ejob;
  std::string eval_stats;
  std::vector<int> eval_nsizes;
  bool eval_json = false;
  CLI::App* eval = app.add_subcommand("eval", "measure a result against its sample (histograms, band energies, neighbourhoods)");
  eval->add_option("--sample", ejob.sample, "the sample image given to synth")->required();
  eval->add_option("--result", ejob.result, "result: PLY with face colours (from synth) or planar PNG")->required();
  eval->add_option("--stats", eval_stats, "synth --stats JSON of the run (copies reuse; sets --levels)");
  int eval_levels = 0;
  auto* o_eval_levels = eval->add_option("--levels", eval_levels, "pyramid levels K (default: the stats file's, else 4)");
  eval->add_option("--neighbourhood", eval_nsizes, "faces per neighbourhood, as given to synth");
  eval->add_option("--queries", ejob.options.max_queries, "neighbourhood error: at most N result faces per level (0: all)")
      ->capture_default_str();
  std::string eval_direction;
  eval->add_option("--direction", eval_direction,
                   "the --direction of the run: DEG for planar results, x|y|z|FILE|curvature for meshes (orientation)");
  eval->add_option("--bins", ejob.options.emd_bins, "colour histogram bins per channel for the EMD")->capture_default_str();
  eval->add_flag("--json", eval_json, "print JSON");
  add_limits(eval, ejob.limits);
  add_sample_limit(eval, ejob.limits);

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
      if (o_plane->count()) job.plane = plane;
      if (o_faces->count()) job.faces = faces;
      if (o_scale->count()) job.scale = scale;
      if (!stats.empty()) job.stats = stats;
      job.neighbourhood_sizes = nsizes;
      // Unset: SynthJob's default method, or the paper's with --direction (appearance vectors take none).
      if (!method.empty()) job.synthesis.method = surftex::parse_method(method);
      else if (!direction.empty()) job.synthesis.method = surftex::Method::kPaper;
      if (o_coherence->count()) job.synthesis.coherence = coherence;
      if (o_slope->count()) job.synthesis.coherence_slope = coherence_slope;
      job.synthesis.search = surftex::parse_search_kind(search);
      if (o_render->count()) job.plane_render = surftex::parse_plane_render(render);
      // (curvature's principal directions have no sign: a 2-direction field unless told otherwise)
      if (!direction.empty())
        job.synthesis.direction =
            surftex::parse_direction(direction, direction == "curvature" && !o_symmetry->count() ? 2 : symmetry);
      else if (o_symmetry->count()) throw surftex::InvalidArgument("--symmetry applies with --direction");
      return run_synth(job, quiet);
    }
    if (info->parsed()) {
      if (o_info_faces->count()) ijob.faces = info_faces;
      return run_info(ijob, info_json);
    }
    if (eval->parsed()) {
      if (!eval_stats.empty()) ejob.stats = eval_stats;
      if (o_eval_levels->count()) ejob.levels = eval_levels;
      ejob.neighbourhood_sizes = eval_nsizes;
      if (!eval_direction.empty()) {
        const surftex::DirectionSpec d = surftex::parse_direction(eval_direction, 2);
        if (d.kind == surftex::DirectionKind::kAngle) ejob.options.direction_deg = d.angle_deg;
        else ejob.options.mesh_direction = d;
      }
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
