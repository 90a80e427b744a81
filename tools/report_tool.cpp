// Helper of scripts/report.sh (make report), not part of the library:
//   report_tool fit IN.png OUT.png MAX    the image, reduced 2:1 (box average, library resize)
//                                         until it is at most MAX px wide; prints its size
//   report_tool crop IN.png OUT.png N     the centre N x N crop of the image
//   report_tool get FILE.json KEY...      the numbers at KEY (a.b for nested keys), tab-separated
//   report_tool html MANIFEST REPORT_DIR  index.html, summary.md and metrics.tsv from the
//                                         manifest the script wrote and the eval JSON files
//   report_tool approx LIST OUT.md HEADER the table of scripts/approx-quality.sh: LIST lines
//                                         CASE EXACT_STATS EXACT_EVAL APPROX_STATS APPROX_EVAL
//   report_tool render-inverse PLY N K OUT.png  the faces of a `synth --plane N --levels K`
//                                         PLY rendered as --render inverse renders them (from the
//                                         PLY's 8-bit colours: within a code of synth's own PNG)
// Manifest lines (tab-separated, paths relative to REPORT_DIR):
//   meta  KEY  VALUE
//   group GROUP  TITLE  SAMPLE_PNG  NOTE
//   case  GROUP  METHOD  IMAGE_PNG  EVAL_JSON  COMMAND
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "surftex/core/atomic_file.h"
#include "surftex/core/error.h"
#include "surftex/image/image.h"
#include "surftex/mesh/io.h"
#include "surftex/synth/targets.h"

namespace {

using nlohmann::json;

struct Case {
  std::string method, image, eval, command;
  json j;
};
struct Group {
  std::string id, title, sample, note;
  std::vector<Case> cases;
};

std::vector<std::string> split_tabs(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == '\t') out.push_back(cur), cur.clear();
    else cur += c;
  }
  out.push_back(cur);
  return out;
}

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

double num(const json& j, const std::string& key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN;
}
double at(const json& j, const std::string& key, std::size_t i) {
  return j.contains(key) && j[key].is_array() && i < j[key].size() && j[key][i].is_number() ? j[key][i].get<double>() : NAN;
}
std::string fmt(double v, int prec = 2) {
  if (std::isnan(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// Mean over levels 1..K-1 of |log2(band energy ratio)|: 0 when every band has the sample's energy.
double band_deviation(const json& j) {
  if (!j.contains("band_energy_ratio") || j["band_energy_ratio"].empty()) return NAN;
  double s = 0;
  int n = 0;
  for (const auto& x : j["band_energy_ratio"])
    if (x.is_number() && x.get<double>() > 0) s += std::abs(std::log2(x.get<double>())), ++n;
  return n ? s / n : NAN;
}
// Mean neighbourhood error over the levels 1..K-1 (36-face neighbourhoods; level 0 has 12).
double nbhd_mean(const json& j) {
  if (!j.contains("neighbourhood_error")) return NAN;
  const auto& a = j["neighbourhood_error"];
  double s = 0;
  int n = 0;
  for (std::size_t i = a.size() > 1 ? 1 : 0; i < a.size(); ++i)
    if (a[i].is_number()) s += a[i].get<double>(), ++n;
  return n ? s / n : NAN;
}
double reuse_last(const json& j, const char* key) {
  if (!j.contains("reuse") || j["reuse"].empty()) return NAN;
  return num(j["reuse"].back(), key);
}

int html(const std::string& manifest, const std::string& dir) {
  std::ifstream in(manifest);
  if (!in) throw surftex::IoError("cannot read manifest '" + manifest + "'");
  std::vector<std::pair<std::string, std::string>> meta;
  std::vector<Group> groups;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto f = split_tabs(line);
    if (f[0] == "meta" && f.size() >= 3) meta.push_back({f[1], f[2]});
    else if (f[0] == "group" && f.size() >= 5) groups.push_back({f[1], f[2], f[3], f[4], {}});
    else if (f[0] == "case" && f.size() >= 6) {
      auto g = std::find_if(groups.begin(), groups.end(), [&](const Group& x) { return x.id == f[1]; });
      if (g == groups.end()) throw surftex::FormatError("manifest: case before its group: " + line);
      Case c{f[2], f[3], f[4], f[5], {}};
      auto read_json = [&](const std::string& rel) {
        json j = json::object();
        std::ifstream je(dir + "/" + rel);
        if (je) {
          try {
            je >> j;
          } catch (const json::exception&) {
            j = json::object();
          }
        }
        return j;
      };
      c.j = read_json(c.eval);
      // Planar cases: the eval of the PNG itself (X.pix.eval.json beside X.eval.json) gives the
      // pixel figures: the element-size and spectrum errors and W1 against the sample's pixels.
      const std::string suffix = ".eval.json";
      if (c.eval.size() > suffix.size() && c.eval.compare(c.eval.size() - suffix.size(), suffix.size(), suffix) == 0) {
        const json px = read_json(c.eval.substr(0, c.eval.size() - suffix.size()) + ".pix.eval.json");
        if (px.contains("element_size_error")) c.j["element_size_error"] = px["element_size_error"];
        if (px.contains("spectrum_error")) c.j["spectrum_error"] = px["spectrum_error"];
        if (px.contains("histogram_w1")) c.j["histogram_w1_px"] = px["histogram_w1"];
      }
      g->cases.push_back(std::move(c));
    } else {
      throw surftex::FormatError("manifest: unknown line: " + line);
    }
  }

  std::ostringstream h, md, tsv;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>surftex comparison report</title>\n"
       "<style>body{font-family:sans-serif;margin:20px;max-width:1500px}"
       "table{border-collapse:collapse;margin:6px 0 18px}td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px;text-align:right}"
       "th{background:#eee}td.l,th.l{text-align:left}figure{display:inline-block;margin:4px;text-align:center;vertical-align:top}"
       "figcaption{font-size:12px}img.t{image-rendering:pixelated}.best{font-weight:bold;background:#e6f4e6}"
       "code{font-size:11px;word-break:break-all}</style></head><body>\n<h1>surftex: the paper against its baselines</h1>\n";
  h << "<p>Metrics (docs/metrics.md): <b>W1</b> = histogram_w1 and <b>EMD</b> = histogram_emd_rgb (0-255 units, lower is "
       "closer to the sample's colour distribution); <b>elem</b> = element_size_error of the planar PNG (log2 units: 1 = "
       "elements twice or half the sample's size), <b>spec</b> = its spectrum_error (log2 units: 1 = twice or half the "
       "sample's power per frequency ring, on average) and <b>W1 px</b> its histogram_w1 against the sample's pixels; <b>BER k</b> = band_energy_ratio of Laplacian level k (1 = the "
       "sample's energy in that band); <b>NE k</b> = neighbourhood_error at level k (0-255 units, Euclidean over the "
       "whole neighbourhood vector; lower = every local neighbourhood looks like one of the sample's); <b>reuse</b> at "
       "the finest level: max count of an analysis face, fraction never used.</p>\n<table>";
  for (const auto& [k, v] : meta) h << "<tr><th class=l>" << esc(k) << "</th><td class=l>" << esc(v) << "</td></tr>";
  h << "</table>\n";

  tsv << "group\tmethod\thistogram_w1\thistogram_emd_rgb\telement_size_error\tspectrum_error\thistogram_w1_px";
  for (int k = 1; k < 4; ++k) tsv << "\tber" << k;
  for (int k = 0; k < 4; ++k) tsv << "\tne" << k;
  tsv << "\treuse_max\tnever_used\tsynth_seconds\n";

  md << "| case | method | W1 | EMD | elem | spec | W1 px | BER 1 | BER 2 | BER 3 | NE 0 | NE 1 | NE 2 | NE 3 | reuse max | never used | s |\n";
  md << "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n";
  for (const Group& g : groups) {
    h << "<h2 id=\"" << esc(g.id) << "\">" << esc(g.title) << "</h2>\n";
    if (!g.note.empty()) h << "<p>" << esc(g.note) << "</p>\n";
    h << "<div><figure><img class=t src=\"" << esc(g.sample) << "\" height=192><figcaption>sample</figcaption></figure>";
    for (const Case& c : g.cases)
      h << "<figure><img class=t src=\"" << esc(c.image) << "\" height=192><figcaption>" << esc(c.method)
        << "</figcaption></figure>";
    h << "</div>\n<table><tr><th class=l>method</th><th>W1</th><th>EMD</th><th>elem</th><th>spec</th><th>W1 px</th>";
    const int K = g.cases.empty() ? 4 : static_cast<int>(num(g.cases[0].j, "levels"));
    for (int k = 1; k < K; ++k) h << "<th>BER " << k << "</th>";
    for (int k = 0; k < K; ++k) h << "<th>NE " << k << "</th>";
    h << "<th>reuse max</th><th>never used</th><th>synth s</th><th class=l>command</th></tr>\n";
    // Best (lowest) W1, EMD, |log BER| and NE per column among the synthesising methods.
    auto best_of = [&](auto value) {
      double b = INFINITY;
      for (const Case& c : g.cases)
        if (c.method != "triplanar") b = std::min(b, value(c.j));
      return b;
    };
    const double bw = best_of([](const json& j) { return num(j, "histogram_w1"); });
    const double be = best_of([](const json& j) { return num(j, "histogram_emd_rgb"); });
    const double bel = best_of([](const json& j) { return num(j, "element_size_error"); });
    const double bsp = best_of([](const json& j) { return num(j, "spectrum_error"); });
    const double bwp = best_of([](const json& j) { return num(j, "histogram_w1_px"); });
    for (const Case& c : g.cases) {
      const json& j = c.j;
      auto cell = [&](double v, bool best, int prec = 2) {
        h << "<td" << (best ? " class=best" : "") << ">" << fmt(v, prec) << "</td>";
      };
      h << "<tr><td class=l>" << esc(c.method) << "</td>";
      cell(num(j, "histogram_w1"), num(j, "histogram_w1") == bw);
      cell(num(j, "histogram_emd_rgb"), num(j, "histogram_emd_rgb") == be);
      cell(num(j, "element_size_error"), num(j, "element_size_error") == bel);
      cell(num(j, "spectrum_error"), num(j, "spectrum_error") == bsp);
      cell(num(j, "histogram_w1_px"), num(j, "histogram_w1_px") == bwp);
      for (int k = 1; k < K; ++k) {
        const std::size_t i = static_cast<std::size_t>(k - 1);
        const double bb = best_of([&](const json& x) { return std::abs(std::log2(at(x, "band_energy_ratio", i))); });
        cell(at(j, "band_energy_ratio", i), std::abs(std::log2(at(j, "band_energy_ratio", i))) == bb, 3);
      }
      for (int k = 0; k < K; ++k) {
        const std::size_t i = static_cast<std::size_t>(k);
        const double bb = best_of([&](const json& x) { return at(x, "neighbourhood_error", i); });
        cell(at(j, "neighbourhood_error", i), at(j, "neighbourhood_error", i) == bb, 1);
      }
      cell(reuse_last(j, "max"), false, 0);
      cell(reuse_last(j, "never_used"), false, 3);
      cell(num(j, "synth_seconds"), false, 1);
      h << "<td class=l><code>" << esc(c.command) << "</code></td></tr>\n";
      if (j.contains("note")) h << "<tr><td class=l colspan=21>" << esc(j["note"].get<std::string>()) << "</td></tr>\n";

      tsv << g.id << '\t' << c.method << '\t' << fmt(num(j, "histogram_w1"), 4) << '\t' << fmt(num(j, "histogram_emd_rgb"), 4)
          << '\t' << fmt(num(j, "element_size_error"), 4) << '\t' << fmt(num(j, "spectrum_error"), 4) << '\t'
          << fmt(num(j, "histogram_w1_px"), 4);
      md << "| " << g.id << " | " << c.method << " | " << fmt(num(j, "histogram_w1")) << " | " << fmt(num(j, "histogram_emd_rgb"))
         << " | " << fmt(num(j, "element_size_error")) << " | " << fmt(num(j, "spectrum_error")) << " | "
         << fmt(num(j, "histogram_w1_px"));
      for (int k = 1; k < 4; ++k) {
        tsv << '\t' << fmt(at(j, "band_energy_ratio", k - 1), 4);
        md << " | " << fmt(at(j, "band_energy_ratio", k - 1), 3);
      }
      for (int k = 0; k < 4; ++k) {
        tsv << '\t' << fmt(at(j, "neighbourhood_error", k), 3);
        md << " | " << fmt(at(j, "neighbourhood_error", k), 1);
      }
      tsv << '\t' << fmt(reuse_last(j, "max"), 0) << '\t' << fmt(reuse_last(j, "never_used"), 4) << '\t'
          << fmt(num(j, "synth_seconds"), 2) << '\n';
      md << " | " << fmt(reuse_last(j, "max"), 0) << " | " << fmt(reuse_last(j, "never_used"), 3) << " | "
         << fmt(num(j, "synth_seconds"), 1) << " |\n";
    }
    h << "</table>\n";
  }

  // The two claims, case by case.
  std::ostringstream claims;
  auto find = [](const Group& g, const std::string& m) -> const json* {
    for (const Case& c : g.cases)
      if (c.method == m) return &c.j;
    return nullptr;
  };
  claims << "| case | W1 paper | W1 greedy | W1 wei-levoy | EMD paper | EMD greedy | EMD wei-levoy | dev paper | dev random-init | "
            "dev wei-levoy | NE paper | NE random-init | NE wei-levoy |\n|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n";
  int n = 0, w1_greedy = 0, w1_wl = 0, emd_greedy = 0, emd_wl = 0, dev_ri = 0, dev_wl = 0, ne_ri = 0, ne_wl = 0;
  double lw1g = 0, lw1w = 0, lemg = 0, lemw = 0;
  for (const Group& g : groups) {
    const json *p = find(g, "paper"), *gr = find(g, "greedy"), *ri = find(g, "random-init"), *wl = find(g, "wei-levoy");
    if (!p || !gr || !ri || !wl) continue;
    ++n;
    const double pw = num(*p, "histogram_w1"), gw = num(*gr, "histogram_w1"), ww = num(*wl, "histogram_w1");
    const double pe = num(*p, "histogram_emd_rgb"), ge = num(*gr, "histogram_emd_rgb"), we = num(*wl, "histogram_emd_rgb");
    const double pd = band_deviation(*p), rd = band_deviation(*ri), wd = band_deviation(*wl);
    const double pn = nbhd_mean(*p), rn = nbhd_mean(*ri), wn = nbhd_mean(*wl);
    w1_greedy += pw < gw, w1_wl += pw < ww, emd_greedy += pe < ge, emd_wl += pe < we;
    dev_ri += pd < rd, dev_wl += pd < wd, ne_ri += pn < rn, ne_wl += pn < wn;
    lw1g += std::log(pw / gw), lw1w += std::log(pw / ww), lemg += std::log(pe / ge), lemw += std::log(pe / we);
    claims << "| " << g.id << " | " << fmt(pw) << " | " << fmt(gw) << " | " << fmt(ww) << " | " << fmt(pe) << " | " << fmt(ge)
           << " | " << fmt(we) << " | " << fmt(pd, 3) << " | " << fmt(rd, 3) << " | " << fmt(wd, 3) << " | " << fmt(pn, 1)
           << " | " << fmt(rn, 1) << " | " << fmt(wn, 1) << " |\n";
  }
  std::ostringstream tally;
  if (n > 0) {
    auto frac = [&](int w) { return std::to_string(w) + "/" + std::to_string(n); };
    tally << "Over " << n << " cases: paper's W1 below greedy's in " << frac(w1_greedy) << " (geometric mean ratio "
          << fmt(std::exp(lw1g / n), 3) << "), below wei-levoy's in " << frac(w1_wl) << " (ratio " << fmt(std::exp(lw1w / n), 3)
          << "); EMD below greedy's in " << frac(emd_greedy) << " (ratio " << fmt(std::exp(lemg / n), 3) << "), below wei-levoy's in "
          << frac(emd_wl) << " (ratio " << fmt(std::exp(lemw / n), 3) << "). Band-energy deviation (mean |log2 BER| over "
          << "levels 1..K-1) lower than random-init's in " << frac(dev_ri) << ", than wei-levoy's in " << frac(dev_wl)
          << "; mean neighbourhood error (levels 1..K-1) lower than random-init's in " << frac(ne_ri) << ", than wei-levoy's in "
          << frac(ne_wl) << ".\n";
  }
  h << "<h2>The two claims, case by case</h2>\n<p>" << esc(tally.str())
    << "</p><p>dev = mean over levels 1..K-1 of |log2 band_energy_ratio| (0: every band as energetic as the sample's); "
       "NE = mean neighbourhood_error over levels 1..K-1.</p>\n<pre>"
    << esc(claims.str()) << "</pre>\n</body></html>\n";

  surftex::write_file_atomically(dir + "/index.html", h.str());
  surftex::write_file_atomically(dir + "/summary.md", "## All metrics\n\n" + md.str() + "\n## The claims\n\n" + claims.str() +
                                                          "\n" + tally.str());
  surftex::write_file_atomically(dir + "/metrics.tsv", tsv.str());
  return 0;
}

// One search's figures: synthesis seconds, W1, EMD, mean |log2 band energy ratio| over
// levels 1..K-1, finest neighbourhood error.
std::vector<double> approx_figures(const std::string& stats_path, const std::string& eval_path) {
  auto read = [](const std::string& path) {
    std::ifstream in(path);
    if (!in) throw surftex::IoError("cannot read '" + path + "'");
    return json::parse(in);
  };
  const json st = read(stats_path), ev = read(eval_path);
  return {st.at("seconds").at("synthesis").get<double>(), ev.at("histogram_w1").get<double>(),
          ev.at("histogram_emd_rgb").get<double>(), band_deviation(ev), ev.at("neighbourhood_error").back().get<double>()};
}

int approx_table(const std::string& list, const std::string& out, const std::string& header) {
  std::ifstream in(list);
  if (!in) throw surftex::IoError("cannot read '" + list + "'");
  std::ostringstream md;
  md << "# --search approx against --search exact (make approx-quality)\n\n" << header << "\n\n"
     << "| case | s exact | s approx | W1 exact | W1 approx | EMD exact | EMD approx | band exact | band approx | "
        "nbhd exact | nbhd approx |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::vector<double> logsum(10, 0.0);
  int rows = 0;
  std::string line;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split_tabs(line);
    if (f.size() != 5) continue;
    const std::vector<double> e = approx_figures(f[1], f[2]), a = approx_figures(f[3], f[4]);
    md << "| " << f[0];
    for (std::size_t i = 0; i < e.size(); ++i) {
      md << " | " << fmt(e[i], i == 0 || i == 4 ? 2 : 3) << " | " << fmt(a[i], i == 0 || i == 4 ? 2 : 3);
      logsum[2 * i] += std::log(std::max(e[i], 1e-9));
      logsum[2 * i + 1] += std::log(std::max(a[i], 1e-9));
    }
    md << " |\n";
    ++rows;
  }
  if (rows == 0) throw surftex::FormatError("'" + list + "' lists no case");
  md << "| geometric mean";
  for (double l : logsum) md << " | " << fmt(std::exp(l / rows), 3);
  md << " |\n";
  surftex::write_file_atomically(out, md.str());
  std::fputs(md.str().c_str(), stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string cmd = argc > 1 ? argv[1] : "";
    if (cmd == "fit" && argc == 5) {
      surftex::Image img = surftex::load_image(argv[2]);
      const int max = std::stoi(argv[4]);
      while (img.width > max && img.width > 1)
        img = surftex::resize_bilinear(img, std::max(1, img.width / 2), std::max(1, img.height / 2));
      surftex::save_png(img, argv[3]);
      std::printf("%d %d\n", img.width, img.height);
      return 0;
    }
    if (cmd == "render-inverse" && argc == 6) {
      const int n = std::stoi(argv[3]), K = std::stoi(argv[4]);
      const surftex::FaceHierarchy P = surftex::plane_target(n, K);
      const surftex::MeshData m = surftex::read_mesh_file(argv[2]);
      if (static_cast<surftex::Index>(m.face_colours.size()) != P.finest().num_faces())
        throw surftex::InvalidArgument(std::string("render-inverse: '") + argv[2] + "' is not a --plane " + argv[3] +
                                       " --levels " + argv[4] + " result");
      surftex::save_png(surftex::plane_image(P, surftex::face_signal_from_8bit(m.face_colours), n,
                                             surftex::PlaneRender::kInverse),
                        argv[5]);
      return 0;
    }
    if (cmd == "crop" && argc == 5) {
      const surftex::Image img = surftex::load_image(argv[2]);
      const int n = std::stoi(argv[4]);
      if (n < 1 || n > img.width || n > img.height) throw surftex::InvalidArgument("crop: N must be within the image");
      surftex::Image out(n, n);
      const int x0 = (img.width - n) / 2, y0 = (img.height - n) / 2;
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) out.at(x, y) = img.at(x0 + x, y0 + y);
      surftex::save_png(out, argv[3]);
      return 0;
    }
    if (cmd == "get" && argc >= 4) {
      std::ifstream in(argv[2]);
      if (!in) throw surftex::IoError(std::string("cannot read '") + argv[2] + "'");
      json j;
      try {
        in >> j;
      } catch (const json::exception& e) {
        throw surftex::FormatError(std::string("'") + argv[2] + "': not JSON");
      }
      for (int i = 3; i < argc; ++i) {
        const json* v = &j;
        std::string key = argv[i];
        for (std::size_t a = 0, b; a <= key.size(); a = b + 1) {
          b = key.find('.', a);
          if (b == std::string::npos) b = key.size();
          const std::string part = key.substr(a, b - a);
          v = v->is_object() && v->contains(part) ? &(*v)[part] : nullptr;
          if (!v) break;
        }
        std::printf("%s%s", i > 3 ? "\t" : "", v && v->is_number() ? fmt(v->get<double>(), 4).c_str() : "-");
      }
      std::printf("\n");
      return 0;
    }
    if (cmd == "html" && argc == 4) return html(argv[2], argv[3]);
    if (cmd == "approx" && argc == 5) return approx_table(argv[2], argv[3], argv[4]);
    std::fprintf(stderr,
                 "usage: report_tool fit IN.png OUT.png MAX | report_tool crop IN.png OUT.png N | report_tool get FILE.json KEY... | report_tool html MANIFEST REPORT_DIR | "
                 "report_tool approx LIST OUT.md HEADER\n");
    return 2;
  } catch (const surftex::Error& e) {
    std::fprintf(stderr, "report_tool: error: %s\n", e.what());
    return 1;
  }
}
