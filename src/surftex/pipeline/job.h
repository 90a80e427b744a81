// The whole `surftex synth` job as one library call: read the sample and the surface (or
// make a plane), remesh, build both hierarchies, synthesise, write every requested output.
// The command-line tool only fills SynthJob from its flags.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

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
  /// What each output holds, by its name:
  ///   X.ply          the synthesis surface (finest level), face colours + vertex colours;
  ///   X.surface.glb  the synthesis surface as GLB, one colour per face (unwelded);
  ///   X.glb          the input mesh (after welding and repair only) with its UVs, or a new
  ///                  atlas when it has none, and the baked texture embedded (--mesh only);
  ///   X.obj          the same as X.obj + X.mtl + X.png (--mesh only);
  ///   X.png          a preview render (--mesh), or the planar texture (--plane).
  std::vector<std::string> outputs;
  /// Texture width = height for .obj / .glb outputs: a power of two in [16, 8192]; 0: about
  /// one texel per finest face (bake/bake.h default_texture_size).
  int texture_size = 0;
  std::optional<std::string> stats;   ///< .json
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
  /// Texture outputs (.obj / .glb): the size, where the UVs came from ("input" or "atlas"),
  /// the atlas's charts, coverage and L2 stretch, the bake's figures.
  int texture_size = 0;
  std::string uv_source;
  std::int64_t atlas_charts = 0;
  double atlas_coverage = 0, atlas_l2_stretch = 0;
  std::int64_t texels_covered = 0, texels_overlapping = 0;
  double seconds_atlas = 0, seconds_bake = 0;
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
