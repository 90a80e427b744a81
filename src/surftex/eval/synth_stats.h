// The record of one `surftex synth` run: what the job writes as its --stats JSON and what
// `surftex eval --stats` reads back. One struct, one writer, one reader, so that the two
// commands cannot disagree on a key.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "surftex/mesh/displace.h"

namespace surftex {

/// Reuse of the analysis faces at one level: the largest and mean count, and the share of
/// candidates never chosen.
struct LevelReuse {
  int level = 0;
  double max = 0, mean = 0, never_used = 0;
};

struct SynthStats {
  int levels = 0;
  std::vector<std::int64_t> faces_per_level;           ///< target faces, coarsest first
  std::vector<std::int64_t> analysis_faces_per_level;  ///< candidates (both grids) per level
  struct Seconds {
    double load = 0, remesh = 0, analysis = 0, synthesis = 0, write = 0, total = 0;
  } seconds;
  double histogram_w1 = 0;  ///< 0-255 units (see eval/metrics.h)
  std::uint64_t seed = 0;
  std::string method, search;
  std::optional<int> approx_from_level;  ///< --search approx only
  double penalty_base = 0;
  std::vector<int> passes;  ///< one for all levels, or one per level
  double coherence = 0;  ///< the coherence bias kappa (written when > 0)
  double coherence_slope = 1;  ///< its slope over the levels (written with it)
  std::vector<int> optimise;  ///< texture optimisation iterations per level (written when set)
  struct Sample {
    std::string path;
    int width = 0, height = 0, used_px = 0;
  } sample;
  std::optional<std::string> mesh;  ///< the surface's path ...
  int plane = 0;                    ///< ... or the plane's size
  std::vector<LevelReuse> reuse;
  std::vector<double> seconds_per_level;
  /// One per face and pass, plus the speculative results searched again (docs/search.md).
  std::vector<std::int64_t> searches_per_level;
  /// Texture outputs (.obj / .glb) only: the size, where the UVs came from ("input" or
  /// "atlas"), the atlas's charts, coverage and L2 stretch, the bake's figures.
  struct Texture {
    int size = 0;
    std::string uv_source;
    struct Atlas {
      std::int64_t charts = 0;
      double coverage = 0, l2_stretch = 0, seconds = 0;
    };
    std::optional<Atlas> atlas;
    std::int64_t texels_covered = 0, texels_overlapping = 0;
    double seconds_bake = 0;
  };
  std::optional<Texture> texture;
  /// Mesh runs with --stats: the finest level against the input surface (two-sided fidelity,
  /// minimum angle, flipped faces; mesh/displace.h).
  std::optional<SurfaceFit> finest;
  std::vector<std::string> warnings;
};

/// The --stats document: one JSON object (2-space indent, newline at the end), keys in the
/// order of the struct.
std::string to_json(const SynthStats& stats);

/// Reads a document written by to_json. Keys other than `reuse` may be missing (they keep
/// their defaults). \throw FormatError text that is not JSON, or has no `reuse` array, or
/// holds a value of the wrong type.
SynthStats parse_synth_stats(const std::string& json);

}  // namespace surftex
