#include "surftex/pipeline/job.h"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <memory>

#include "surftex/bake/atlas.h"
#include "surftex/bake/bake.h"
#include "surftex/core/atomic_file.h"
#include "surftex/core/error.h"
#include "surftex/core/limits.h"
#include "surftex/eval/metrics.h"
#include "surftex/image/image.h"
#include "surftex/mesh/export.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/mesh_stats.h"
#include "surftex/hierarchy/surface_fit.h"
#include "surftex/mesh/remesh.h"
#include "surftex/mesh/units.h"
#include "surftex/render/render.h"
#include "surftex/synth/targets.h"

namespace surftex {

namespace {

std::string extension_of(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

void check_writable(const std::string& path) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IoError("cannot write '" + path + "': directory '" + dir.string() + "' does not exist (create it first)");
  if (::access(dir.c_str(), W_OK) != 0)
    throw IoError("cannot write '" + path + "': directory '" + dir.string() + "' is not writable");
  if (fs::is_directory(path, ec)) throw IoError("cannot write '" + path + "': it is a directory");
}

/// The kind of an output by its name: ".surface.glb" before ".glb".
std::string output_kind(const std::string& path) {
  std::string name = std::filesystem::path(path).filename().string();
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const std::string suffix = ".surface.glb";
  if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) return suffix;
  return extension_of(path);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void validate(const SynthJob& job) {
  check_limits(job.limits);
  if (job.sample.empty()) throw InvalidArgument("no sample image given: pass --sample IMAGE");
  if (job.mesh && job.plane) throw InvalidArgument("give either --mesh or --plane, not both");
  if (!job.mesh && !job.plane) throw InvalidArgument("nothing to texture: pass --mesh FILE or --plane N");
  if (job.plane) {
    if (*job.plane <= 0) throw InvalidArgument("--plane needs a positive size in pixels (got " + std::to_string(*job.plane) + ")");
    if (*job.plane > kMaxPlane)
      throw InvalidArgument("--plane " + std::to_string(*job.plane) + " is too large (at most " + std::to_string(kMaxPlane) + ")");
    if (job.faces || job.scale) throw InvalidArgument("--faces and --scale apply to --mesh; --plane N sets the size itself");
  }
  if (job.plane_render && !job.plane)
    throw InvalidArgument("--render applies to --plane N (a mesh's outputs are not rasterised from the grid)");
  if (job.faces && job.scale) throw InvalidArgument("give either --faces or --scale, not both");
  if (job.faces) check_faces(*job.faces);
  if (job.scale && !(*job.scale > 0 && std::isfinite(*job.scale)))
    throw InvalidArgument("--scale must be a positive length in mesh units");
  check_levels(job.levels);
  check_level_values(job.synthesis.passes, job.levels, 1, kMaxPasses, "--passes", true);
  check_level_values(job.synthesis.optimise, job.levels, 0, kMaxOptimise, "--optimise", true);
  check_range(job.synthesis.penalty_base, 1.0, kMaxPenaltyBase,
              "--penalty must be a number in [1, 1e6] (1 turns the count penalty off)");
  check_levels(job.synthesis.coherent_from_level, "--approx-from");
  if (job.synthesis.coherence)
    check_range(*job.synthesis.coherence, 0, kMaxCoherence, "--coherence must be in [0, 100] (0: off)");
  if (job.outputs.empty()) throw InvalidArgument("no output given: pass --out FILE (.obj, .glb, .ply, .surface.glb or .png)");
  if (job.texture_size != 0) check_texture_size(job.texture_size);
  if (job.texture_jpeg != 0 && (job.texture_jpeg < 1 || job.texture_jpeg > 100))
    throw InvalidArgument("--texture-jpeg " + std::to_string(job.texture_jpeg) +
                          " is not a JPEG quality in [1, 100] (try 90; 0 keeps PNG)");
  for (const std::string& o : job.outputs) {
    const std::string e = output_kind(o);
    if (e != ".ply" && e != ".glb" && e != ".png" && e != ".obj" && e != ".surface.glb")
      throw InvalidArgument("unknown output type '" + o + "': use a .obj, .glb, .ply, .surface.glb or .png file name");
    if ((e == ".obj" || e == ".glb") && !job.mesh)
      throw InvalidArgument("'" + o + "': a textured " + e.substr(1) +
                            " needs --mesh (a plane's texture is its .png; X.surface.glb holds the plane's faces)");
    if (e == ".obj") {
      const std::string stem = std::filesystem::path(o).replace_extension("").string();
      for (const std::string& other : job.outputs)
        if (std::filesystem::path(other).replace_extension("").string() == stem &&
            (extension_of(other) == ".png" || extension_of(other) == ".mtl"))
          throw InvalidArgument("'" + other + "' is the texture (or material) of '" + o + "': name the other output differently");
    }
    check_writable(o);
  }
  if (job.stats) {
    if (extension_of(*job.stats) != ".json") throw InvalidArgument("--stats needs a .json file name (got '" + *job.stats + "')");
    check_writable(*job.stats);
  }
  resolve_neighbourhood_sizes(job.neighbourhood_sizes, job.levels);
  const DirectionSpec& d = job.synthesis.direction;
  if (d.enabled()) {
    check_symmetry(d.symmetry);
    if (d.kind == DirectionKind::kAngle && !job.plane)
      throw InvalidArgument("--direction DEG applies to --plane N; on a mesh use x, y, z or a FILE of vectors");
    if (d.vertex_count >= 0 && job.plane)
      throw InvalidArgument("--direction FILE.ply holds one vector per vertex of an input mesh: use it with --mesh");
    check_oriented_options(job.synthesis);
  }
}

SynthJobReport run_synth_job(const SynthJob& job) {
  validate(job);
  const auto t_start = std::chrono::steady_clock::now();
  SynthJobReport rep;
  SynthStats& st = rep.stats;
  auto warn = [&](const std::string& w) {
    st.warnings.push_back(w);
    if (job.warn) job.warn(w);
  };
  auto stage = [&](const char* s) {
    if (job.stage) job.stage(s);
  };

  // --- load
  stage("load");
  auto t0 = std::chrono::steady_clock::now();
  const Image raw = load_sample(job.sample, job.limits);
  int K = job.levels;
  std::vector<std::string> sample_warnings;
  const Image sample = prepare_sample(raw, K, sample_warnings);
  for (const auto& w : sample_warnings) warn(w);
  TriMesh surface;
  CornerUVs surface_uvs;  // the input's own UVs, per corner (empty: none)
  if (job.mesh) {
    MeshReadReport mr;
    MeshReadOptions mo;
    mo.limits = job.limits;
    MeshData md = load_mesh_data(*job.mesh, mo, &mr);
    surface = std::move(md.mesh);
    surface_uvs = std::move(md.corner_uvs);
    for (const auto& w : mr.warnings) warn(*job.mesh + ": " + w);
    // The input's vertices: as the file holds them, or as welded (an OBJ's corners come in
    // split by their normals and UVs; welding joins them back).
    if (job.synthesis.direction.vertex_count != mr.raw_vertices)
      check_vertex_count(job.synthesis.direction, static_cast<std::int64_t>(surface.positions.size()));
  }
  // A mesh in absurd units (1e30 across, or 1e-30) is worked on scaled by 2^-unit, exactly, and
  // every output mapped back (mesh/units.h); ordinary meshes have unit == 0.
  std::int64_t scale_faces = 0;
  if (job.mesh && !job.faces && job.scale) scale_faces = faces_for_scale(surface, *job.scale, sample.width);
  const int unit = unit_exponent(surface);
  scale_by_power_of_two(surface, -unit);
  st.seconds.load = seconds_since(t0);

  // --- analysis, on a second thread while the surface is remeshed: the exemplar and its
  // search structures depend on the sample alone, and the remesh runs on one thread (CGAL,
  // then the regularisation). Its seconds are its own, spent alongside the remesh.
  ExemplarOptions eo;
  eo.levels = K;
  eo.neighbourhood_sizes = job.neighbourhood_sizes.empty()
                              ? method_defaults(job.synthesis.method, K, sample.width >> (K - 1)).neighbourhood
                              : job.neighbourhood_sizes;
  if (job.synthesis.direction.enabled()) eo.grid_angles = direction_grid_angles(job.synthesis.direction);
  struct Analysis {
    std::unique_ptr<Exemplar> ex;
    PreparedSearches searches;
    double seconds = 0;
  };
  // (A new thread starts from OMP_NUM_THREADS, not from the caller's omp_set_num_threads: pass
  // it on, so that a caller who asked for one thread gets no more.)
  const int threads = omp_get_max_threads();
  auto analysis = std::async(std::launch::async, [&sample, &eo, &job, threads] {
    omp_set_num_threads(threads);
    const auto t = std::chrono::steady_clock::now();
    Analysis a;
    a.ex = std::make_unique<Exemplar>(sample, eo);
    if (job.synthesis.method != Method::kTriplanar)  // (triplanar mapping searches nothing)
      a.searches = prepare_searches(*a.ex, job.synthesis.search, job.synthesis.direction.enabled(),
                                    job.synthesis.method == Method::kAppearance ? &job.synthesis.appearance : nullptr);
    a.seconds = seconds_since(t);
    return a;
  });

  // --- remesh (and the target hierarchy)
  stage("remesh");
  t0 = std::chrono::steady_clock::now();
  FaceHierarchy target;
  std::optional<SurfaceReference> reference;  // the input surface, which every level samples
  if (job.mesh) {
    const std::int64_t finest = job.faces ? *job.faces : job.scale ? scale_faces : kDefaultFaces;
    RemeshOptions ro;
    ro.target_faces = base_target_faces(finest, K);
    reference.emplace(surface);
    SurfaceFitOptions fo;
    fo.levels = K;
    target = fit_surface_hierarchy(*reference, ro, fo);  // (the base keeps the input's tips)
    if (target.base_colour_conflicts() > 0)
      warn("the remeshed base has " + std::to_string(target.base_colour_conflicts()) +
           " two-colouring conflicts (odd-valence vertices); their faces get an approximate pyramid");
  } else {
    target = plane_target(*job.plane, K);
  }
  const PyramidOps target_ops(target);
  st.seconds.remesh = seconds_since(t0);

  // --- analysis (usually done by now)
  stage("analysis");
  const Analysis A = analysis.get();
  const Exemplar& ex = *A.ex;
  st.seconds.analysis = A.seconds;

  // --- synthesis
  stage("synthesis");
  t0 = std::chrono::steady_clock::now();
  const bool prepared = !A.searches.level.empty() || !A.searches.oriented.empty();
  // (the user's direction vectors sit in the mesh's own units: scaled as the mesh was)
  SynthesisOptions so = job.synthesis;
  for (DirectionVector& v : so.direction.vectors)
    v.point = {std::ldexp(v.point.x, -unit), std::ldexp(v.point.y, -unit), std::ldexp(v.point.z, -unit)};
  const SynthesisResult R = synthesize(ex, target, target_ops, so, prepared ? &A.searches : nullptr);
  st.seconds.synthesis = seconds_since(t0);

  st.levels = K;
  for (int k = 0; k < K; ++k) {
    st.faces_per_level.push_back(target.level(k).num_faces());
    st.analysis_faces_per_level.push_back(static_cast<std::int64_t>(ex.candidates(k).size()));
  }
  st.histogram_w1 = 255.0 * histogram_w1(R.G.back(), target.finest().area, ex.face_values(K - 1), {});

  // --- write
  stage("write");
  t0 = std::chrono::steady_clock::now();
  TriMesh fine_in_units;
  if (unit != 0) {
    fine_in_units = target.finest().mesh;
    scale_by_power_of_two(fine_in_units, unit);
  }
  const TriMesh& fine = unit != 0 ? fine_in_units : target.finest().mesh;
  const FaceColours colours = to_face_colours(R.G.back());
  // The texture of the input mesh, baked once for every .obj / .glb output.
  std::string texture_png, texture_jpeg;  // (the JPEG for the GLB with --texture-jpeg)
  SynthStats::Texture tx;
  if (std::any_of(job.outputs.begin(), job.outputs.end(), [](const std::string& o) {
        const std::string k = output_kind(o);
        return k == ".obj" || k == ".glb";
      })) {
    const int n = job.texture_size != 0 ? job.texture_size : default_texture_size(fine.num_faces());
    tx.size = n;
    const bool finite = std::all_of(surface_uvs.begin(), surface_uvs.end(), [](const std::array<UV, 3>& f) {
      return std::all_of(f.begin(), f.end(), [](const UV& uv) { return std::isfinite(uv[0]) && std::isfinite(uv[1]); });
    });
    if (!finite) {
      warn(*job.mesh + ": some texture coordinates are NaN or infinite; ignored them all and made a new UV atlas");
      surface_uvs.clear();
    }
    if (surface_uvs.empty()) {
      const auto ta = std::chrono::steady_clock::now();
      AtlasOptions ao;
      ao.texture_size = n;
      AtlasReport ar;
      surface_uvs = make_atlas(surface, ao, &ar);
      tx.uv_source = "atlas";
      tx.atlas = SynthStats::Texture::Atlas{ar.charts, ar.coverage, ar.l2_stretch, seconds_since(ta)};
    } else {
      tx.uv_source = "input";
      Index outside = 0;
      for (const auto& f : surface_uvs)
        for (const UV& uv : f)
          if (!(uv[0] >= 0 && uv[0] <= 1 && uv[1] >= 0 && uv[1] <= 1)) {
            ++outside;
            break;
          }
      if (outside > 0)
        warn(std::to_string(outside) + " faces have UVs outside the unit square; their parts outside get no texels");
    }
    BakeOptions bo;
    bo.size = n;
    BakeReport br;
    // (Both surfaces in the working units: the bake measures distances between them.)
    const TextureImage tex = bake_texture(surface, surface_uvs, target.finest().mesh, R.G.back(), bo, &br);
    tx.texels_covered = br.covered_texels;
    tx.texels_overlapping = br.overlapping_texels;
    tx.seconds_bake = br.seconds;
    if (br.overlapping_texels > 0)
      warn(std::to_string(br.overlapping_texels) +
           " texels lie in two or more UV triangles (overlapping or mirrored islands): each takes the surface point "
           "of its lowest-numbered face, so the other faces there show that point's colour");
    if (br.degenerate_uv_faces > 0)
      warn(std::to_string(br.degenerate_uv_faces) + " faces have a zero-area UV triangle and get no texels of their own");
    texture_png = encode_png(tex);
    if (job.texture_jpeg != 0) texture_jpeg = encode_jpeg(tex, job.texture_jpeg);
    st.texture = tx;
  }
  // The input mesh as the textured outputs hold it: in its own units.
  TriMesh surface_in_units;
  if (unit != 0) {
    surface_in_units = surface;
    scale_by_power_of_two(surface_in_units, unit);
  }
  const TriMesh& user_mesh = unit != 0 ? surface_in_units : surface;
  for (const std::string& out : job.outputs) {
    const std::string e = output_kind(out);
    if (e == ".ply") {
      write_ply(out, fine, colours);
    } else if (e == ".surface.glb") {
      write_glb(out, fine, colours);
    } else if (e == ".glb") {
      write_textured_glb(out, user_mesh, surface_uvs, texture_jpeg.empty() ? texture_png : texture_jpeg);
    } else if (e == ".obj") {
      write_textured_obj(out, user_mesh, surface_uvs, texture_png);
      const std::filesystem::path p(out);
      rep.written.push_back(std::filesystem::path(p).replace_extension(".mtl").string());
      rep.written.push_back(std::filesystem::path(p).replace_extension(".png").string());
    } else if (job.mesh) {
      save_png(render_preview(target.finest().mesh, colours), out);  // (the view fits any unit)
    } else {
      save_png(plane_image(target, R.G.back(), *job.plane, job.plane_render.value_or(PlaneRender::kInverse)), out);
    }
    rep.written.push_back(out);
  }
  st.seconds.write = seconds_since(t0);
  st.seconds.total = seconds_since(t_start);

  st.seed = job.synthesis.seed;
  st.method = to_string(job.synthesis.method);
  st.search = to_string(job.synthesis.search);
  if (job.synthesis.search == SearchKind::kApprox) st.approx_from_level = job.synthesis.coherent_from_level;
  st.penalty_base = job.synthesis.penalty_base;
  const SynthesisOptions used = with_method_defaults(job.synthesis, K);
  st.passes = used.passes;
  st.coherence = *used.coherence;
  st.coherence_slope = *used.coherence_slope;
  st.optimise = job.synthesis.optimise;
  st.sample = {job.sample, raw.width, raw.height, sample.width};
  st.mesh = job.mesh;
  st.plane = job.plane.value_or(0);
  // The finest level against the input surface (mesh/displace.h), measured only for the stats
  // (both in the working units; the figures are relative to the input's diagonal).
  if (reference && job.stats) st.finest = measure_surface_fit(*reference, target.finest().mesh);
  for (int k = 0; k < K; ++k) {
    const auto& c = R.levels[k].counts;
    if (c.empty()) continue;
    std::uint32_t mx = 0;
    std::size_t unused = 0;
    double sum = 0;
    for (std::uint32_t x : c) mx = std::max(mx, x), unused += x == 0, sum += x;
    st.reuse.push_back({k, static_cast<double>(mx), sum / c.size(), static_cast<double>(unused) / c.size()});
  }
  for (int k = 0; k < K; ++k) {
    st.seconds_per_level.push_back(R.levels[k].seconds);
    st.searches_per_level.push_back(R.levels[k].searches);
  }
  rep.stats_json = to_json(st);
  if (job.stats) {
    write_file_atomically(*job.stats, rep.stats_json);
    rep.written.push_back(*job.stats);
  }
  return rep;
}

}  // namespace surftex
