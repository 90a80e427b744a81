#include "surftex/eval/evaluate.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "surftex/core/error.h"
#include "surftex/core/limits.h"
#include "surftex/eval/emd.h"
#include "surftex/eval/metrics.h"
#include "surftex/hierarchy/neighbourhood.h"
#include "surftex/image/raster.h"

namespace surftex {

namespace {

// The query of a complete neighbourhood in the three rotations, laid out as synthesis lays it
// out (synth/synthesize.cpp): query sector (s + r) % 3 faces candidate sector s.
void neighbourhood_query(const Neighbourhoods& N, const FaceSignal& G, Index f, Query& q) {
  const int n = N.size, p = n / 3, dim = 3 * n;
  q.dim = dim;
  q.rotated.resize(3 * static_cast<std::size_t>(dim));
  q.weight.assign(3 * static_cast<std::size_t>(dim), 1.f);
  q.has_wildcards = false;
  const Index* nb = N.of(f);
  for (int r = 0; r < 3; ++r)
    for (int s = 0; s < 3; ++s)
      for (int i = 0; i < p; ++i) {
        const RGB& x = G[nb[((s + r) % 3) * p + i]];
        float* v = q.rotated.data() + r * dim + 3 * (s * p + i);
        for (int c = 0; c < 3; ++c) v[c] = x[c];
      }
}

// Mean distance to the nearest candidate over (a strided subset of) the complete
// neighbourhoods of `level` under the signals `G` (one per result signal).
// `on`: faces that count (empty: all); a neighbourhood counts when all its faces do, as the
// Exemplar's candidates (exemplar.cpp).
void measure_neighbourhoods(const HierarchyLevel& level, const std::vector<const FaceSignal*>& G,
                            const std::vector<std::uint8_t>& on, const CandidateSet& cands,
                            const NeighbourSearch& search, std::int64_t max_queries, LevelEval& out) {
  const Neighbourhoods N = build_neighbourhoods(level.conn, level.num_faces(), cands.neighbourhood);
  std::vector<Index> usable;
  for (Index f = 0; f < level.num_faces(); ++f) {
    if (!N.complete(f)) continue;
    if (!on.empty()) {
      const Index* nb = N.of(f);
      if (!on[f] || !std::all_of(nb, nb + N.size, [&](Index g) { return on[g] != 0; })) continue;
    }
    usable.push_back(f);
  }
  std::vector<std::pair<int, Index>> complete;  // (signal, face)
  for (std::size_t s = 0; s < G.size(); ++s)
    for (Index f : usable) complete.push_back({static_cast<int>(s), f});
  out.complete = static_cast<std::int64_t>(complete.size());
  std::vector<std::pair<int, Index>> chosen;
  const std::int64_t n = out.complete;
  if (max_queries > 0 && n > max_queries) {
    for (std::int64_t i = 0; i < max_queries; ++i) chosen.push_back(complete[static_cast<std::size_t>(i * n / max_queries)]);
  } else {
    chosen = std::move(complete);
  }
  out.measured = static_cast<std::int64_t>(chosen.size());
  if (chosen.empty()) return;
  std::vector<double> d(chosen.size());
  const Penalty none{};
  #pragma omp parallel
  {
    Query q;
    #pragma omp for schedule(dynamic, 16)
    for (std::int64_t i = 0; i < static_cast<std::int64_t>(chosen.size()); ++i) {
      neighbourhood_query(N, *G[chosen[i].first], chosen[i].second, q);
      const Match m = search.find(q, none);
      d[i] = 255.0 * std::sqrt(std::max(0.0, static_cast<double>(m.raw)));
    }
  }
  double sum = 0;  // summed in order: the result does not depend on the number of threads
  for (double x : d) sum += x;
  out.neighbourhood_error = sum / static_cast<double>(d.size());
}

// Mean over R, G, B of the area-weighted mean of L^2, 0-255 units squared.
double band_energy(const std::vector<const FaceSignal*>& L, const std::vector<double>& area,
                   const std::vector<std::uint8_t>& on) {
  double num = 0, den = 0;
  for (const FaceSignal* s : L)
    for (std::size_t f = 0; f < s->size(); ++f) {
      if (!on.empty() && !on[f]) continue;
      const RGB& v = (*s)[f];
      num += area[f] * (double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2]) / 3.0;
      den += area[f];
    }
  return den > 0 ? 255.0 * 255.0 * num / den : kNaN;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The sample on the grid `synth --plane m` renders from (m = the sample's side), both kept for
// the renders of grid_round_trip.
struct RoundTripGrid {
  FaceHierarchy plane;
  FaceSignal finest;
};

RoundTripGrid round_trip_grid(const Image& sample, int levels) {
  if (sample.empty() || sample.width != sample.height)
    throw InvalidArgument("grid round trip: the sample must be a non-empty square");
  RoundTripGrid g{plane_target(sample.width, levels), {}};
  g.finest = sample_image_onto_level(sample, g.plane.finest());
  return g;
}

GridFloor score_round_trip(const Image& sample, const RoundTripGrid& grid, PlaneRender render, Image* rendered) {
  Image img = plane_image(grid.plane, grid.finest, sample.width, render);
  for (RGB& px : img.pixels)  // as the PNG holds it: 8-bit codes (save_png)
    for (float& v : px) v = to_8bit(v) / 255.f;
  GridFloor g;
  g.element_size_error = element_size_error(sample, img).error;
  const SpectrumReport sp = spectrum_error(sample, img);
  g.spectrum_error = sp.error;
  g.spectrum_high = sp.high;
  g.histogram_w1 = 255.0 * histogram_w1(img.pixels, {}, sample.pixels, {});
  if (rendered) *rendered = img;
  return g;
}

}  // namespace

GridFloor grid_round_trip(const Image& sample, int levels, PlaneRender render, Image* rendered) {
  return score_round_trip(sample, round_trip_grid(sample, levels), render, rendered);
}

EvalReport evaluate(const Exemplar& ex, const ResultTexture& result, const EvalOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.emd_bins < 1 || options.emd_bins > 64)
    throw InvalidArgument("eval: emd bins must be in [1, 64] (got " + std::to_string(options.emd_bins) + ")");
  if (options.max_queries < 0) throw InvalidArgument("eval: the number of neighbourhood queries must be >= 0");
  if (result.signals.empty()) throw InvalidArgument("eval: the result has no colours");
  const int K = ex.num_levels();
  const FaceHierarchy& H = result.hierarchy;
  if (result.multilevel && H.num_levels() != K)
    throw InvalidArgument("eval: the result has " + std::to_string(H.num_levels()) + " levels, the sample analysis " +
                          std::to_string(K) + "; pass the same --levels as synth");
  for (const FaceSignal& s : result.signals)
    if (s.size() != static_cast<std::size_t>(H.finest().num_faces()))
      throw InvalidArgument("eval: a result signal does not match the result's faces");

  EvalReport rep;
  rep.levels = K;
  rep.multilevel = result.multilevel;
  rep.note = result.note;
  rep.result_source = result.source;

  // --- first-order statistics at the finest level
  // Result: every finest face (image results: those on the image), weighted by area. Sample:
  // the reference of synth's stats, Exemplar::face_values (both grids, faces on the image, all
  // of one area).
  const std::vector<std::uint8_t> no_mask;
  auto mask = [&](int k) -> const std::vector<std::uint8_t>& {
    return result.on_image.empty() ? no_mask : result.on_image[static_cast<std::size_t>(k)];
  };
  const int top = H.num_levels() - 1;
  std::vector<RGB> rv;
  std::vector<double> rw;
  for (const FaceSignal& s : result.signals)
    for (std::size_t f = 0; f < s.size(); ++f)
      if (mask(top).empty() || mask(top)[f]) rv.push_back(s[f]), rw.push_back(H.finest().area[f]);
  const std::vector<RGB> sv = ex.face_values(K - 1);
  const std::vector<double> sw;
  rep.result_faces = static_cast<std::int64_t>(rv.size());
  rep.sample_faces = static_cast<std::int64_t>(sv.size());
  rep.histogram_w1_grid = 255.0 * histogram_w1(rv, rw, sv, sw);
  // Against the sample's own pixels (all of one weight): an image result's pixels, a mesh's
  // face colours by area.
  const std::vector<RGB>& sample_px = ex.image().pixels;
  rep.sample_grid_w1 = 255.0 * histogram_w1(sv, sw, sample_px, {});
  if (!result.image.empty()) {
    rep.histogram_w1 = 255.0 * histogram_w1(result.image.pixels, {}, sample_px, {});
    const RoundTripGrid grid = round_trip_grid(ex.image(), K);
    rep.sample_grid_nearest = score_round_trip(ex.image(), grid, PlaneRender::kNearest, nullptr);
    rep.sample_grid_inverse = score_round_trip(ex.image(), grid, PlaneRender::kInverse, nullptr);
    if (result.image.width >= ex.image().width && result.image.height >= ex.image().height) {
      rep.elements = element_size_error(ex.image(), result.image);
      rep.element_size_error = rep.elements.error;
      rep.spectrum = spectrum_error(ex.image(), result.image);
      rep.spectrum_error = rep.spectrum.error;
    } else {
      rep.warnings.push_back("element-size and spectrum errors not measured: the result (" + std::to_string(result.image.width) +
                             " px) is smaller than the sample (" + std::to_string(ex.image().width) + " px)");
    }
    if (options.mesh_direction.enabled())
      throw InvalidArgument("eval --direction x, y, z, FILE or curvature applies to mesh results; for an image give DEG");
    rep.orientation = compare_orientation(result.image, ex.image(), options.direction_deg);
  } else {
    rep.histogram_w1 = 255.0 * histogram_w1(rv, rw, sample_px, {});
    if (options.direction_deg)
      throw InvalidArgument("eval --direction DEG applies to planar results; for a mesh give x, y, z, FILE or curvature");
    if (options.mesh_direction.enabled()) {
      DirectionSpec d = options.mesh_direction;
      d.symmetry = 2;
      const DirectionField field = compute_direction_field(H, d);
      rep.orientation = compare_mesh_orientation(H.finest(), result.signals.front(), field.angle[top], ex.image());
    }
  }
  const ColourHistogram hr = colour_histogram(rv, rw, options.emd_bins), hs = colour_histogram(sv, sw, options.emd_bins);
  rep.emd_bins = options.emd_bins;
  rep.emd_bins_result = static_cast<std::int64_t>(hr.bin.size());
  rep.emd_bins_sample = static_cast<std::int64_t>(hs.bin.size());
  rep.histogram_emd_rgb = histogram_emd_rgb(hr, hs);

  // --- per level: band energies and neighbourhood errors
  std::vector<LaplacianPyramid> pyr;
  std::unique_ptr<PyramidOps> ops;
  if (result.multilevel) {
    ops = std::make_unique<PyramidOps>(H);
    for (const FaceSignal& s : result.signals) pyr.push_back(laplacian_analysis(*ops, s));
  }
  for (int k = result.multilevel ? 0 : K - 1; k < K; ++k) {
    LevelEval le;
    le.level = k;
    const int rk = result.multilevel ? k : 0;  // the result hierarchy's level
    std::vector<const FaceSignal*> G;
    if (result.multilevel) {
      for (const auto& p : pyr) G.push_back(&p.G[k]);
      if (k >= 1) {
        std::vector<const FaceSignal*> Lr, Ls;
        for (const auto& p : pyr) Lr.push_back(&p.L[k]);
        for (int g = 0; g < ex.num_grids(); ++g) Ls.push_back(&ex.pyramid(g).L[k]);
        le.band_energy_result = band_energy(Lr, H.level(k).area, mask(k));
        le.band_energy_sample = band_energy(Ls, ex.grid().level(k).area, faces_on_square(ex.grid().level(k), ex.size_px()));
        le.band_energy_ratio = le.band_energy_sample > 0 ? le.band_energy_result / le.band_energy_sample : kNaN;
      }
    } else {
      for (const FaceSignal& s : result.signals) G.push_back(&s);
    }
    const auto search = make_search(options.search, ex.candidates(k));
    measure_neighbourhoods(H.level(rk), G, mask(rk), ex.candidates(k), *search, options.max_queries, le);
    rep.per_level.push_back(le);
  }
  rep.seconds = seconds_since(t0);
  return rep;
}

void add_synth_stats(EvalReport& rep, const std::string& text) { rep.synth = parse_synth_stats(text); }

namespace {
std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read '" + path + "': missing or unreadable");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

EvalReport run_eval_job(const EvalJob& job) {
  if (job.sample.empty()) throw InvalidArgument("no sample image given: pass --sample IMAGE");
  if (job.result.empty()) throw InvalidArgument("no result given: pass --result FILE (.ply or .png)");
  if (job.levels) check_levels(*job.levels);
  check_limits(job.limits);
  std::optional<SynthStats> stats;
  if (job.stats) {
    try {
      stats = parse_synth_stats(read_text(*job.stats));
    } catch (const FormatError& e) {
      throw FormatError("'" + *job.stats + "': " + e.what());
    }
  }
  int K = job.levels ? *job.levels : stats && stats->levels != 0 ? stats->levels : 4;
  check_levels(K);
  std::vector<std::string> warnings;
  const Image sample = prepare_sample(load_sample(job.sample, job.limits), K, warnings);
  ExemplarOptions eo;
  eo.levels = K;
  eo.neighbourhood_sizes = job.neighbourhood_sizes;
  const Exemplar ex(sample, eo);
  const ResultTexture r = load_result(job.result, K, job.limits);
  EvalReport rep = evaluate(ex, r, job.options);
  rep.warnings.insert(rep.warnings.begin(), warnings.begin(), warnings.end());
  rep.synth = std::move(stats);
  return rep;
}

std::string eval_json(const EvalReport& r) {
  nlohmann::ordered_json j;
  j["levels"] = r.levels;
  j["multilevel"] = r.multilevel;
  if (!r.note.empty()) j["note"] = r.note;
  j["result_source"] = r.result_source;
  j["result_faces"] = r.result_faces;
  j["sample_faces"] = r.sample_faces;
  j["histogram_w1"] = r.histogram_w1;
  j["histogram_w1_grid"] = r.histogram_w1_grid;
  j["sample_grid_w1"] = r.sample_grid_w1;
  j["element_size_error"] = r.element_size_error;
  j["spectrum_error"] = r.spectrum_error;
  if (!std::isnan(r.sample_grid_nearest.spectrum_error)) {
    auto floor = [](const GridFloor& g) {
      return nlohmann::ordered_json{{"element_size_error", g.element_size_error},
                                    {"spectrum_error", g.spectrum_error},
                                    {"spectrum_high", g.spectrum_high},
                                    {"histogram_w1", g.histogram_w1}};
    };
    j["sample_grid"] = {{"nearest", floor(r.sample_grid_nearest)}, {"inverse", floor(r.sample_grid_inverse)}};
  }
  if (r.orientation) {
    const OrientationReport& o = *r.orientation;
    j["orientation"] = {{"angle_deg_result", o.angle_deg_result}, {"angle_deg_sample", o.angle_deg_sample},
                        {"angle_error_deg", o.angle_error_deg},   {"coherence_result", o.coherence_result},
                        {"coherence_sample", o.coherence_sample}, {"coherence_ratio", o.coherence_ratio}};
    if (o.asked_deg) j["orientation"]["asked_deg"] = *o.asked_deg;
  }
  if (!std::isnan(r.element_size_error))
    j["element_sizes"] = {{"threshold", r.elements.threshold},
                          {"sample", {{"bright", r.elements.sample.bright}, {"dark", r.elements.sample.dark}}},
                          {"result", {{"bright", r.elements.result.bright}, {"dark", r.elements.result.dark}}}};
  if (!std::isnan(r.spectrum_error))
    j["spectrum"] = {{"low", r.spectrum.low}, {"high", r.spectrum.high}, {"rings", r.spectrum.sample.size()}};
  j["histogram_emd_rgb"] = r.histogram_emd_rgb;
  j["emd_bins"] = r.emd_bins;
  j["emd_nonempty_bins"] = {{"result", r.emd_bins_result}, {"sample", r.emd_bins_sample}};
  auto arr = nlohmann::ordered_json::array();
  for (const LevelEval& l : r.per_level) {
    nlohmann::ordered_json e;
    e["level"] = l.level;
    if (l.level >= 1 && r.multilevel) {
      e["band_energy_ratio"] = l.band_energy_ratio;
      e["band_energy_result"] = l.band_energy_result;
      e["band_energy_sample"] = l.band_energy_sample;
    }
    e["neighbourhood_error"] = l.neighbourhood_error;
    e["complete"] = l.complete;
    e["measured"] = l.measured;
    arr.push_back(e);
  }
  j["per_level"] = arr;
  auto ber = nlohmann::ordered_json::array(), ne = nlohmann::ordered_json::array();
  for (const LevelEval& l : r.per_level) {
    if (l.level >= 1 && r.multilevel) ber.push_back(l.band_energy_ratio);
    ne.push_back(l.neighbourhood_error);
  }
  j["band_energy_ratio"] = ber;  // k = 1..K-1
  j["neighbourhood_error"] = ne;  // per measured level, coarsest first
  if (r.synth) {
    j["method"] = r.synth->method;
    j["synth_seconds"] = r.synth->seconds.total;
    j["synth_histogram_w1"] = r.synth->histogram_w1;
    auto ru = nlohmann::ordered_json::array();
    for (const LevelReuse& u : r.synth->reuse) ru.push_back({{"level", u.level}, {"max", u.max}, {"mean", u.mean}, {"never_used", u.never_used}});
    j["reuse"] = ru;
  }
  j["warnings"] = r.warnings;
  j["seconds"] = r.seconds;
  return j.dump(2) + "\n";
}

std::string eval_text(const EvalReport& r) {
  std::string s;
  char buf[256];
  auto add = [&](const char* fmt, auto... a) {
    std::snprintf(buf, sizeof buf, fmt, a...);
    s += buf;
  };
  add("histogram W1 (0-255)        %8.3f   (against the sample's pixels; %.3f grid to grid; the grid round trip alone %.3f)\n",
      r.histogram_w1, r.histogram_w1_grid, r.sample_grid_w1);
  if (r.orientation)
    add("orientation                 %8.2f   (degrees off; stripes at %.1f / %.1f result / sample; coherence %.2f / %.2f, ratio %.2f)\n",
        r.orientation->angle_error_deg, r.orientation->angle_deg_result, r.orientation->angle_deg_sample,
        r.orientation->coherence_result, r.orientation->coherence_sample, r.orientation->coherence_ratio);
  if (!std::isnan(r.element_size_error))
    add("element-size error          %8.3f   (log2 sizes, bright %.2f / %.2f, dark %.2f / %.2f result / sample)\n",
        r.element_size_error, r.elements.result.bright, r.elements.sample.bright, r.elements.result.dark,
        r.elements.sample.dark);
  if (!std::isnan(r.spectrum_error))
    add("spectrum error              %8.3f   (mean |log2| power ratio over %zu rings; low %+.2f, high %+.2f result - sample)\n",
        r.spectrum_error, r.spectrum.sample.size(), r.spectrum.low, r.spectrum.high);
  if (!std::isnan(r.sample_grid_nearest.spectrum_error))
    add("grid round trip alone       element %.3f / %.3f, spectrum %.3f / %.3f, W1 %.3f / %.3f   (--render nearest / inverse)\n",
        r.sample_grid_nearest.element_size_error, r.sample_grid_inverse.element_size_error,
        r.sample_grid_nearest.spectrum_error, r.sample_grid_inverse.spectrum_error, r.sample_grid_nearest.histogram_w1,
        r.sample_grid_inverse.histogram_w1);
  add("histogram EMD RGB (0-255)   %8.3f   (%d^3 bins; %lld result, %lld sample non-empty)\n", r.histogram_emd_rgb,
      r.emd_bins, static_cast<long long>(r.emd_bins_result), static_cast<long long>(r.emd_bins_sample));
  if (!r.note.empty()) add("%s\n", r.note.c_str());
  add("level  band energy ratio  neighbourhood error  measured/complete\n");
  for (const LevelEval& l : r.per_level) {
    if (l.level >= 1 && r.multilevel)
      add("%5d  %17.3f  %19.2f  %lld/%lld\n", l.level, l.band_energy_ratio, l.neighbourhood_error,
          static_cast<long long>(l.measured), static_cast<long long>(l.complete));
    else
      add("%5d  %17s  %19.2f  %lld/%lld\n", l.level, "-", l.neighbourhood_error, static_cast<long long>(l.measured),
          static_cast<long long>(l.complete));
  }
  if (r.synth) {
    add("synth: method %s, %.1f s\n", r.synth->method.c_str(), r.synth->seconds.total);
    add("level  reuse max  reuse mean  never used\n");
    for (const LevelReuse& u : r.synth->reuse) add("%5d  %9.0f  %10.3f  %10.3f\n", u.level, u.max, u.mean, u.never_used);
  }
  for (const std::string& w : r.warnings) add("warning: %s\n", w.c_str());
  return s;
}

}  // namespace surftex
