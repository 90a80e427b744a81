// `make bench`: the paper's synthesis with the reference search (brute), the exact
// accelerated one (exact) and the approximate one (approx), fixed seed, on planar targets:
// about 50k finest faces from samples of 64, 128 and 256 px (cost against candidates), and
// 50k, 200k and 1M faces from the 128 px sample (cost against faces). One benchmark per
// (sample, target, search); scripts/bench.sh runs each in its own process (so that the peak
// resident memory is that run's), gathers the summaries into one JSON file and compares it
// with bench/baseline.json.
//
// Plus end to end (e2e/...): `surftex synth` on the bunny at 1M finest faces from the 128 px
// walnut sample, exact and approx (stage seconds, peak memory, hash of the PLY written).
//
// Counters: seconds per level (s_level0 ..), total synthesis seconds (s_total) and CPU
// seconds of all threads (cpu_total: steadier than wall time on a shared machine), finest-level
// queries per second (qps_finest = finest faces / finest-level seconds, the index build of
// that level included), index build of the finest level alone (s_index), peak RSS (MiB),
// histogram W1 and mean neighbourhood distance of the output (0-255 units; see
// docs/search.md), and an FNV-1a hash of the output's bytes (label) to compare brute and exact.
//
// Extra flags (before Google Benchmark's own):
//   --summary=FILE    append one JSON object per benchmark run to FILE
//   --compare BASE NEW  print a table of NEW against BASE (JSON arrays of such objects)
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <omp.h>
#include <sstream>
#include <string>
#include <vector>

#include "surftex/core/hash.h"
#include "surftex/eval/metrics.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/image.h"
#include "surftex/synth/search_exact.h"
#include "surftex/synth/synthesize.h"
#include "surftex/synth/targets.h"
#include "surftex/pipeline/job.h"

using namespace surftex;
using nlohmann::json;

namespace {

std::string g_summary;  // --summary file

struct Config {
  std::string texture;  // file in textures/
  int px = 0;           // its size (the sample as it is)
  int plane = 0;        // plane_target size n
  std::string label;    // "50k", "200k", "1M"
  SearchKind kind = SearchKind::kExact;
  std::string name;     // the benchmark's
};

const int kLevels = 4;

std::string data_dir() {
  if (const char* d = std::getenv("SURFTEX_DATA")) return d;
  return SURFTEX_REPO_DATA;
}

// User + system CPU seconds of the whole process so far (all threads).
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // Linux: kilobytes
}


// What names a run in the --summary file.
json run_identity(const std::string& name, const std::string& texture, int px, const std::string& target, SearchKind kind,
                  const std::string& hash) {
  return {{"name", name}, {"texture", texture}, {"sample_px", px}, {"target", target}, {"search", to_string(kind)},
          {"output_hash", hash}};
}

// Appends one run to the --summary file: its identity, the named counters and `extra`.
void append_summary(benchmark::State& state, json j, std::initializer_list<const char*> counters, const json& extra) {
  for (const char* c : counters) j[c] = static_cast<double>(state.counters[c]);
  if (extra.is_object())
    for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  std::ofstream(g_summary, std::ios::app) << j.dump() << "\n";
}

// Query of face f from the final signal (as synthesize.cpp builds it); false if a position
// is missing.
bool complete_query(const Neighbourhoods& N, const FaceSignal& G, Index f, Query& q) {
  const int n = N.size, p = n / 3, dim = 3 * n;
  q.dim = dim;
  q.rotated.assign(3 * dim, 0.f);
  q.weight.assign(3 * dim, 1.f);
  q.has_wildcards = false;
  const Index* nb = N.of(f);
  for (int t = 0; t < n; ++t)
    if (nb[t] == kNone) return false;
  for (int r = 0; r < 3; ++r)
    for (int s = 0; s < 3; ++s)
      for (int i = 0; i < p; ++i) {
        const Index face = nb[((s + r) % 3) * p + i];
        for (int c = 0; c < 3; ++c) q.rotated[r * dim + 3 * (s * p + i) + c] = G[face][c];
      }
  return true;
}

// Mean Euclidean distance (0-255 units) from the output's finest neighbourhoods (complete
// ones, at most `max` evenly strided) to their nearest candidate, no penalty.
double neighbourhood_distance(const Exemplar& ex, const FaceHierarchy& target, const FaceSignal& G,
                              const ExactSearch& search, std::int64_t max) {
  const int k = target.num_levels() - 1;
  const HierarchyLevel& L = target.level(k);
  const Neighbourhoods N = build_neighbourhoods(L.conn, L.num_faces(), ex.neighbourhood_sizes()[k]);
  const std::int64_t nf = L.num_faces();
  const std::int64_t step = std::max<std::int64_t>(1, nf / max);
  double sum = 0;
  std::int64_t n = 0;
  #pragma omp parallel reduction(+ : sum, n)
  {
    Query q;
    #pragma omp for schedule(dynamic, 64)
    for (std::int64_t f = 0; f < nf; f += step)
      if (complete_query(N, G, static_cast<Index>(f), q)) {
        sum += std::sqrt(static_cast<double>(search.find(q, Penalty{}).raw)) * 255.0;
        ++n;
      }
  }
  return n ? sum / static_cast<double>(n) : 0.0;
}

void run_synthesis(benchmark::State& state, const Config& cfg) {
  for (auto _ : state) {
    int K = kLevels;
    std::vector<std::string> warnings;
    const Image sample = prepare_sample(load_image(data_dir() + "/textures/" + cfg.texture), K, warnings);
    ExemplarOptions eo;
    eo.levels = K;
    const auto t0 = std::chrono::steady_clock::now();
    const Exemplar ex(sample, eo);
    const double s_exemplar = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const FaceHierarchy target = plane_target(cfg.plane, K);
    const PyramidOps ops(target);
    // The kernels built before the clock starts, as in every baseline row: synthesis seconds
    // are the searches and the pyramid steps. (Without them `project` searches each row as it
    // goes, which costs a little more; the e2e rows time the job as `surftex synth` runs it.)
    for (int k = 1; k < K; ++k) ops.kernel(k);
    SynthesisOptions so;
    so.search = cfg.kind;
    so.seed = 1;
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = cpu_seconds();
    const SynthesisResult R = synthesize(ex, target, ops, so);
    const double s_total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    const double cpu_total = cpu_seconds() - c1;
    const double rss = peak_rss_mib();  // before the measurements below add their index

    const auto t2 = std::chrono::steady_clock::now();
    const ExactSearch index(ex.candidates(K - 1));
    const double s_index = std::chrono::duration<double>(std::chrono::steady_clock::now() - t2).count();
    state.counters["s_exemplar"] = s_exemplar;
    state.counters["s_total"] = s_total;
    state.counters["cpu_total"] = cpu_total;
    for (int k = 0; k < K; ++k) state.counters["s_level" + std::to_string(k)] = R.levels[k].seconds;
    state.counters["faces"] = static_cast<double>(target.finest().num_faces());
    state.counters["candidates"] = static_cast<double>(ex.candidates(K - 1).size());
    state.counters["qps_finest"] = target.finest().num_faces() / R.levels[K - 1].seconds;
    state.counters["s_index"] = s_index;
    state.counters["peak_rss_mib"] = rss;
    state.counters["threads"] = omp_get_max_threads();
    const std::vector<RGB> vals = ex.face_values(K - 1);
    state.counters["w1"] = 255.0 * histogram_w1(R.G.back(), target.finest().area, vals, {});
    state.counters["nbhd_dist"] = neighbourhood_distance(ex, target, R.G.back(), index, 20000);
    const std::string hex = hash_hex(R.G.back().data(), R.G.back().size() * sizeof(RGB));
    state.SetLabel(hex);
    state.SetIterationTime(s_total);
    if (!g_summary.empty()) {
      json levels = json::array();
      for (int k = 0; k < K; ++k) levels.push_back(R.levels[k].seconds);
      append_summary(state, run_identity(cfg.name, cfg.texture, cfg.px, cfg.label, cfg.kind, hex),
                     {"s_exemplar", "s_total", "cpu_total", "faces", "candidates", "qps_finest", "s_index", "peak_rss_mib",
                      "threads", "w1", "nbhd_dist"},
                     {{"seconds_per_level", levels}});
    }
  }
}

// End to end, as `surftex synth` runs it: the bunny (repo data) at about 1M finest faces
// from the 128 px walnut sample, written as PLY; seconds per stage, peak memory.
void run_end_to_end(benchmark::State& state, SearchKind kind, const std::string& name) {
  for (auto _ : state) {
    SynthJob job;
    job.sample = std::string(SURFTEX_REPO_DATA) + "/textures/walnut_burl.png";
    job.mesh = std::string(SURFTEX_REPO_DATA) + "/meshes/bunny.obj";
    job.faces = 1000000;
    job.levels = kLevels;
    job.synthesis.search = kind;
    job.synthesis.seed = 1;
    const std::string out = (std::filesystem::temp_directory_path() / ("surftex_bench_e2e_" + to_string(kind) + ".ply")).string();
    job.outputs = {out};
    const double c0 = cpu_seconds();
    const SynthJobReport rep = run_synth_job(job);
    const double cpu_total = cpu_seconds() - c0;
    std::ifstream in(out, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::filesystem::remove(out);
    const std::string hex = hash_hex(bytes.data(), bytes.size());
    state.SetLabel(hex);
    state.SetIterationTime(rep.stats.seconds.total);
    state.counters["s_total"] = rep.stats.seconds.total;
    state.counters["s_remesh"] = rep.stats.seconds.remesh;
    state.counters["s_synthesis"] = rep.stats.seconds.synthesis;
    state.counters["cpu_total"] = cpu_total;
    state.counters["faces"] = static_cast<double>(rep.stats.faces_per_level.back());
    state.counters["candidates"] = static_cast<double>(rep.stats.analysis_faces_per_level.back());
    state.counters["peak_rss_mib"] = peak_rss_mib();
    state.counters["threads"] = omp_get_max_threads();
    state.counters["w1"] = rep.stats.histogram_w1;
    if (!g_summary.empty())
      append_summary(state, run_identity(name, "walnut_burl.png", 128, "bunny 1M", kind, hex),
                     {"s_total", "s_remesh", "s_synthesis", "cpu_total", "faces", "candidates", "peak_rss_mib", "threads", "w1"}, {});
  }
}

void register_all() {
  struct S {
    const char* texture;
    int px;
  };
  // plane_target(n, 4) sizes for about 50k, 200k and 1M finest faces (measured: 50432,
  // 200256 and 1006272 faces).
  struct T {
    const char* label;
    int n;
  };
  const S samples[] = {{"burlwood.png", 64}, {"marble_pink.png", 128}, {"gravel.png", 256}};
  const T targets[] = {{"50k", 165}, {"200k", 333}, {"1M", 753}};
  for (const S& s : samples)
    for (const T& t : targets) {
      // 64 and 256 px: 50k only (the curve in candidates); 128 px: all three (in faces).
      if (s.px != 128 && std::string(t.label) != "50k") continue;
      for (SearchKind kind : {SearchKind::kBrute, SearchKind::kExact, SearchKind::kApprox}) {
        std::string tex = s.texture;
        tex = tex.substr(0, tex.find('.'));
        const std::string name = "synth/" + tex + std::to_string(s.px) + "/" + t.label + "/" + to_string(kind);
        const Config c{s.texture, s.px, t.n, t.label, kind, name};
        benchmark::RegisterBenchmark(name.c_str(), [c](benchmark::State& st) { run_synthesis(st, c); })
            ->Iterations(1)
            ->UseManualTime()
            ->Unit(benchmark::kSecond);
      }
    }
  for (SearchKind kind : {SearchKind::kExact, SearchKind::kApprox}) {
    const std::string name = "e2e/bunny128/1M/" + to_string(kind);
    benchmark::RegisterBenchmark(name.c_str(), [kind, name](benchmark::State& st) { run_end_to_end(st, kind, name); })
        ->Iterations(1)
        ->UseManualTime()
        ->Unit(benchmark::kSecond);
  }
}

// --compare: a table of NEW against BASE, matched by name.
int compare(const std::string& base_path, const std::string& new_path) {
  auto load = [](const std::string& p) {
    std::ifstream in(p);
    if (!in) throw std::runtime_error("cannot read " + p);
    json j;
    in >> j;
    std::map<std::string, json> m;
    for (const json& e : j["runs"]) m[e["name"].get<std::string>()] = e;
    return m;
  };
  const auto base = load(base_path), now = load(new_path);
  auto num = [](const json& e, const char* k) { return e.contains(k) && e[k].is_number() ? e[k].get<double>() : NAN; };
  std::printf("%-36s %9s %9s %9s %9s %8s %8s %9s\n", "benchmark", "base s", "now s", "base cpu", "now cpu", "cpu n/b",
              "now MiB", "qps");
  for (const auto& [name, e] : now) {
    const auto it = base.find(name);
    const json nobase;
    const json& b = it == base.end() ? nobase : it->second;
    const double bc = b.is_null() ? NAN : num(b, "cpu_total"), nc = num(e, "cpu_total");
    std::printf("%-36s %9.2f %9.2f %9.2f %9.2f %8.2f %8.0f %9.0f%s\n", name.c_str(), b.is_null() ? NAN : num(b, "s_total"),
                num(e, "s_total"), bc, nc, nc / bc, num(e, "peak_rss_mib"), num(e, "qps_finest"),
                b.is_null() ? "  (new)" : (e["output_hash"] == b["output_hash"] ? "" : "  (output differs from baseline)"));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--summary=", 10) == 0) {
      g_summary = argv[i] + 10;
    } else if (std::strcmp(argv[i], "--compare") == 0 && i + 2 < argc) {
      try {
        return compare(argv[i + 1], argv[i + 2]);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "bench: %s\n", e.what());
        return 1;
      }
    } else {
      rest.push_back(argv[i]);
    }
  }
  register_all();
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
