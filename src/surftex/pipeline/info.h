// The `surftex info` job as one library call: read and repair a mesh, measure it, and with a
// finest face count remesh it into the base G_0 that `surftex synth` would use and measure
// that too. The command-line tool only fills InfoJob from its flags.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "surftex/core/limits.h"
#include "surftex/mesh/displace.h"
#include "surftex/mesh/mesh_stats.h"

namespace surftex {

struct InfoJob {
  std::string mesh;        ///< OBJ, PLY, OFF, STL, glTF, GLB
  std::optional<std::int64_t> faces;  ///< finest faces to remesh for (none: measure the input only)
  int levels = 4;          ///< K: the base gets faces / 4^(K-1)
  InputLimits limits;      ///< what the mesh file may make the reader allocate
};

struct InfoReport {
  MeshStats input;
  std::optional<MeshStats> remeshed;  ///< the base G_0, when faces > 0
  /// The finest level of the hierarchy synth would texture (displaced onto the input),
  /// against the input: fidelity, minimum angle, flipped faces. When faces > 0.
  std::optional<SurfaceFit> finest;
};

/// \throw InvalidArgument a missing path or numbers out of range (one-line message).
void validate(const InfoJob& job);

/// \throw IoError, FormatError, TopologyError, InvalidArgument.
InfoReport run_info_job(const InfoJob& job);

std::string to_json(const InfoReport& report);  ///< info_json of mesh_stats.h
std::string to_text(const InfoReport& report);  ///< info_text of mesh_stats.h

}  // namespace surftex
