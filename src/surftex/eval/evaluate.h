// surftex eval: how well a synthesised texture keeps its sample's appearance (the paper's
// claims (a) colour histogram and (b) appearance over a range of scales, sections 3.1, 3.2).
// Every formula is in docs/metrics.md.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "surftex/eval/elements.h"
#include "surftex/eval/orientation.h"
#include "surftex/eval/spectrum.h"
#include "surftex/eval/result.h"
#include "surftex/eval/synth_stats.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/synth/direction_field.h"
#include "surftex/synth/search.h"
#include "surftex/synth/targets.h"

namespace surftex {

struct EvalOptions {
  /// Bins per channel of the 3-D colour histogram (histogram_emd_rgb).
  int emd_bins = 16;
  /// neighbourhood_error measures at most this many result faces per level, evenly strided
  /// over the faces with a complete neighbourhood in index order (0: all of them).
  std::int64_t max_queries = 0;
  SearchKind search = SearchKind::kExact;
  /// Image results: the --direction DEG the result was asked for (the orientation error is
  /// measured against the sample's angle turned by it; none: against the sample's own).
  std::optional<double> direction_deg;
  /// Mesh results: the --direction of the run (x, y, z, FILE, curvature); the field is
  /// computed on the result's hierarchy as a 2-direction field (stripes have no sign) and the
  /// orientation is measured in its frames (compare_mesh_orientation). kNone: not measured.
  DirectionSpec mesh_direction;
};

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct LevelEval {
  int level = 0;  ///< the exemplar's level k (0 = coarsest)
  /// Mean area-weighted squared L[k] (mean over R, G, B; 0-255 units squared); k >= 1 only.
  double band_energy_result = kNaN, band_energy_sample = kNaN, band_energy_ratio = kNaN;
  /// Mean distance (Euclidean over the whole neighbourhood vector, 0-255 units) from a result
  /// neighbourhood to its nearest sample candidate.
  double neighbourhood_error = kNaN;
  std::int64_t complete = 0;  ///< result faces with a complete neighbourhood
  std::int64_t measured = 0;  ///< of those, measured (see EvalOptions::max_queries)
};

/// What the grid round trip costs a planar result (docs/metrics.md, "The grid round trip"):
/// the sample resampled onto a plane_target grid of its own size (section 4.6) and rendered
/// back to pixels as `synth --plane --render R` renders a result, scored against the sample's
/// pixels. A result that reproduced the sample exactly would score this, not 0.
struct GridFloor {
  double element_size_error = kNaN;  ///< log2 units
  double spectrum_error = kNaN;      ///< log2 units
  double spectrum_high = kNaN;       ///< SpectrumReport::high of the round trip (negative: smoother)
  double histogram_w1 = kNaN;        ///< 0-255 units, the rendered pixels against the sample's
};

struct EvalReport {
  int levels = 0;
  bool multilevel = false;
  std::string note;  ///< why only the finest level was measured
  std::string result_source;
  std::int64_t result_faces = 0, sample_faces = 0;  ///< finest faces, all signals / both grids
  /// 0-255 units, against the sample's own pixels: the result image's pixels, or a mesh's
  /// face colours weighted by area. What a user sees.
  double histogram_w1 = kNaN;
  /// 0-255 units, the result's finest faces against the sample's finest grid faces (synth's
  /// stats figure): both sides resampled onto triangular grids, which smooths them.
  double histogram_w1_grid = kNaN;
  /// 0-255 units: the sample's pixels against its own finest grid faces, what the grid round
  /// trip itself costs (the floor of histogram_w1 for a result that copies the grid exactly).
  double sample_grid_w1 = kNaN;
  /// Image results only: the round trip's own scores with each --render (GridFloor).
  GridFloor sample_grid_nearest, sample_grid_inverse;
  /// Image results only (NaN for meshes): the element-size error (eval/elements.h).
  double element_size_error = kNaN;
  ElementReport elements;
  /// Image results only (NaN for meshes): the spectrum error (eval/spectrum.h), log2 units.
  double spectrum_error = kNaN;
  SpectrumReport spectrum;
  /// Structure-tensor orientation of result and sample (eval/orientation.h): image results
  /// always, mesh results with EvalOptions::mesh_direction (in the field's frames).
  std::optional<OrientationReport> orientation;
  double histogram_emd_rgb = kNaN;  ///< 0-255 units
  int emd_bins = 0;
  std::int64_t emd_bins_result = 0, emd_bins_sample = 0;  ///< non-empty bins
  std::vector<LevelEval> per_level;
  /// The synth --stats record of the run, when given (add_synth_stats).
  std::optional<SynthStats> synth;
  std::vector<std::string> warnings;
  double seconds = 0;
};

/// Measures `result` against `exemplar`. A multilevel result must have the exemplar's number
/// of levels; a finest-only one is compared with the exemplar's finest level.
/// \throw InvalidArgument levels that disagree, options out of range.
EvalReport evaluate(const Exemplar& exemplar, const ResultTexture& result, const EvalOptions& options = {});

/// Reads the JSON a `surftex synth --stats` run wrote into report.synth (parse_synth_stats).
/// \throw FormatError text that is not such a document.
void add_synth_stats(EvalReport& report, const std::string& stats_json);

/// The whole `surftex eval` job.
struct EvalJob {
  std::string sample;  ///< the sample image given to synth
  std::string result;  ///< .ply with face colours, or a planar .png
  std::optional<std::string> stats;
  std::optional<int> levels;  ///< K; none: the stats file's, else 4
  std::vector<int> neighbourhood_sizes;  ///< as synth's --neighbourhood (empty: 12, 36, ...)
  EvalOptions options;
  InputLimits limits;  ///< for the sample and the result files (core/limits.h)
};

/// Loads the sample exactly as synth does (prepare_sample, Exemplar), the result and the
/// stats, and evaluates. \throw IoError, FormatError, InvalidArgument, TopologyError.
EvalReport run_eval_job(const EvalJob& job);

/// The round trip of GridFloor for `sample` (m x m, m a multiple of 2^(levels-1)) rendered
/// with `render`; `rendered` (if given) receives the image.
GridFloor grid_round_trip(const Image& sample, int levels, PlaneRender render, Image* rendered = nullptr);

std::string eval_json(const EvalReport& report);  ///< one JSON object (NaN as null)
std::string eval_text(const EvalReport& report);  ///< a short table for people

}  // namespace surftex
