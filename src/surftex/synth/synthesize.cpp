#include "surftex/synth/synthesize.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "surftex/core/error.h"
#include "surftex/core/rng.h"
#include "surftex/core/limits.h"
#include "surftex/synth/coherence.h"
#include "surftex/synth/matching_pass.h"
#include "surftex/synth/optimise.h"

namespace surftex {

namespace {
const std::vector<std::pair<Method, std::string>>& method_table() {
  static const std::vector<std::pair<Method, std::string>> t = {
      {Method::kPaper, "paper"},           {Method::kGreedy, "greedy"},       {Method::kNoReplacement, "no-replacement"},
      {Method::kRandomInit, "random-init"}, {Method::kWeiLevoy, "wei-levoy"}, {Method::kTriplanar, "triplanar"},
      {Method::kAppearance, "appearance"}};
  return t;
}
}  // namespace

const std::vector<std::string>& method_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [m, s] : method_table()) n.push_back(s);
    return n;
  }();
  return names;
}

Method parse_method(const std::string& name) {
  for (const auto& [m, s] : method_table())
    if (s == name) return m;
  std::string all;
  for (const auto& s : method_names()) all += (all.empty() ? "" : ", ") + s;
  throw InvalidArgument("unknown method '" + name + "': use one of " + all);
}

std::string to_string(Method m) {
  for (const auto& [mm, s] : method_table())
    if (mm == m) return s;
  return "?";
}

namespace {

// Values of `N`'s faces around f, in the three rotations (sector shifts), written into the
// query at offset `at`. `coarse`: read the parents of the faces from a level-(k-1) signal.
// Rotation 0 is the neighbourhood in its own order; rotation r puts query sector (s + r) % 3
// where candidate sector s is, a copy of rotation 0's sectors.
void put_neighbourhood(const Neighbourhoods& N, const FaceSignal& G, Index f, bool coarse, int at, Query& q) {
  const int n = N.size, p = n / 3, dim = q.dim;
  const Index* nb = N.of(f);
  auto value_of = [&](Index face) -> const RGB& { return G[coarse ? parent_of(face) : face]; };
  for (int t = 0; t < n; ++t)  // (the faces lie anywhere in the signal: ask for all at once)
    if (nb[t] != kNone) __builtin_prefetch(&value_of(nb[t]));
  float* v0 = q.rotated.data() + at;
  float* w0 = q.weight.data() + at;
  for (int t = 0; t < n; ++t) {
    const Index face = nb[t];
    if (face == kNone) {
      q.has_wildcards = true;
      for (int c = 0; c < 3; ++c) v0[3 * t + c] = 0.f, w0[3 * t + c] = 0.f;
      continue;
    }
    const RGB& x = value_of(face);
    for (int c = 0; c < 3; ++c) v0[3 * t + c] = x[c], w0[3 * t + c] = 1.f;
  }
  for (int r = 1; r < 3; ++r)
    for (int s = 0; s < 3; ++s) {
      const std::size_t from = static_cast<std::size_t>(3 * ((s + r) % 3) * p);
      const std::size_t to = static_cast<std::size_t>(r * dim + at + 3 * s * p);
      std::copy_n(v0 + from, 3 * p, q.rotated.data() + to);
      std::copy_n(w0 + from, 3 * p, q.weight.data() + to);
    }
}

void start_query(Query& q, int dim) {
  q.dim = dim;
  q.rotated.resize(3 * dim);
  q.weight.resize(3 * dim);
  q.has_wildcards = false;
}

// The single-level query of the paper: the ordered neighbourhood at level k.
void build_query(const Neighbourhoods& N, const FaceSignal& G, Index f, Query& q) {
  start_query(q, 3 * N.size);
  put_neighbourhood(N, G, f, false, 0, q);
}

// Wei & Levoy's two-level query: the level-k neighbourhood, then the parent of f and the
// parents of f's one-distant neighbours (level k-1), all in f's own frame so that a rotation
// is still a sector shift.
void build_two_level_query(const Neighbourhoods& N, const Neighbourhoods& N12, const FaceSignal& G,
                           const FaceSignal& Gc, Index f, Query& q) {
  const int a = 3 * N.size;
  start_query(q, a + 3 + 3 * N12.size);
  put_neighbourhood(N, G, f, false, 0, q);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      q.rotated[r * q.dim + a + c] = Gc[parent_of(f)][c];
      q.weight[r * q.dim + a + c] = 1.f;
    }
  put_neighbourhood(N12, Gc, f, true, a + 3, q);
}

// Candidates for the two-level query, built from the exemplar's level k and k-1 (k >= 1).
CandidateSet two_level_candidates(const Exemplar& ex, int k, const Neighbourhoods& N12) {
  const CandidateSet& C = ex.candidates(k);
  CandidateSet T;
  T.neighbourhood = C.neighbourhood;
  const int a = C.dim;
  T.dim = a + 3 + 3 * N12.size;
  for (std::size_t c = 0; c < C.size(); ++c)
    if (N12.complete(C.refs[c].face)) T.refs.push_back(C.refs[c]);
  T.features.resize(T.refs.size() * T.dim);
  std::size_t src = 0;
  for (std::size_t c = 0; c < T.refs.size(); ++c) {
    while (C.refs[src].grid != T.refs[c].grid || C.refs[src].face != T.refs[c].face) ++src;
    float* out = T.features.data() + c * T.dim;
    std::copy(C.feature(src), C.feature(src) + a, out);
    const FaceSignal& Gc = ex.pyramid(T.refs[c].grid).G[k - 1];
    const Index f = T.refs[c].face;
    for (int ch = 0; ch < 3; ++ch) out[a + ch] = Gc[parent_of(f)][ch];
    const Index* nb = N12.of(f);
    for (int t = 0; t < N12.size; ++t)
      for (int ch = 0; ch < 3; ++ch) out[a + 3 + 3 * t + ch] = Gc[parent_of(nb[t])][ch];
  }
  return T;
}

// The child correspondence of a match: analysis face `a` matched to synthesis face `s` at
// rotation r gives each child of s the child of a it takes after: synthesis corner (i + r) % 3
// takes analysis corner i, the centre the centre. f(analysis child, synthesis child).
template <class F>
void for_child_pairs(Index a, Index s, int r, F&& f) {
  f(child_centre(a), child_centre(s));
  for (int i = 0; i < 3; ++i) f(child_corner(a, i), child_corner(s, (i + r) % 3));
}

// Copies the four Laplacian children of analysis face `a` to those of synthesis face `s`,
// turned by the matched rotation, and records the analysis children as their sources.
void copy_children(const FaceSignal& from, std::int32_t grid, Index a, FaceSignal& to, std::vector<Source>& src,
                   Index s, int r) {
  for_child_pairs(a, s, r, [&](Index ac, Index sc) {
    to[sc] = from[ac];
    src[sc] = {grid, ac};
  });
}

std::vector<double> method_penalty(const SynthesisOptions& opt) {
  switch (opt.method) {
    case Method::kGreedy:
    case Method::kWeiLevoy: return penalty_table(1.0, 1);
    case Method::kNoReplacement: return {1.0, std::numeric_limits<double>::infinity()};
    default: return penalty_table(opt.penalty_base);
  }
}

bool uses_laplacian(Method m) {
  return m == Method::kPaper || m == Method::kGreedy || m == Method::kNoReplacement || m == Method::kAppearance;
}

// Random analysis values of level k: any face of either grid (recorded as the faces' sources).
void random_init(const Exemplar& ex, int k, Rng& rng, FaceSignal& G, std::vector<Source>& src, Index nf) {
  const Index na = ex.grid().level(k).num_faces();
  G.resize(nf);
  src.resize(nf);
  for (Index f = 0; f < nf; ++f) {
    const auto g = static_cast<std::int32_t>(rng.below(ex.num_grids()));
    const auto a = static_cast<Index>(rng.below(na));
    G[f] = ex.pyramid(g).G[k][a];
    src[f] = {g, a};
  }
}

// Triplanar mapping: the sample tiled on the three axis planes, blended by |n|^sharpness.
SynthesisResult triplanar(const Exemplar& ex, const FaceHierarchy& target, const PyramidOps& ops,
                          const SynthesisOptions& opt) {
  const int K = target.num_levels();
  const HierarchyLevel& L = target.finest();
  const Image& img = ex.image();
  const int m = img.width;
  // One sample texel row = one finest-face row: side a of the mean face, row height a sqrt(3)/2.
  double area = 0;
  for (double x : L.area) area += x;
  const double side = std::sqrt(4.0 * area / L.num_faces() / std::sqrt(3.0));
  const double texel = side * std::sqrt(3.0) / 2.0;
  auto wrap = [m](double u) {
    double x = std::fmod(u, static_cast<double>(m));
    return x < 0 ? x + m : x;
  };
  auto tile = [&](double u, double v) {
    // Bilinear with wrap-around (tiling).
    const double x = wrap(u) - 0.5, y = wrap(v) - 0.5;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    RGB out{0, 0, 0};
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const int xi = ((x0 + dx) % m + m) % m, yi = ((y0 + dy) % m + m) % m;
        const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
        const RGB& p = img.pixels[static_cast<std::size_t>(yi) * m + xi];
        for (int c = 0; c < 3; ++c) out[c] += static_cast<float>(w * p[c]);
      }
    return out;
  };
  FaceSignal fine(L.num_faces());
  for (Index f = 0; f < L.num_faces(); ++f) {
    const Vec3 n = face_normal(L.mesh, f);
    const Vec3 c = L.centroid[f] / texel;
    double w[3] = {std::pow(std::abs(n.x), opt.triplanar_sharpness), std::pow(std::abs(n.y), opt.triplanar_sharpness),
                   std::pow(std::abs(n.z), opt.triplanar_sharpness)};
    const double ws = w[0] + w[1] + w[2];
    if (!(ws > 0)) w[2] = 1;
    const RGB px = tile(c.y, -c.z), py = tile(c.x, -c.z), pz = tile(c.x, -c.y);
    for (int ch = 0; ch < 3; ++ch)
      fine[f][ch] = static_cast<float>((w[0] * px[ch] + w[1] * py[ch] + w[2] * pz[ch]) / (ws > 0 ? ws : 1));
  }
  SynthesisResult R;
  R.G.resize(K);
  R.levels.resize(K);
  R.G[K - 1] = std::move(fine);
  for (int k = K - 1; k >= 1; --k) R.G[k - 1] = ops.reduce(k, R.G[k]);
  if (opt.progress)
    for (int k = 0; k < K; ++k) opt.progress({k, K, target.level(k).num_faces(), target.level(k).num_faces(), 0, 1});
  return R;
}

}  // namespace

PreparedSearches prepare_searches(const Exemplar& ex, SearchKind kind, bool oriented, const AppearanceOptions* appearance) {
  PreparedSearches p;
  p.exemplar = &ex;
  p.kind = kind;
  for (int k = 0; k < ex.num_levels(); ++k) {
    if (oriented) {
      p.oriented.push_back(std::make_unique<OrientedCandidates>(ex, k, kind));
    } else if (appearance) {
      p.appearance.push_back(std::make_unique<AppearanceSpace>(ex, k, *appearance));
      p.level.push_back(make_search(kind, p.appearance.back()->candidates()));
    } else {
      p.level.push_back(make_search(kind, ex.candidates(k)));
    }
  }
  return p;
}

std::vector<double> direction_grid_angles(const DirectionSpec& spec) {
  // Every analysis face of a grid turned by psi offers the orientations psi + 60 i (the
  // lattice's up and down triangles and the three rotations), so grids 0, 15, 30, 45 offer
  // every 15 degrees. A plane's one angle: the one grid that offers it exactly. Decision: more
  // grids offering the same angle (psi + 60 i, psi + 180) were measured to raise W1 (wood
  // grain, 64 px plane, bilinear grids: 2.7 with one grid, 4.0 with two, 5.4 with four;
  // docs/direction.md): the turned grids' candidates crowd the sample's centre, where all
  // their valid regions overlap, and the counts then favour it.
  if (spec.kind == DirectionKind::kAngle) return {std::fmod(spec.angle_deg, 360.0)};
  return {0.0, 15.0, 30.0, 45.0};
}

MethodDefaults method_defaults(Method m, int levels, int base_rows) {
  MethodDefaults d;
  const bool structure = m == Method::kAppearance;
  const bool three_rings = structure && base_rows >= kMinRowsForThreeRings;
  for (int k = 0; k < levels; ++k) {
    d.passes.push_back(structure && k < 2 ? 2 : 1);
    d.neighbourhood.push_back(three_rings && k < 2 ? 72 : (k == 0 ? 12 : 36));
  }
  if (structure) d.coherence = 0.25, d.coherence_slope = 0;
  return d;
}

SynthesisOptions with_method_defaults(SynthesisOptions o, int levels) {
  const MethodDefaults d = method_defaults(o.method, levels, kMinRowsForThreeRings);
  // (one value where every level has the same: the stats file keeps the paper's "passes": 1)
  if (o.passes.empty())
    o.passes = std::all_of(d.passes.begin(), d.passes.end(), [&](int p) { return p == d.passes[0]; })
                   ? std::vector<int>{d.passes[0]}
                   : d.passes;
  if (!o.coherence) o.coherence = d.coherence;
  if (!o.coherence_slope) o.coherence_slope = d.coherence_slope;
  return o;
}

void check_oriented_options(const SynthesisOptions& o) {
  const Method m = o.method;
  if (m == Method::kTriplanar || m == Method::kWeiLevoy || m == Method::kNoReplacement || m == Method::kAppearance)
    throw InvalidArgument("--direction works with the methods paper, greedy and random-init (not " + to_string(m) +
                          "): add --method paper");
  // (the oriented candidates hold no features of their own: a match's proposals are in its
  // subset's shifted frame, which optimise.h does not map back)
  if (std::any_of(o.optimise.begin(), o.optimise.end(), [](int n) { return n > 0; }))
    throw InvalidArgument("--optimise does not work with --direction yet: leave one of them out");
}

int level_value(const std::vector<int>& values, int k, int fallback) {
  if (values.empty()) return fallback;
  return values[values.size() == 1 ? 0 : static_cast<std::size_t>(k)];
}

void check_level_values(const std::vector<int>& values, int levels, int lo, int hi, const std::string& flag,
                        bool may_be_empty) {
  if (!(values.size() == 1 || values.size() == static_cast<std::size_t>(levels) || (values.empty() && may_be_empty)))
    throw InvalidArgument(flag + ": give one per level (" + std::to_string(levels) + ") or one for all");
  for (int v : values)
    if (v < lo || v > hi)
      throw InvalidArgument(flag + " must be between " + std::to_string(lo) + " and " + std::to_string(hi) +
                            (lo == 0 ? " (0: off)" : ""));
}

SynthesisResult synthesize(const Exemplar& ex, const FaceHierarchy& target, const PyramidOps& ops,
                           const SynthesisOptions& options, const PreparedSearches* prepared) {
  const int K = target.num_levels();
  const SynthesisOptions opt = with_method_defaults(options, K);
  if (ex.num_levels() != K)
    throw InvalidArgument("the sample has " + std::to_string(ex.num_levels()) + " levels and the surface " +
                          std::to_string(K) + ": they must agree");
  const bool oriented = opt.direction.enabled();
  const bool appearance = opt.method == Method::kAppearance;
  if (prepared && (prepared->exemplar != &ex || prepared->kind != opt.search ||
                   (oriented ? prepared->oriented.size() : prepared->level.size()) != static_cast<std::size_t>(K) ||
                   prepared->appearance.size() != (appearance ? static_cast<std::size_t>(K) : 0u) ||
                   (appearance && !(prepared->appearance[0]->options() == opt.appearance))))
    throw InvalidArgument("the prepared searches belong to another sample, search kind or method");
  check_level_values(opt.passes, K, 1, kMaxPasses, "--passes", false);
  check_level_values(opt.optimise, K, 0, kMaxOptimise, "--optimise", true);
  if (opt.coherent_from_level < 0) throw InvalidArgument("coherent_from_level must not be negative");
  if (!(*opt.coherence >= 0 && *opt.coherence <= kMaxCoherence))
    throw InvalidArgument("--coherence must be in [0, " + std::to_string(static_cast<int>(kMaxCoherence)) + "] (0: off)");
  if (!(*opt.coherence_slope >= -2 && *opt.coherence_slope <= 2))
    throw InvalidArgument("--coherence-slope must be in [-2, 2] (1: halved per coarser level; 0: the same at every level)");
  if (!(opt.penalty_base >= 1.0) || !std::isfinite(opt.penalty_base))
    throw InvalidArgument("penalty base must be a finite number >= 1 (1 turns the penalty off)");
  DirectionField field;
  if (oriented) {
    check_oriented_options(opt);
    if (!(opt.orientation_slack_deg >= 0)) throw InvalidArgument("the orientation slack must be >= 0 degrees");
    field = compute_direction_field(target, opt.direction);
  }
  if (opt.method == Method::kTriplanar) return triplanar(ex, target, ops, opt);

  Rng rng(opt.seed);
  SynthesisResult R;
  R.G.resize(K);
  R.levels.resize(K);
  std::vector<FaceSignal> L(K);  // L_S[k], filled by the copies made at level k-1
  // Sources of the faces' values at the current and the next level (coherence.h).
  std::vector<Source> src, next_src;
  const std::vector<double> table = method_penalty(opt);
  const bool laplacian = uses_laplacian(opt.method);

  for (int k = 0; k < K; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const HierarchyLevel& level = target.level(k);
    const Index nf = level.num_faces();
    FaceSignal& G = R.G[k];
    if (k > 0 && laplacian) {
      // G_S[k] = L_S[k] + project(G_S[k-1])   (Eq. 9)
      G = ops.project(k, R.G[k - 1]);
      for (Index f = 0; f < nf; ++f)
        for (int c = 0; c < 3; ++c) G[f][c] += L[k][f][c];
      FaceSignal().swap(L[k]);
      src.swap(next_src);
    } else {
      // Level 0 of every method, and every level of the random-initialised ones (section 5).
      random_init(ex, k, rng, G, src, nf);
    }
    const bool copy_l = laplacian && k + 1 < K;
    const int passes_k = level_value(opt.passes, k, 1);
    const int passes_here = (opt.method == Method::kWeiLevoy && k > 0) ? 2 : passes_k;
    if (opt.progress) opt.progress({k, K, 0, static_cast<std::int64_t>(nf) * passes_here, 0, passes_here});
    if (copy_l) {
      L[k + 1].assign(target.level(k + 1).num_faces(), RGB{0.f, 0.f, 0.f});
      next_src.assign(target.level(k + 1).num_faces(), Source{});
    }

    const Neighbourhoods N = build_neighbourhoods(level.conn, nf, ex.neighbourhood_sizes()[k]);
    // Method::kAppearance: the level's appearance space, whose candidates replace the level's.
    std::unique_ptr<AppearanceSpace> own_app;
    const AppearanceSpace* app = nullptr;
    if (appearance)
      app = prepared ? prepared->appearance[k].get() : (own_app = std::make_unique<AppearanceSpace>(ex, k, opt.appearance)).get();
    const CandidateSet& level_cands = app ? app->candidates() : ex.candidates(k);
    LevelRecord& rec = R.levels[k];
    if (opt.keep_choices) rec.choice.assign(nf, -1);

    // The passes of this level: (candidates, query builder, copies Laplacian children?).
    struct PassSpec {
      const CandidateSet* cands;
      bool two_level;
    };
    std::vector<PassSpec> passes;
    // Oriented synthesis (oriented_search.h): the level's candidates split by orientation, and
    // per face the pairs that agree with the field.
    std::unique_ptr<OrientedCandidates> own_oriented;
    const OrientedCandidates* oc = nullptr;
    std::unique_ptr<OrientedSearch> osearch;
    if (oriented) {
      oc = prepared ? prepared->oriented[k].get()
                    : (own_oriented = std::make_unique<OrientedCandidates>(ex, k, opt.search)).get();
      osearch = std::make_unique<OrientedSearch>(*oc, level, field.angle[k], opt.direction.symmetry,
                                                 opt.orientation_slack_deg);
      rec.orientation_error_deg = osearch->mean_error_deg();
      rec.orientation_pairs = osearch->mean_pairs();
    }
    CandidateSet two;
    Neighbourhoods N12;
    if (opt.method == Method::kWeiLevoy && k > 0) {
      N12 = build_neighbourhoods(level.conn, nf, 12);
      const HierarchyLevel& al = ex.grid().level(k);
      two = two_level_candidates(ex, k, build_neighbourhoods(al.conn, al.num_faces(), 12));
      passes = {{&two, true}, {&ex.candidates(k), false}};
    } else {
      for (int p = 0; p < passes_k; ++p) passes.push_back({osearch ? &osearch->candidates() : &level_cands, false});
    }
    const int np = static_cast<int>(passes.size());
    // The search structure of the level's own candidates: the prepared one if given, else one
    // built at the first pass that needs it and kept for the level's further passes (a pass
    // leaves no state in it: run_matching_pass ends its count tracking).
    std::unique_ptr<NeighbourSearch> level_search;
    for (int pi = 0; pi < np; ++pi) {
      const CandidateSet& C = *passes[pi].cands;
      std::unique_ptr<NeighbourSearch> pass_search;  // other candidates (Wei & Levoy's two-level)
      NeighbourSearch* search = nullptr;
      if (osearch) {
        search = osearch.get();
      } else if (&C != &level_cands) {
        pass_search = make_search(opt.search, C);
        search = pass_search.get();
      } else if (prepared) {
        search = prepared->level[k].get();
      } else {
        if (!level_search) level_search = make_search(opt.search, C);
        search = level_search.get();
      }
      UsageCounter usage(C.size(), table);
      // The approximate search chooses among the coherent candidates (coherence.h) from level
      // coherent_from_level on; below it (level 0 always: a few thousand faces, which set the
      // large structure) it searches all candidates with its (1 + e) bound.
      // With a coherence bias (options.coherence > 0), from level 1 on, every face prefers the
      // best of its coherent candidates unless the best overall is closer by more than
      // (1 + 2^(slope (k - (K-1))) kappa)^2 in squared distance (slope 1, the default:
      // Hertzmann et al. 2001, section 3.2, the bias shrinks towards coarse levels), so that
      // coherent pieces of the sample are copied whole (Ashikhmin 2001).
      const bool biased = *opt.coherence > 0 && k >= 1 && !passes[pi].two_level && !oriented;
      std::unique_ptr<CoherenceTable> coherence;
      if ((opt.search == SearchKind::kApprox && k >= std::max(1, opt.coherent_from_level) && !passes[pi].two_level &&
           !oriented) ||
          biased)
        coherence = std::make_unique<CoherenceTable>(ex, k);
      MatchingPass mp;
      mp.reads = &N;
      if (biased) {
        const double kappa = *opt.coherence, e = *opt.coherence_slope * (k - (K - 1));  // integer slopes: exact powers of two
        const double b = 1.0 + (e == std::round(e) ? std::ldexp(kappa, static_cast<int>(e)) : kappa * std::exp2(e));
        mp.coherence_factor = b * b;
      }
      if (passes[pi].two_level)
        mp.build_query = [&](Index f, Query& q) { build_two_level_query(N, N12, G, R.G[k - 1], f, q); };
      else if (app)
        mp.build_query = [&](Index f, Query& q) { app->build_query(N, G, src, f, q); };
      else
        mp.build_query = [&](Index f, Query& q) {
          build_query(N, G, f, q);
          q.face = f;
        };
      if (coherence)
        mp.candidates_of = [&](Index f, std::vector<std::int64_t>& among) { coherence->candidates(N, src, f, among); };
      mp.commit = [&](Index f, const Match& m) {
        const CandidateRef& a = C.refs[m.candidate];
        G[f] = ex.value(k, a);
        if (!passes[pi].two_level) src[f] = {a.grid, a.face};
        if (copy_l) copy_children(ex.pyramid(a.grid).L[k + 1], a.grid, a.face, L[k + 1], next_src, f, m.rotation);
        if (opt.keep_choices) rec.choice[f] = m.candidate;
      };
      mp.progress_every = opt.progress_every;
      if (opt.progress)
        mp.progress = [&, pi](std::int64_t done) {
          opt.progress({k, K, done + static_cast<std::int64_t>(pi) * nf, static_cast<std::int64_t>(nf) * np, pi, np});
        };
      PassStats ps;
      run_matching_pass(mp, rng.permutation(nf), *search, usage, &ps);
      rec.searches += ps.faces + ps.researched;
      if (opt.keep_choices) {
        rec.counts = usage.counts();
        rec.candidates = C.size();
      }
      const int optimise_here = level_value(opt.optimise, k, 0);
      if (optimise_here > 0 && pi + 1 == np) {
        // Texture optimisation after the level's last pass (optimise.h, Kwatra et al. 2005).
        LevelOptimisation lo;
        lo.iterations = optimise_here;
        lo.N = &N;
        lo.C = &C;
        lo.value = [&](std::int64_t c) -> const RGB& { return ex.value(k, C.refs[static_cast<std::size_t>(c)]); };
        lo.pass = &mp;
        lo.penalty = &table;
        lo.finish_with_copies = k + 1 == K;  // the texture itself: sample values
        OptimisationStats os;
        optimise_level(lo, *search, G, rng, &os);
        rec.searches += os.searches;
        if (opt.keep_choices) rec.counts = os.counts;
      }
    }
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (opt.progress)
      opt.progress({k, K, static_cast<std::int64_t>(nf) * np, static_cast<std::int64_t>(nf) * np, np - 1, np});
  }
  return R;
}

}  // namespace surftex
