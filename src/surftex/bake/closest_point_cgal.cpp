// CGAL AABB tree of a TriMesh's triangles (CGAL 5.5, AABB_tree with AABB_triangle_primitive):
// exact closest points in double precision, with the previous answer as a search hint.
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <boost/iterator/function_output_iterator.hpp>
#include <vector>

#include "surftex/bake/closest_point.h"
#include "surftex/core/error.h"

namespace surftex {

namespace {
using CpKernel = CGAL::Simple_cartesian<double>;
using CpTriangle = CpKernel::Triangle_3;
using CpPoint = CpKernel::Point_3;
using CpIterator = std::vector<CpTriangle>::const_iterator;
using CpPrimitive = CGAL::AABB_triangle_primitive<CpKernel, CpIterator, CGAL::Tag_true>;  // triangles cached in the tree
using CpTree = CGAL::AABB_tree<CGAL::AABB_traits<CpKernel, CpPrimitive>>;
CpPoint cp_point(const Vec3& v) { return {v.x, v.y, v.z}; }
}  // namespace

struct ClosestPointLocator::Impl {
  std::vector<CpTriangle> triangles;
  CpTree tree;
};

ClosestPointLocator::ClosestPointLocator(const TriMesh& mesh) : mesh_(mesh), impl_(std::make_unique<Impl>()) {
  if (mesh.faces.empty()) throw InvalidArgument("ClosestPointLocator: the mesh has no faces");
  impl_->triangles.reserve(mesh.faces.size());
  for (const auto& f : mesh.faces)
    impl_->triangles.emplace_back(cp_point(mesh.positions[f[0]]), cp_point(mesh.positions[f[1]]),
                                  cp_point(mesh.positions[f[2]]));
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
}

ClosestPointLocator::~ClosestPointLocator() = default;

SurfacePoint ClosestPointLocator::closest(const Vec3& q, const SurfacePoint* hint) const {
  const CpPoint p = cp_point(q);
  CpTree::Point_and_primitive_id r;
  if (hint && hint->face != kNone) {
    const CpTree::Point_and_primitive_id h(cp_point(hint->point), impl_->triangles.cbegin() + hint->face);
    r = impl_->tree.closest_point_and_primitive(p, h);
  } else {
    r = impl_->tree.closest_point_and_primitive(p);
  }
  SurfacePoint s;
  s.face = static_cast<Index>(r.second - impl_->triangles.cbegin());
  s.point = {r.first.x(), r.first.y(), r.first.z()};
  const auto& f = mesh_.faces[s.face];
  s.bary = closest_barycentric(s.point, mesh_.positions[f[0]], mesh_.positions[f[1]], mesh_.positions[f[2]]);
  return s;
}

void ClosestPointLocator::faces_in_box(const Vec3& lo, const Vec3& hi, std::vector<Index>& out) const {
  const CGAL::Bbox_3 box(lo.x, lo.y, lo.z, hi.x, hi.y, hi.z);
  struct Append {  // copy-assignable, as output iterators must be
    std::vector<Index>* out;
    CpIterator first;
    void operator()(const CpIterator& it) const { out->push_back(static_cast<Index>(it - first)); }
  };
  impl_->tree.all_intersected_primitives(
      box, boost::iterators::make_function_output_iterator(Append{&out, impl_->triangles.cbegin()}));
}

}  // namespace surftex
