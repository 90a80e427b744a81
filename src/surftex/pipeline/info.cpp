#include "surftex/pipeline/info.h"

#include <chrono>

#include "surftex/core/error.h"
#include "surftex/core/limits.h"
#include "surftex/hierarchy/base_stats.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/mesh/io.h"
#include "surftex/hierarchy/surface_fit.h"
#include "surftex/mesh/remesh.h"
#include "surftex/mesh/units.h"

namespace surftex {

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

void validate(const InfoJob& job) {
  if (job.mesh.empty()) throw InvalidArgument("no mesh given: pass a mesh file (surftex info MESH)");
  if (job.faces) check_faces(*job.faces);
  check_levels(job.levels);
  check_limits(job.limits);
}

InfoReport run_info_job(const InfoJob& job) {
  validate(job);
  InfoReport rep;
  auto t0 = std::chrono::steady_clock::now();
  MeshReadOptions mo;
  mo.limits = job.limits;
  const TriMesh mesh = load_mesh(job.mesh, mo);
  rep.input = compute_base_stats(mesh);
  rep.input.seconds = seconds_since(t0);
  if (job.faces) {
    t0 = std::chrono::steady_clock::now();
    RemeshOptions ro;
    ro.target_faces = base_target_faces(*job.faces, job.levels);
    // In absurd units, remeshed scaled by a power of two and mapped back (mesh/units.h).
    TriMesh scaled = mesh;
    const int unit = unit_exponent(scaled);
    scale_by_power_of_two(scaled, -unit);
    // The base and the finest level of the hierarchy the synthesis would texture, displaced
    // onto the input (in the working units: the figures are relative to the input's diagonal).
    const SurfaceReference reference(scaled);
    SurfaceFitOptions fo;
    fo.levels = job.levels;
    const FaceHierarchy H = fit_surface_hierarchy(reference, ro, fo);
    TriMesh base_in_units = H.level(0).mesh;
    scale_by_power_of_two(base_in_units, unit);
    rep.remeshed = compute_base_stats(base_in_units);
    rep.remeshed->seconds = seconds_since(t0);
    rep.finest = measure_surface_fit(reference, H.finest().mesh);
  }
  return rep;
}

std::string to_json(const InfoReport& r) {
  return info_json(r.input, r.remeshed ? &*r.remeshed : nullptr, 2, r.finest ? &*r.finest : nullptr) + "\n";
}
std::string to_text(const InfoReport& r) {
  return info_text(r.input, r.remeshed ? &*r.remeshed : nullptr, r.finest ? &*r.finest : nullptr);
}

}  // namespace surftex
