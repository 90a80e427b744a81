// Headless preview renderer: a still image of a face-coloured mesh, for reports and for people
// to look at without opening a 3-D viewer. Mesa's OSMesa (software, llvmpipe): no display and
// no GPU needed, and the same input gives the same pixels on every run.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "surftex/core/types.h"
#include "surftex/image/image.h"
#include "surftex/mesh/trimesh.h"

namespace surftex {

struct RenderOptions {
  int width = 1024;
  int height = 1024;
  /// Camera direction from the mesh centre, in degrees: azimuth about +Y from +Z towards +X,
  /// elevation above the XZ plane (+Y is up). The default is a three-quarter view.
  double azimuth_deg = 35.0;
  double elevation_deg = 25.0;
  /// Vertical field of view of the perspective camera, degrees, in (0, 170).
  double fov_deg = 30.0;
  /// The bounding sphere fills this fraction of the smaller image side, in (0, 1].
  double fill = 0.9;
  /// Rendered at supersample x the size, then box-averaged (antialiasing), 1..4.
  int supersample = 2;
  RGB background = {0.85f, 0.85f, 0.85f};
  /// Lighting: colour * (ambient + key * max(0, n . l)), the key light fixed relative to the
  /// camera (from the upper left, behind the viewer). Back faces of open meshes are lit from
  /// their own side (two-sided lighting), so holes show the inside instead of black.
  float ambient = 0.35f;
  float key = 0.65f;
};

/// Renders `mesh` with one flat colour per face (channels in [0, 1]), perspective, depth-tested,
/// framed by its bounding sphere. Returns options.width x options.height pixels, row 0 on top.
/// Each of the supersample^2 samples per pixel is 8-bit (the background too: 0.85 comes out as
/// 217 / 255), and a pixel is their mean.
/// \throw InvalidArgument colours.size() != mesh.num_faces(), an empty mesh, a face index out
///                        of range, non-finite positions, or options out of range.
/// \throw Error           the OSMesa context cannot be created (Mesa's libOSMesa missing or
///                        out of memory).
Image render_preview(const TriMesh& mesh, const FaceSignal& colours, const RenderOptions& options = {});

/// The same with 8-bit colours (value / 255).
Image render_preview(const TriMesh& mesh, const std::vector<std::array<std::uint8_t, 3>>& colours,
                     const RenderOptions& options = {});

}  // namespace surftex
