#include "surftex/eval/synth_stats.h"

#include <nlohmann/json.hpp>

#include "surftex/core/error.h"
#include "surftex/mesh/mesh_stats.h"

namespace surftex {

std::string to_json(const SynthStats& s) {
  nlohmann::ordered_json j;
  j["levels"] = s.levels;
  j["faces_per_level"] = s.faces_per_level;
  j["analysis_faces_per_level"] = s.analysis_faces_per_level;
  j["seconds"] = {{"load", s.seconds.load},         {"remesh", s.seconds.remesh},
                  {"analysis", s.seconds.analysis}, {"synthesis", s.seconds.synthesis},
                  {"write", s.seconds.write},       {"total", s.seconds.total}};
  j["histogram_w1"] = s.histogram_w1;
  j["seed"] = s.seed;
  j["method"] = s.method;
  j["search"] = s.search;
  if (s.approx_from_level) j["approx_from_level"] = *s.approx_from_level;
  j["penalty_base"] = s.penalty_base;
  // One number where every level has the same passes (the file's old form), else one per level.
  if (s.passes.size() == 1) j["passes"] = s.passes[0]; else j["passes"] = s.passes;
  if (s.coherence > 0) j["coherence"] = s.coherence, j["coherence_slope"] = s.coherence_slope;
  if (!s.optimise.empty()) j["optimise"] = s.optimise;
  j["sample"] = {{"path", s.sample.path}, {"width", s.sample.width}, {"height", s.sample.height}, {"used_px", s.sample.used_px}};
  if (s.mesh) j["mesh"] = *s.mesh; else j["plane"] = s.plane;
  if (s.finest) j["finest"] = nlohmann::ordered_json::parse(surface_fit_json(*s.finest));
  nlohmann::ordered_json reuse = nlohmann::ordered_json::array();
  for (const LevelReuse& r : s.reuse)
    reuse.push_back({{"level", r.level}, {"max", r.max}, {"mean", r.mean}, {"never_used", r.never_used}});
  j["reuse"] = reuse;
  j["seconds_per_level"] = s.seconds_per_level;
  j["searches_per_level"] = s.searches_per_level;
  if (s.texture) {
    const SynthStats::Texture& x = *s.texture;
    nlohmann::ordered_json t;
    t["size"] = x.size;
    t["uv_source"] = x.uv_source;
    if (x.atlas)
      t["atlas"] = {{"charts", x.atlas->charts}, {"coverage", x.atlas->coverage}, {"l2_stretch", x.atlas->l2_stretch},
                    {"seconds", x.atlas->seconds}};
    t["texels_covered"] = x.texels_covered;
    t["texels_overlapping"] = x.texels_overlapping;
    t["seconds_bake"] = x.seconds_bake;
    j["texture"] = t;
  }
  j["warnings"] = s.warnings;
  return j.dump(2) + "\n";
}

SynthStats parse_synth_stats(const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(std::string("synth stats: not JSON (") + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("reuse") || !j["reuse"].is_array())
    throw FormatError("synth stats: no 'reuse' array; give the file written by surftex synth --stats");
  SynthStats s;
  try {
    auto get = [&j](const char* key, auto& out) {
      if (j.contains(key) && !j[key].is_null()) j[key].get_to(out);
    };
    get("levels", s.levels);
    get("faces_per_level", s.faces_per_level);
    get("analysis_faces_per_level", s.analysis_faces_per_level);
    if (j.contains("seconds") && j["seconds"].is_object()) {
      const auto& t = j["seconds"];
      s.seconds = {t.value("load", 0.0),      t.value("remesh", 0.0), t.value("analysis", 0.0),
                   t.value("synthesis", 0.0), t.value("write", 0.0),  t.value("total", 0.0)};
    }
    get("histogram_w1", s.histogram_w1);
    get("seed", s.seed);
    get("method", s.method);
    get("search", s.search);
    if (j.contains("approx_from_level")) s.approx_from_level = j["approx_from_level"].get<int>();
    get("penalty_base", s.penalty_base);
    if (j.contains("passes") && j["passes"].is_number()) s.passes = {j["passes"].get<int>()};
    else get("passes", s.passes);
    get("coherence", s.coherence);
    get("coherence_slope", s.coherence_slope);
    get("optimise", s.optimise);
    if (j.contains("sample") && j["sample"].is_object()) {
      const auto& a = j["sample"];
      s.sample = {a.value("path", std::string()), a.value("width", 0), a.value("height", 0), a.value("used_px", 0)};
    }
    if (j.contains("mesh")) s.mesh = j["mesh"].get<std::string>();
    get("plane", s.plane);
    if (j.contains("finest") && j["finest"].is_object()) {
      const auto& f = j["finest"];
      SurfaceFit x;
      x.faces = f.value("faces", Index(0));
      x.min_angle_deg = f.value("min_angle_deg", 0.0);
      x.flipped_faces = f.value("flipped_faces", Index(0));
      if (f.contains("fidelity") && f["fidelity"].is_object()) {
        const auto& d = f["fidelity"];
        x.fidelity = {d.value("mean_pct", 0.0), d.value("max_pct", 0.0), d.value("input_to_result_max_pct", 0.0),
                      d.value("result_to_input_max_pct", 0.0)};
      }
      x.seconds = f.value("seconds", 0.0);
      s.finest = x;
    }
    for (const auto& r : j["reuse"])
      s.reuse.push_back({r.at("level").get<int>(), r.at("max").get<double>(), r.at("mean").get<double>(),
                         r.at("never_used").get<double>()});
    get("seconds_per_level", s.seconds_per_level);
    get("searches_per_level", s.searches_per_level);
    if (j.contains("texture") && j["texture"].is_object()) {
      const auto& t = j["texture"];
      SynthStats::Texture x;
      x.size = t.value("size", 0);
      x.uv_source = t.value("uv_source", std::string());
      if (t.contains("atlas") && t["atlas"].is_object()) {
        const auto& a = t["atlas"];
        x.atlas = SynthStats::Texture::Atlas{a.value("charts", std::int64_t(0)), a.value("coverage", 0.0),
                                             a.value("l2_stretch", 0.0), a.value("seconds", 0.0)};
      }
      x.texels_covered = t.value("texels_covered", std::int64_t(0));
      x.texels_overlapping = t.value("texels_overlapping", std::int64_t(0));
      x.seconds_bake = t.value("seconds_bake", 0.0);
      s.texture = x;
    }
    get("warnings", s.warnings);
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(std::string("synth stats: unexpected content (") + e.what() + ")");
  }
  return s;
}

}  // namespace surftex
