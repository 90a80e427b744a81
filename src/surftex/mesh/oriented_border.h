// The nearest point of an input's boundary curves on a segment that runs the right way. Internal
// to the CGAL translation unit (remesh.cpp, displace.cpp): it includes CGAL's AABB tree.
//
// Two components of an input may have boundary loops side by side that run opposite ways:
// teapot_unclean's lid sits in the body's opening, the lid's rim (radius 6.4) half a unit
// inside the body's (6.9), both at y = 4.125. The nearest boundary segment alone then puts a
// point of one rim onto the other one: the remesher's base had its body rim on the lid's rim
// curve, and the displacement then sent the rim's new vertices halfway round the lid's loop,
// the wrong way (12.8 units, 31 % of the diagonal, across the opening). A boundary point of a
// mesh knows which way its boundary runs (its faces on the left, as the input's boundary
// halfedges have theirs), and that picks the loop: the nearest segment whose direction has a
// positive dot product with the point's boundary tangent.
#pragma once

#include <algorithm>
#include <cmath>
#include <iterator>
#include <vector>

#include <CGAL/Bbox_3.h>

#include "surftex/mesh/trimesh.h"

namespace surftex::border_detail {

/// The point of segment s nearest p.
template <class Segment, class Point>
Point closest_on(const Segment& s, const Point& p) {
  const auto a = s.source(), b = s.target();
  const auto ab = b - a, ap = p - a;
  const double len2 = CGAL::to_double(ab.squared_length());
  const double t = len2 > 0 ? std::clamp(CGAL::to_double(ab * ap) / len2, 0.0, 1.0) : 0.0;
  return a + t * ab;
}

/// The point nearest `p` on the segments of `tree` (an AABB tree over `segs`, segments as
/// std::vector<Segment>::const_iterator primitives) whose direction has a positive dot product
/// with `dir`, when one is at most `reach` farther than the nearest point of all; else that
/// nearest point. `index` (optional) receives the chosen segment's index in `segs`. `scale`
/// (the size of the input) bounds the search. Ties go to the lower index, so the answer does not
/// depend on the tree's traversal.
template <class Tree, class Segment, class Point>
Point closest_along(const Tree& tree, const std::vector<Segment>& segs, const Point& p, const Vec3& dir, double scale,
                    double reach, std::size_t* index = nullptr) {
  const auto hit = tree.closest_point_and_primitive(p);
  const std::size_t first = static_cast<std::size_t>(hit.second - segs.cbegin());
  auto along = [&](std::size_t k) {
    const auto d = segs[k].target() - segs[k].source();
    return d.x() * dir.x + d.y() * dir.y + d.z() * dir.z > 0;
  };
  if (along(first) || !(norm(dir) > 0)) {
    if (index) *index = first;
    return hit.first;
  }
  const double d0 = std::sqrt(CGAL::to_double(CGAL::squared_distance(p, hit.first)));
  const double r_max = std::min(4 * scale, d0 + reach);
  for (double r = std::min(r_max, std::max(2 * d0, 1e-9 * scale));; r = std::min(r_max, 2 * r)) {
    std::vector<typename std::vector<Segment>::const_iterator> near;
    const double x = CGAL::to_double(p.x()), y = CGAL::to_double(p.y()), z = CGAL::to_double(p.z());
    tree.all_intersected_primitives(CGAL::Bbox_3(x - r, y - r, z - r, x + r, y + r, z + r), std::back_inserter(near));
    double best = r;  // (a segment nearer than r meets the box: the best one found within r is the nearest)
    std::size_t bi = segs.size();
    Point bp = hit.first;
    for (const auto& it : near) {
      const std::size_t k = static_cast<std::size_t>(it - segs.cbegin());
      if (!along(k)) continue;
      const Point q = closest_on(*it, p);
      const double dq = std::sqrt(CGAL::to_double(CGAL::squared_distance(p, q)));
      if (dq < best || (dq == best && k < bi)) best = dq, bi = k, bp = q;
    }
    if (bi < segs.size()) {
      if (index) *index = bi;
      return bp;
    }
    if (r >= r_max) break;
  }
  if (index) *index = first;
  return hit.first;
}

}  // namespace surftex::border_detail
