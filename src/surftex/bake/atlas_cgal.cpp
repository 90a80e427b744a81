// LSCM chart flattening through CGAL's Surface_mesh_parameterization (CGAL 5.5, Eigen solver).
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_parameterization/LSCM_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/parameterize.h>

#include "surftex/bake/atlas_detail.h"

namespace surftex::atlas_detail {

namespace {
using LsKernel = CGAL::Simple_cartesian<double>;
using LsMesh = CGAL::Surface_mesh<LsKernel::Point_3>;
}  // namespace

bool flatten_lscm(const TriMesh& chart, std::vector<std::array<double, 2>>& uv) {
  namespace SMP = CGAL::Surface_mesh_parameterization;
  LsMesh sm;
  std::vector<LsMesh::Vertex_index> vs;
  vs.reserve(chart.positions.size());
  for (const Vec3& p : chart.positions) vs.push_back(sm.add_vertex(LsKernel::Point_3(p.x, p.y, p.z)));
  for (const auto& f : chart.faces)
    if (sm.add_face(vs[f[0]], vs[f[1]], vs[f[2]]) == LsMesh::null_face()) return false;
  const auto border = CGAL::Polygon_mesh_processing::longest_border(sm).first;
  if (border == LsMesh::null_halfedge()) return false;
  auto uvmap = sm.add_property_map<LsMesh::Vertex_index, LsKernel::Point_2>("h:uv").first;
  const SMP::Error_code err = SMP::parameterize(sm, SMP::LSCM_parameterizer_3<LsMesh>(), border, uvmap);
  if (err != SMP::OK) return false;
  uv.resize(chart.positions.size());
  for (std::size_t v = 0; v < vs.size(); ++v) {
    const auto q = get(uvmap, vs[v]);
    uv[v] = {q.x(), q.y()};
    if (!std::isfinite(uv[v][0]) || !std::isfinite(uv[v][1])) return false;
  }
  return true;
}

}  // namespace surftex::atlas_detail
