// Prints how faithful the finest level of a surface hierarchy is to its input, with and without
// the displacement (the tables of docs/remeshing.md). Not a test: build the target
// displace_stats and run it, e.g.
//   build/tests/displace_stats 50000 4
// Arguments: finest faces (default 50000) and levels K (default 4); SURFTEX_MESHES="bunny sphere"
// picks meshes (default: every mesh of data/meshes); SURFTEX_DUMP=DIR writes each displaced
// finest level as an OBJ there; SURFTEX_RENDER=DIR renders both finest levels with faces coloured
// by their distance to the input (red: >= 0.5 % of the diagonal); SURFTEX_RAY_FACTOR sets
// SurfaceReferenceOptions::max_ray_factor, SURFTEX_RELAX relax_rounds, SURFTEX_SNAP=0 snap_kept off,
// SURFTEX_TIP_ROUNDS / SURFTEX_TIP_PCT / SURFTEX_TIP_SPACING the SurfaceFitOptions; SURFTEX_DEBUG=1 prints the worst face and thinnest
// triangle of each displaced level to stderr, SURFTEX_DEBUG=2 also the farthest faces (with their
// vertices' distances to the input), the new vertices off the input per level and the flipped
// faces per connected component and per 2-unit cell.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <tuple>
#include <sstream>
#include <string>
#include <vector>

#include "surftex/core/error.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/hierarchy/surface_fit.h"
#include "surftex/mesh/displace.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/remesh.h"
#include "surftex/render/render.h"
#include "surftex/image/image.h"

using namespace surftex;

int main(int argc, char** argv) {
  const long finest = argc > 1 ? std::atol(argv[1]) : 50000;
  const int K = argc > 2 ? std::atoi(argv[2]) : 4;
  std::vector<std::string> meshes = {"bunny", "elephant", "torus_knot", "mech_holes", "sphere", "teapot_unclean"};
  if (const char* env = std::getenv("SURFTEX_MESHES")) {
    meshes.clear();
    std::istringstream ss(env);
    for (std::string s; ss >> s;) meshes.push_back(s);
  }
  std::printf("| mesh | base faces | finest faces | levels | mean %% | max %% | input->result max %% | result->input max %% | flipped | min angle | ray / closest / boundary / crease / kept | s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& name : meshes) {
    try {
      const TriMesh input = load_mesh(std::string(SURFTEX_REPO_DATA) + "/meshes/" + name + ".obj");
      RemeshOptions ro;
      ro.target_faces = base_target_faces(finest, K);
      const TriMesh base = remesh_to_base(input, ro);
      SurfaceReferenceOptions so;
      if (const char* v = std::getenv("SURFTEX_RAY_FACTOR")) so.max_ray_factor = std::atof(v);
      if (const char* v = std::getenv("SURFTEX_RELAX")) so.relax_rounds = std::atoi(v);
      if (const char* v = std::getenv("SURFTEX_SNAP")) so.snap_kept = std::atoi(v) != 0;
      const SurfaceReference ref(input, so);
      RemeshReport rr;
      remesh_to_base(input, ro, &rr);
      const Connectivity bc(base);
      Index base_creases = 0;
      for (char c : ref.crease_halfedges(base, bc)) base_creases += c;
      std::fprintf(stderr, "%s: %d input crease edges, %d kept by the remesher, %d base crease edges\n", name.c_str(),
                   ref.crease_edges(), rr.crease_edges, base_creases / 2);
      for (bool displaced : {false, true}) {
        const auto t0 = std::chrono::steady_clock::now();
        HierarchyOptions ho;
        std::vector<DisplaceReport> reports;
        if (displaced) {
          ho.reference = &ref;
          ho.reports = &reports;
        }
        SurfaceFitOptions fo;
        fo.levels = K;
        if (const char* v = std::getenv("SURFTEX_TIP_ROUNDS")) fo.tip_rounds = std::atoi(v);
        if (const char* v = std::getenv("SURFTEX_TIP_PCT")) fo.tip_distance_pct = std::atof(v);
        if (const char* v = std::getenv("SURFTEX_TIP_SPACING")) fo.tip_spacing = std::atof(v);
        SurfaceFitReport frep;
        const FaceHierarchy H = displaced ? fit_surface_hierarchy(ref, ro, fo, &frep)
                                          : FaceHierarchy::from_base(base, K, SubdivisionRule::kButterfly, ho);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (displaced) {
          (void)FaceHierarchy::from_base(H.level(0).mesh, K, SubdivisionRule::kButterfly, ho);  // (its reports)
          std::string hist;
          for (double x : frep.history_pct) hist += " " + std::to_string(x).substr(0, 5);
          std::fprintf(stderr, "%s: %d rounds, %zu tips kept, max vertex distance per round%s\n", name.c_str(),
                       frep.rounds, frep.tips.size(), hist.c_str());
        }
        const SurfaceFit fit = measure_surface_fit(ref, H.finest().mesh);
        if (std::getenv("SURFTEX_DEBUG") && displaced) {
          const TriMesh& fm = H.finest().mesh;
          double worst = 0;
          Index wf = 0;
          for (Index f = 0; f < fm.num_faces(); ++f) {
            const Vec3 c = face_centroid(fm, f);
            const double d = distance(ref.closest_point(c), c);
            if (d > worst) worst = d, wf = f;
          }
          if (std::getenv("SURFTEX_DEBUG")[0] == '2') {
            // The farthest faces, one per neighbourhood (3 finest edges), with their vertices'
            // distances to the input and levels.
            std::vector<std::pair<double, Index>> fd;
            for (Index f = 0; f < fm.num_faces(); ++f) {
              const Vec3 c = face_centroid(fm, f);
              fd.emplace_back(distance(ref.closest_point(c), c), f);
            }
            std::sort(fd.begin(), fd.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
            std::vector<Vec3> shown;
            const Connectivity fc(fm);
            auto lvl = [&](Index v) { for (int k = 0; k < H.num_levels(); ++k) if (v < H.level(k).mesh.num_vertices()) return k; return -1; };
            for (int k = 1; k < H.num_levels(); ++k) {
              const TriMesh& lm = H.level(k).mesh;
              int off = 0;
              double mx = 0;
              for (Index v = H.level(k - 1).mesh.num_vertices(); v < lm.num_vertices(); ++v) {
                const double dv = distance(ref.closest_point(lm.positions[v]), lm.positions[v]) / ref.diagonal();
                off += dv > 0.002;
                mx = std::max(mx, dv);
              }
              std::fprintf(stderr, "  level %d: %d new vertices off the input by > 0.2 %%, max %.3f %%\n", k, off, 100 * mx);
            }
            {
              // Flipped faces per connected component, and the 2-unit cells with the most of them.
              std::vector<Index> parent(static_cast<std::size_t>(fm.num_vertices()));
              for (Index v = 0; v < fm.num_vertices(); ++v) parent[static_cast<std::size_t>(v)] = v;
              std::function<Index(Index)> root = [&](Index v) {
                return parent[static_cast<std::size_t>(v)] == v ? v : parent[static_cast<std::size_t>(v)] = root(parent[static_cast<std::size_t>(v)]);
              };
              for (const auto& t : fm.faces) parent[static_cast<std::size_t>(root(t[1]))] = parent[static_cast<std::size_t>(root(t[2]))] = root(t[0]);
              std::map<Index, std::pair<int, int>> per_component;  // (faces, flipped)
              std::map<std::tuple<int, int, int>, int> cells;
              for (Index f = 0; f < fm.num_faces(); ++f) {
                Vec3 n_in;
                const Vec3 c = face_centroid(fm, f);
                ref.closest_point(c, &n_in);
                const bool flipped = !(dot(face_normal(fm, f), n_in) > 0);
                auto& pc = per_component[root(fm.faces[f][0])];
                ++pc.first;
                pc.second += flipped;
                if (flipped) ++cells[{(int)std::floor(c.x / 2), (int)std::floor(c.y / 2), (int)std::floor(c.z / 2)}];
              }
              for (const auto& [r, pc] : per_component)
                std::fprintf(stderr, "  component of vertex %d: %d faces, %d flipped\n", (int)r, pc.first, pc.second);
              std::vector<std::pair<int, std::tuple<int, int, int>>> by_count;
              for (const auto& [k, n] : cells) by_count.emplace_back(n, k);
              std::sort(by_count.rbegin(), by_count.rend());
              for (std::size_t i = 0; i < by_count.size() && i < 6; ++i)
                std::fprintf(stderr, "  flipped faces in the cell [%d, %d) x [%d, %d) x [%d, %d): %d\n",
                             2 * std::get<0>(by_count[i].second), 2 * std::get<0>(by_count[i].second) + 2,
                             2 * std::get<1>(by_count[i].second), 2 * std::get<1>(by_count[i].second) + 2,
                             2 * std::get<2>(by_count[i].second), 2 * std::get<2>(by_count[i].second) + 2, by_count[i].first);
            }
            for (const auto& [d, f] : fd) {
              if (shown.size() >= 12 || d < 0.003 * ref.diagonal()) break;
              const Vec3 c = face_centroid(fm, f);
              bool near = false;
              for (const Vec3& q : shown) near = near || distance(q, c) < 0.03 * ref.diagonal();
              if (near) continue;
              shown.push_back(c);
              const auto& t = fm.faces[f];
              std::fprintf(stderr, "  far face %.3f %% at (%.4g %.4g %.4g), closest (%.4g %.4g %.4g):", 100 * d / ref.diagonal(), c.x, c.y, c.z,
                           ref.closest_point(c).x, ref.closest_point(c).y, ref.closest_point(c).z);
              for (Index v : t)
                std::fprintf(stderr, " v%d L%d b%d d%.3f%%", v, lvl(v), (int)fc.is_boundary_vertex(v),
                             100 * distance(ref.closest_point(fm.positions[v]), fm.positions[v]) / ref.diagonal());
              std::fprintf(stderr, " edges %.3g %.3g %.3g\n", distance(fm.positions[t[0]], fm.positions[t[1]]),
                           distance(fm.positions[t[1]], fm.positions[t[2]]), distance(fm.positions[t[2]], fm.positions[t[0]]));
            }
          }
          const auto& t = fm.faces[wf];
          std::fprintf(stderr, "  worst centroid %.3f %% at face %d (%g %g %g), vertices %d %d %d, edges %.4g %.4g %.4g\n",
                       100 * worst / ref.diagonal(), wf, face_centroid(fm, wf).x, face_centroid(fm, wf).y,
                       face_centroid(fm, wf).z, t[0], t[1], t[2], distance(fm.positions[t[0]], fm.positions[t[1]]),
                       distance(fm.positions[t[1]], fm.positions[t[2]]), distance(fm.positions[t[2]], fm.positions[t[0]]));
          {
            double amin = 180;
            Index af = 0;
            for (Index f = 0; f < fm.num_faces(); ++f) {
              const auto& t = fm.faces[f];
              for (int i = 0; i < 3; ++i) {
                const Vec3 u = fm.positions[t[(i + 1) % 3]] - fm.positions[t[i]], w = fm.positions[t[(i + 2) % 3]] - fm.positions[t[i]];
                const double a = std::atan2(norm(cross(u, w)), dot(u, w)) * 180 / 3.14159265358979;
                if (a < amin) amin = a, af = f;
              }
            }
            const Connectivity fc(fm);
            const auto& t = fm.faces[af];
            auto lvl = [&](Index v) { for (int k = 0; k < H.num_levels(); ++k) if (v < H.level(k).mesh.num_vertices()) return k; return -1; };
            std::fprintf(stderr, "  min angle %.3g at face %d: vertices %d (L%d, b%d) %d (L%d, b%d) %d (L%d, b%d), edges %.3g %.3g %.3g\n", amin, af,
                         t[0], lvl(t[0]), (int)fc.is_boundary_vertex(t[0]), t[1], lvl(t[1]), (int)fc.is_boundary_vertex(t[1]), t[2], lvl(t[2]), (int)fc.is_boundary_vertex(t[2]),
                         distance(fm.positions[t[0]], fm.positions[t[1]]), distance(fm.positions[t[1]], fm.positions[t[2]]), distance(fm.positions[t[2]], fm.positions[t[0]]));
          }
          for (std::size_t k = 0; k < reports.size(); ++k)
            std::fprintf(stderr, "  level %zu: max move %.3f %%, %d closest, %d relaxed\n", k + 1, 100 * reports[k].max_move / ref.diagonal(), reports[k].closest, reports[k].relaxed);
        }
        DisplaceReport sum;
        for (const DisplaceReport& r : reports) {
          sum.ray_hits += r.ray_hits;
          sum.closest += r.closest;
          sum.boundary += r.boundary;
          sum.crease += r.crease;
          sum.kept += r.kept;
        }
        char counts[128] = "-";
        if (displaced) std::snprintf(counts, sizeof counts, "%d / %d / %d / %d / %d", sum.ray_hits, sum.closest, sum.boundary, sum.crease, sum.kept);
        std::printf("| %s%s | %d | %d | %d | %.3f | %.3f | %.3f | %.3f | %d | %.2f | %s | %.2f |\n", name.c_str(),
                    displaced ? "" : " (not displaced)", H.level(0).num_faces(), fit.faces, K, fit.fidelity.mean_pct,
                    fit.fidelity.max_pct, fit.fidelity.input_to_result_max_pct, fit.fidelity.result_to_input_max_pct,
                    fit.flipped_faces, fit.min_angle_deg, counts, secs);
        std::fflush(stdout);
        if (const char* dir = std::getenv("SURFTEX_RENDER")) {
          // Faces coloured by their centroid's distance to the input: white 0, red >= 0.5 % of the diagonal.
          const TriMesh& fm = H.finest().mesh;
          FaceSignal col(fm.num_faces());
          for (Index f = 0; f < fm.num_faces(); ++f) {
            const Vec3 c = face_centroid(fm, f);
            Vec3 n_in;
            const float t = static_cast<float>(std::min(1.0, distance(ref.closest_point(c, &n_in), c) / (0.005 * ref.diagonal())));
            col[f] = {1.0f, 1.0f - t, 1.0f - t};
            if (!(dot(face_normal(fm, f), n_in) > 0)) col[f] = {0.1f, 0.3f, 1.0f};  // flipped: blue
          }
          for (double az : {35.0, 215.0}) {
            RenderOptions opt;
            opt.azimuth_deg = az;
            opt.width = opt.height = 800;
            save_png(render_preview(fm, col, opt), std::string(dir) + "/" + name + (displaced ? "_d" : "_p") + "_" +
                                                        std::to_string(static_cast<int>(az)) + ".png");
          }
        }
        if (const char* dump = std::getenv("SURFTEX_DUMP"); dump && displaced) {
          std::ofstream out(std::string(dump) + "/" + name + "_" + std::to_string(finest) + ".obj");
          for (const Vec3& p : H.finest().mesh.positions) out << "v " << p.x << " " << p.y << " " << p.z << "\n";
          for (const auto& f : H.finest().mesh.faces) out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << "\n";
        }
      }
    } catch (const Error& e) {
      std::printf("| %s | error: %s |\n", name.c_str(), e.what());
    }
  }
  return 0;
}
