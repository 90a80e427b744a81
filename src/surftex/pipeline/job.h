// The whole `surftex synth` job as one library call: read the sample and the surface (or
// make a plane), remesh, build both hierarchies, synthesise, write every requested output.
// The command-line tool only fills SynthJob from its flags.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "surftex/core/limits.h"
#include "surftex/synth/synthesize.h"

namespace surftex {

struct SynthJob {
  std::string sample;                 ///< PNG or JPEG
  std::optional<std::string> mesh;    ///< a surface ...
  int plane = 0;                      ///< ... or an N x N planar texture (N > 0)
  std::int64_t faces = 0;             ///< faces at the finest level (0: see scale)
  double scale = 0;                   ///< the sample's width on the surface, mesh units (0: unset)
  int levels = 4;
  std::vector<int> neighbourhood_sizes;  ///< empty: 12 at level 0, 36 above
  SynthesisOptions synthesis;
  std::vector<std::string> outputs;   ///< .ply, .glb, .png
  std::optional<std::string> stats;   ///< .json
  InputLimits limits;                 ///< for the sample and mesh files (core/limits.h)
  /// Receives one line per warning (sample resized, levels lowered, mesh repaired, ...).
  std::function<void(const std::string&)> warn;
  /// Receives the name of each stage as it starts ("load", "remesh", "analysis", ...).
  std::function<void(const std::string&)> stage;
};

/// Default finest face count when neither faces nor scale is given.
inline constexpr std::int64_t kDefaultFaces = 100000;

struct SynthJobReport {
  int levels = 0;
  std::vector<std::int64_t> faces_per_level;
  std::vector<std::int64_t> analysis_faces_per_level;  ///< candidates (both grids) per level
  double seconds_load = 0, seconds_remesh = 0, seconds_analysis = 0, seconds_synthesis = 0,
         seconds_write = 0, seconds_total = 0;
  double histogram_w1 = 0;  ///< 0-255 units (see eval/metrics.h)
  std::vector<std::string> warnings;
  std::vector<std::string> written;
  std::string stats_json;   ///< the --stats document
};

/// Checks the job (flags that contradict each other, unknown output types, unwritable
/// output directories, numbers out of range) before any work; throws InvalidArgument or
/// IoError with a one-line message.
void validate(const SynthJob& job);

/// Runs the job. Outputs are written atomically (temp file + rename), so a failure never
/// leaves a partial file where an output was asked.
SynthJobReport run_synth_job(const SynthJob& job);

}  // namespace surftex
