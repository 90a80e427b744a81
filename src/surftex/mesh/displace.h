// The textured surface is the user's surface: displaced subdivision and fidelity measures.
//
// The face hierarchy subdivides a coarse base G_0 with the butterfly rule (paper section 4.3),
// so on its own its finest level is a smooth interpolation of the base, not the input: where the
// base is coarser than the input's detail (ear tips, curls, an open rim) the detail is lost.
// Lee, Moreton and Hoppe (2000), "Displaced subdivision surfaces", fix this by sampling a scalar
// displacement: each point of the subdivided domain surface casts a ray along its normal and
// the original surface is where the ray meets it. SurfaceReference does that level by level:
// every new vertex of a subdivided level goes onto the input surface (along the domain normal,
// or to the closest point where the ray misses or meets a far or back-facing sheet); a new
// vertex on a boundary edge goes onto the input's boundary curve and one on a crease edge onto
// the input's crease polyline. Each level's butterfly then starts from the displaced level
// before it, so every level is a faithful sampling of the input and the hierarchy stays smooth.
// docs/remeshing.md has what this gives on the shared meshes.
//
// The AABB trees are CGAL's; they live in the CGAL unit (displace.cpp) behind this header.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "surftex/mesh/trimesh.h"

namespace surftex {

struct SurfaceReferenceOptions {
  /// Input edges with a dihedral angle above this (degrees) form the crease polylines that new
  /// vertices on crease edges are projected onto (the remesher's crease_angle_deg).
  double crease_angle_deg = 60;
  /// A ray hit farther from the domain point than this multiple of the edge's length (the
  /// coarse edge the new vertex splits) is a far sheet: the closest point is taken instead.
  double max_ray_factor = 2.0;
  /// Rounds of tangential relaxation of the interior new vertices on the input after each
  /// displacement step (SurfaceReference::displace); 0: none.
  int relax_rounds = 2;
  /// In the relaxation, put the new vertices that the fold guard kept at their domain point
  /// (off the input) back onto the input where that folds no face (docs/remeshing.md, "snap").
  bool snap_kept = true;
};

/// Two-sided distance between two surfaces as % of the bounding-box diagonal of `input`:
/// points sampled uniformly by area on each surface (`samples` per surface, stratified, from a
/// counter-based generator seeded with `seed`), each one's distance to the nearest point of a
/// triangle of the other surface (CGAL AABB tree). mean_pct is the mean of the two one-sided
/// means, max_pct the largest distance found either way (a sampled Hausdorff distance).
struct FidelityOptions {
  std::int64_t samples = 100000;
  std::uint64_t seed = 1;
};
struct Fidelity {
  double mean_pct = 0;
  double max_pct = 0;
  double input_to_result_max_pct = 0;  ///< input points far from the result: detail lost
  double result_to_input_max_pct = 0;  ///< result points far from the input: bulges
};
class SurfaceReference;
/// measure_fidelity (below) with the input's tree already built (`reference` holds the input).
Fidelity measure_fidelity(const SurfaceReference& reference, const TriMesh& result, const FidelityOptions& opts = {});

/// What one displacement step did (counts of new vertices).
struct DisplaceReport {
  Index ray_hits = 0;      ///< put where the domain normal meets the input
  Index closest = 0;       ///< no usable hit: the closest input point
  Index boundary = 0;      ///< on a boundary edge: halfway along the input's boundary curve between its ends
  Index crease = 0;        ///< on a crease edge: the closest point of the input's crease polylines
  Index kept = 0;          ///< left at the domain point: the closest point was far, or the move folded a face
  Index relaxed = 0;       ///< accepted relaxation moves (all rounds)
  double max_move = 0;     ///< largest distance from the butterfly point (mesh units), before the relaxation
};

/// The input surface, held for displacement and distance queries (CGAL AABB trees of its
/// faces, of its boundary edges and of its crease edges). Immutable once built; its queries
/// may run on any number of threads.
class SurfaceReference {
 public:
  /// `input`: a manifold, consistently oriented mesh (as load_mesh returns it) with at least
  /// one face of non-zero area. Throws InvalidArgument otherwise or for options out of range.
  explicit SurfaceReference(const TriMesh& input, const SurfaceReferenceOptions& opts = {});
  ~SurfaceReference();
  SurfaceReference(SurfaceReference&&) noexcept;
  SurfaceReference& operator=(SurfaceReference&&) noexcept;
  SurfaceReference(const SurfaceReference&) = delete;
  SurfaceReference& operator=(const SurfaceReference&) = delete;

  const TriMesh& mesh() const;
  /// Diagonal of the input's bounding box.
  double diagonal() const;
  Index crease_edges() const;  ///< input edges above the crease angle (not boundary edges)

  /// Flags per halfedge of `mesh` (1 where its edge runs along an input crease): both ends on
  /// the input's crease polylines, the midpoint within a quarter of the edge's length of them,
  /// and the edge within 25 degrees of the crease's direction there. Boundary edges are 0.
  std::vector<char> crease_halfedges(const TriMesh& mesh, const Connectivity& conn) const;

  /// One displacement step. `fine` is subdivide(coarse, coarse_conn, rule) (its old vertices
  /// are the coarse ones, its new vertex on coarse halfedge 3f+i is fine.faces[4f][i]); its new
  /// vertices are moved onto the input surface as the file comment says, each from its own
  /// butterfly point and the domain normal there (the area-weighted normal of its fine faces),
  /// so the result does not depend on the number of threads. `coarse_crease` (per coarse
  /// halfedge, as crease_halfedges returns, or empty for none) marks the crease edges; the
  /// return value is the same flags for the fine halfedges (the two halves of a crease edge).
  std::vector<char> displace(const TriMesh& coarse, const Connectivity& coarse_conn,
                             const std::vector<char>& coarse_crease, TriMesh& fine,
                             DisplaceReport* report = nullptr) const;

  /// Closest point of the input surface, and the unit normal of the input face it lies on.
  Vec3 closest_point(const Vec3& p, Vec3* normal = nullptr) const;

  /// Faces of `result` that point against the input: the normal of the face and that of the
  /// input face nearest its centroid have a negative dot product (degenerate faces count too).
  Index flipped_faces(const TriMesh& result) const;

 private:
  friend Fidelity measure_fidelity(const SurfaceReference&, const TriMesh&, const FidelityOptions&);
  friend std::vector<Index> far_input_vertices(const SurfaceReference&, const TriMesh&, double, double,
                                               const std::vector<Index>&, Index, double*, Index*);
  struct Impl;
  static Index relax_new_vertices(const Impl& I, TriMesh& fine, Index nvc, const std::vector<char>& movable,
                                  const std::vector<Vec3>& domain_normal, int rounds);
  std::unique_ptr<Impl> impl_;
};

/// Input vertices that `result` misses (tips a coarse base cuts off: ear tips, tusks), for a
/// base that keeps them as vertices (RemeshOptions::keep_vertices): the input vertices whose
/// distance to the triangles of `result` is more than `min_distance` (mesh units) and not
/// below that of any input neighbour (a local maximum; ties go to the lower index), in
/// decreasing distance, each farther than `spacing` from those picked before it and from the
/// vertices in `taken`; at most `max_count`. The other way too: a vertex of `result` farther
/// than min_distance from the input (the farthest centroid of its faces, and farther than its
/// neighbours; a base face spanning a funnel, a sharp lip or the two sides of a thin part,
/// which no ray from it reaches) asks for the input vertex nearest its closest input point,
/// ranked by that distance. `max_distance` receives the largest distance of an
/// input vertex to `result` or of a result face's centroid to the input, `flipped` the number
/// of result faces that point against the input face nearest their centroid (flipped_faces).
/// The same on any number of threads.
std::vector<Index> far_input_vertices(const SurfaceReference& reference, const TriMesh& result, double min_distance,
                                      double spacing, const std::vector<Index>& taken, Index max_count,
                                      double* max_distance = nullptr, Index* flipped = nullptr);

/// Throws InvalidArgument for an empty or zero-area mesh or samples < 1.
Fidelity measure_fidelity(const TriMesh& input, const TriMesh& result, const FidelityOptions& opts = {});

/// The finest level of a surface hierarchy against its input: what `surftex info` and the
/// synth stats report.
struct SurfaceFit {
  Index faces = 0;
  double min_angle_deg = 0;   ///< smallest interior angle of any face
  Index flipped_faces = 0;    ///< SurfaceReference::flipped_faces
  Fidelity fidelity;
  double seconds = 0;         ///< time of the measurement
};
SurfaceFit measure_surface_fit(const SurfaceReference& reference, const TriMesh& finest, const FidelityOptions& opts = {});

}  // namespace surftex
