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
#include "surftex/synth/targets.h"

namespace surftex {

/// SynthesisOptions of Method::kAppearance, everything else unset (SynthJob's default).
inline SynthesisOptions appearance_defaults() {
  SynthesisOptions o;
  o.method = Method::kAppearance;
  return o;
}

struct SynthJob {
  std::string sample;                 ///< PNG or JPEG
  std::optional<std::string> mesh;    ///< a surface ...
  std::optional<int> plane;           ///< ... or an N x N planar texture
  /// How the --plane PNG is rendered; unset: PlaneRender::kInverse (the image whose grid
  /// resampling is the faces: no blur of its own; docs/metrics.md "The grid round trip").
  /// Set with --mesh: refused (a mesh's outputs are not rasterised from the grid).
  std::optional<PlaneRender> plane_render;
  std::optional<std::int64_t> faces;  ///< faces at the finest level (none: see scale)
  std::optional<double> scale;        ///< the sample's width on the surface, mesh units
  int levels = 4;
  std::vector<int> neighbourhood_sizes;  ///< empty: the method's (method_defaults, synthesize.h)
  /// The default method is appearance with its measured defaults (issue 21; docs/method.md
  /// "Defaults"); Method::kPaper is the paper's, byte for byte.
  SynthesisOptions synthesis = appearance_defaults();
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
  /// 0: the textured GLB embeds a PNG; 1-100: a JPEG of this quality instead (smaller; the
  /// OBJ's X.png stays PNG).
  int texture_jpeg = 0;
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
