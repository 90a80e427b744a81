// Prints what each remeshing step gives on the test meshes (the tables of docs/remeshing.md).
// Not a test: build the target remesh_stats and run it, e.g.
//   build/tests/remesh_stats 2000 8000
// Arguments: target face counts (default 2000 8000); SURFTEX_MESHES="bunny sphere" picks meshes;
// SURFTEX_ROUNDS, SURFTEX_KEEP_BOUNDARY, SURFTEX_ANGLE_BOUND, SURFTEX_CREASES, SURFTEX_CREASE_MIN
// set the RemeshOptions of the same names; SURFTEX_DUMP=DIR writes each base as an OBJ there.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "surftex/core/error.h"
#include "surftex/hierarchy/base_stats.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/mesh_stats.h"
#include "surftex/mesh/remesh.h"

using namespace surftex;

namespace {

void print_row(const char* mesh, long target, const char* step, const MeshStats& s) {
  std::printf("| %s | %ld | %s | %d | %.1f | %d | %d | %.1f | %.3f | %.3f | %.2f |\n", mesh, target, step, s.faces,
              100.0 * s.valence6_fraction, s.odd_valence, s.coloring_conflicts, s.min_angle_deg, s.edge_length_cv,
              s.area_cv, s.seconds);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<long> targets;
  for (int i = 1; i < argc; ++i) targets.push_back(std::atol(argv[i]));
  if (targets.empty()) targets = {2000, 8000};
  std::vector<std::string> meshes = {"bunny", "elephant", "torus_knot", "mech_holes", "sphere"};
  if (const char* env = std::getenv("SURFTEX_MESHES")) {
    meshes.clear();
    std::istringstream ss(env);
    for (std::string s; ss >> s;) meshes.push_back(s);
  }
  std::printf("| mesh | target | step | faces | valence 6 %% | odd | conflicts | min angle | edge cv | area cv | s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& name : meshes) {
    const TriMesh input = load_mesh(std::string(SURFTEX_REPO_DATA) + "/meshes/" + name + ".obj");
    print_row(name.c_str(), 0, "input", compute_base_stats(input));
    for (long target : targets) {
      RemeshOptions opts;
      opts.target_faces = target;
      opts.record_stages = true;
      // Options for the trade-off rows of docs/remeshing.md.
      if (const char* v = std::getenv("SURFTEX_ROUNDS")) opts.regularize_rounds = std::atoi(v);
      if (const char* v = std::getenv("SURFTEX_KEEP_BOUNDARY")) opts.keep_boundary_vertices = std::atoi(v) != 0;
      if (const char* v = std::getenv("SURFTEX_ANGLE_BOUND")) opts.min_angle_bound_deg = std::atof(v);
      if (const char* v = std::getenv("SURFTEX_CREASE_MIN")) opts.crease_min_length = std::atof(v);
      if (const char* v = std::getenv("SURFTEX_CREASES")) opts.keep_sharp_creases = std::atoi(v) != 0;
      RemeshReport rep;
      try {
        const TriMesh base = remesh_to_base(input, opts, &rep);
        if (const char* dump = std::getenv("SURFTEX_DUMP")) {
          std::ofstream out(std::string(dump) + "/" + name + "_" + std::to_string(target) + ".obj");
          for (const Vec3& p : base.positions) out << "v " << p.x << " " << p.y << " " << p.z << "\n";
          for (const auto& f : base.faces) out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << "\n";
        }
      } catch (const Error& e) {
        std::printf("| %s | %ld | error: %s |\n", name.c_str(), target, e.what());
        continue;
      }
      for (const RemeshStage& st : rep.stages) {
        MeshStats stats = compute_base_stats(st.mesh);  // with the two-colouring conflicts
        stats.seconds = st.stats.seconds;
        print_row(name.c_str(), target, st.name.c_str(), stats);
      }
      std::fprintf(stderr, "%s %ld: L %.4g, %d CGAL runs, %d creases, %d flips, %d splits, %d collapses, %.2f s total\n",
                   name.c_str(), target, rep.target_edge_length, rep.remesh_runs, rep.crease_edges, rep.flips,
                   rep.splits, rep.collapses, rep.seconds);
    }
  }
  return 0;
}
