// Closest points on a triangle mesh (CGAL's AABB tree behind a plain header: CGAL stays in the
// library's one CGAL translation unit, SURFTEX_CGAL_SOURCES).
#pragma once

#include <memory>
#include <vector>

#include "surftex/core/types.h"
#include "surftex/mesh/trimesh.h"

namespace surftex {

/// The closest point of a surface to a query: the face it lies on and its barycentric
/// coordinates there (b[i] weighs corner i of the face; they sum to 1).
struct SurfacePoint {
  Index face = kNone;
  Vec3 point;
  std::array<double, 3> bary{};
};

class ClosestPointLocator {
 public:
  /// Builds the tree over every face of `mesh` (kept by reference: it must outlive this).
  /// \throw InvalidArgument an empty mesh.
  explicit ClosestPointLocator(const TriMesh& mesh);
  ~ClosestPointLocator();
  ClosestPointLocator(const ClosestPointLocator&) = delete;
  ClosestPointLocator& operator=(const ClosestPointLocator&) = delete;

  /// The exact closest point of the surface to q. `hint`, when its face is set, is a
  /// previous answer near q: the search starts from its distance, which is much faster for
  /// coherent queries. Which face is returned when several are equally close (q closest to an
  /// edge or a vertex) depends on the hint; the point does not. Thread-safe (const).
  SurfacePoint closest(const Vec3& q, const SurfacePoint* hint = nullptr) const;

  /// Appends to `out` every face that meets the closed box [lo, hi] (the triangle itself,
  /// not only its bounding box), in the tree's order (deterministic). Thread-safe (const).
  void faces_in_box(const Vec3& lo, const Vec3& hi, std::vector<Index>& out) const;

 private:
  struct Impl;
  const TriMesh& mesh_;
  std::unique_ptr<Impl> impl_;
};

/// Barycentric coordinates of p (assumed in the triangle's plane, or projected onto it) in
/// triangle (a, b, c), clamped to the triangle (the closest point of the triangle to p).
std::array<double, 3> closest_barycentric(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace surftex
