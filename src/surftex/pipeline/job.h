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
#include "surftex/eval/synth_stats.h"
#include "surftex/synth/synthesize.h"

namespace surftex {

struct SynthJob {
  std::string sample;                 ///< PNG or JPEG
  std::optional<std::string> mesh;    ///< a surface ...
  std::optional<int> plane;           ///< ... or an N x N planar texture
  std::optional<std::int64_t> faces;  ///< faces at the finest level (none: see scale)
  std::optional<double> scale;        ///< the sample's width on the surface, mesh units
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
  SynthStats stats;                  ///< levels, faces, timings, W1, reuse, warnings (--stats)
  std::vector<std::string> written;  ///< the files written, in order
  std::string stats_json;            ///< to_json(stats): the --stats document
};

/// Checks the job (flags that contradict each other, unknown output types, unwritable
/// output directories, numbers out of range) before any work; throws InvalidArgument or
/// IoError with a one-line message.
void validate(const SynthJob& job);

/// Runs the job. Outputs are written atomically (temp file + rename), so a failure never
/// leaves a partial file where an output was asked.
SynthJobReport run_synth_job(const SynthJob& job);

}  // namespace surftex
