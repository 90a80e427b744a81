// Mesh readers: assimp for OBJ/STL/glTF/GLB, CGAL's polygon-soup readers for PLY/OFF (see the
// note in io.h for why), with cheap pre-checks that catch truncation the libraries miss or
// that would make them allocate absurd amounts. No parsing of mesh data is done here.
#include "surftex/mesh/io.h"

#include <assimp/BaseImporter.h>
#include <assimp/DefaultIOSystem.h>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <new>
#include <optional>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "surftex/core/error.h"
#include "surftex/mesh/io_detail.h"
#include "surftex/mesh/repair.h"

namespace surftex {

namespace {

namespace fs = std::filesystem;
using namespace io_detail;

constexpr double kMaxCoordinate = 1e38;  // below FLT_MAX (3.4e38), with room for subdivision
constexpr double kMinExtent = 1e-30;     // differences stay normal 32-bit floats

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// ---- assimp (OBJ, STL, glTF, GLB) ----------------------------------------------------------

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

bool full_number(const std::string& t) {
  char* end = nullptr;
  std::strtod(t.c_str(), &end);
  return end != t.c_str() && *end == '\0';
}

/// A file cut in the middle of a line leaves a last line without newline: refuse it when it is
/// a vertex or face record that is visibly incomplete.
void check_obj_tail(const std::string& path, std::uintmax_t size) {
  const std::size_t n = static_cast<std::size_t>(std::min<std::uintmax_t>(size, 4096));
  const std::string tail = read_bytes(path, size - n, n);
  if (tail.empty() || tail.back() == '\n' || tail.back() == '\r') return;
  const std::size_t nl = tail.find_last_of('\n');
  if (nl == std::string::npos && n < size) return;  // a last line longer than 4 KiB: leave it to assimp
  const std::vector<std::string> tok = split_ws(nl == std::string::npos ? tail : tail.substr(nl + 1));
  if (tok.empty()) return;
  bool complete = true;
  if (tok[0] == "v") {
    complete = tok.size() >= 4 && full_number(tok[1]) && full_number(tok[2]) && full_number(tok[3]);
  } else if (tok[0] == "f") {
    complete = tok.size() >= 4;
    for (std::size_t k = 1; k < tok.size() && complete; ++k) {
      const std::string& t = tok[k];
      complete = !t.empty() && t.back() != '/' && (std::isdigit(static_cast<unsigned char>(t[0])) || t[0] == '-');
    }
  }
  if (!complete)
    fail(path, "the last line ('" + one_line(tok[0]) + "' record) is incomplete: the file was cut off",
         "re-export or re-download the file");
}

void check_stl(const std::string& path, std::uintmax_t size, const InputLimits& limits) {
  const std::string head = read_bytes(path, 0, 84);
  std::size_t p = 0;
  while (p < head.size() && std::isspace(static_cast<unsigned char>(head[p]))) ++p;
  const bool says_solid = lower(head.substr(p, 5)) == "solid";
  if (head.size() == 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, head.data() + 80, 4);  // little-endian on every platform we build for
    const std::uintmax_t need = 84 + 50 * static_cast<std::uintmax_t>(count);
    if (need <= size && (need == size || !says_solid)) check_counts(path, 3 * std::uintmax_t(count), count, limits, "the binary STL header");
    if (need == size) return;  // binary (even when its header starts with "solid")
    if (!says_solid) {
      if (need < size) return;  // binary with trailing bytes: assimp reads the counted triangles
      fail(path,
           "binary STL header announces " + std::to_string(count) + " triangles (" + std::to_string(need) +
               " bytes) but the file has " + std::to_string(size) + " bytes (truncated, or not an STL file)",
           "re-export the file");
    }
  } else if (!says_solid) {
    fail(path, "too short for a binary STL (" + std::to_string(size) + " bytes) and not an ascii one",
         "check the file");
  }
  const std::size_t n = static_cast<std::size_t>(std::min<std::uintmax_t>(size, 1024));
  if (lower(read_bytes(path, size - n, n)).find("endsolid") == std::string::npos)
    fail(path, "ascii STL without a final 'endsolid' (the file was cut off)", "re-export the file");
}

// ---- containment: what assimp may open ----------------------------------------------------

/// True when `p` (absolute, normalised) lies strictly inside the folder `dir`.
bool strictly_inside(const fs::path& dir, const fs::path& p) {
  auto [d, q] = std::mismatch(dir.begin(), dir.end(), p.begin(), p.end());
  if (d != dir.end()) return d == --dir.end() && d->empty() && q != p.end();  // dir ends in '/'
  return q != p.end();
}

/// Where a path really leads (symbolic links and `..` resolved); empty when it cannot be told.
fs::path resolved(const fs::path& p) {
  std::error_code ec;
  fs::path a = fs::absolute(p, ec);
  if (ec) return {};
  a = fs::weakly_canonical(a, ec);
  return ec ? fs::path{} : a;
}

/// The IOSystem assimp reads through: it opens the input file and, for read only, files that
/// really lie inside the input's folder; anything else (an OBJ's `mtllib ../../x`, a glTF buffer
/// `/etc/passwd`, a symbolic link out of the folder) is answered as missing. The glTF JSON checks
/// below refuse such references with a clear message first; this is the backstop for every
/// format and for what those checks do not parse.
class ConfinedIOSystem : public Assimp::DefaultIOSystem {
 public:
  explicit ConfinedIOSystem(const std::string& input)
      : input_(resolved(input)), folder_(resolved(fs::absolute(fs::path(input)).parent_path())) {}
  bool Exists(const char* file) const override { return allowed(file) && DefaultIOSystem::Exists(file); }
  Assimp::IOStream* Open(const char* file, const char* mode = "rb") override {
    const std::string m = mode ? mode : "rb";
    if (!allowed(file) || m.find_first_of("wa+") != std::string::npos) return nullptr;
    return DefaultIOSystem::Open(file, mode);
  }

 private:
  // assimp asks about the same names again and again (an OBJ's material library on every
  // `mtllib`, each importer's probes), and resolving a name costs a stat per path component
  // and a readlink: the answers are kept (up to kRemembered names; files do not move during
  // one read). Without this, resolving took half the time of reading a small OBJ.
  static constexpr std::size_t kRemembered = 4096;
  bool allowed(const char* file) const {
    if (!file || !*file || input_.empty() || folder_.empty()) return false;
    const std::string name(file);
    if (const auto it = seen_.find(name); it != seen_.end()) return it->second;
    const fs::path p = resolved(file);
    const bool ok = !p.empty() && (p == input_ || strictly_inside(folder_, p));
    if (seen_.size() < kRemembered) seen_.emplace(name, ok);
    return ok;
  }
  fs::path input_, folder_;
  mutable std::unordered_map<std::string, bool> seen_;
};

// ---- glTF / GLB JSON checks ------------------------------------------------------------------

std::string percent_decoded(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

struct GltfContext {
  const std::string& path;
  const InputLimits& limits;
  fs::path folder;                      // the glTF's own folder, resolved
  std::optional<std::uintmax_t> glb_bin;  // bytes of a GLB's BIN chunk (buffer 0 without uri)
  std::uintmax_t glb_bin_offset = 0;      // where a glTF 1.0 binary body starts in the file
};

std::string quoted(const std::string& s) { return "'" + one_line(s.substr(0, 80)) + (s.size() > 80 ? "...'" : "'"); }

/// Checks one URI: a data: URI within limits.max_data_uri_bytes, or a relative file name whose
/// file lies inside the glTF's folder. Returns the bytes it provides (nullopt: no such file).
std::optional<std::uintmax_t> check_uri(const GltfContext& c, const std::string& what, const std::string& uri) {
  if (uri.size() >= 5 && lower(uri.substr(0, 5)) == "data:") {
    const std::size_t comma = uri.find(',');
    if (comma == std::string::npos) fail(c.path, what + ": a data: URI without its ','", "re-export the file");
    const bool base64 = lower(uri.substr(0, comma)).find(";base64") != std::string::npos;
    const std::uintmax_t payload = uri.size() - comma - 1;
    const std::uintmax_t bytes = base64 ? (payload + 3) / 4 * 3 : payload;
    const auto limit = static_cast<std::uintmax_t>(std::max<std::int64_t>(c.limits.max_data_uri_bytes, 0));
    if (bytes > limit)
      fail(c.path,
           what + ": its data: URI holds about " + std::to_string(bytes) + " bytes, over the limit of " +
               std::to_string(limit) + " for data embedded in the JSON",
           "convert the file to .glb, or keep the buffer in a .bin file next to the .gltf");
    return bytes;
  }
  const std::string todo = "put the file in the glTF's folder and refer to it by a relative name";
  if (uri.empty()) fail(c.path, what + ": an empty URI", "re-export the file");
  for (const std::string& u : {uri, percent_decoded(uri)}) {
    if (u.find('\0') != std::string::npos) fail(c.path, what + ": a URI with a NUL character", "re-export the file");
    std::size_t k = 0;
    while (k < u.size() && (std::isalnum(static_cast<unsigned char>(u[k])) || u[k] == '+' || u[k] == '-' || u[k] == '.'))
      ++k;
    if (k > 0 && k < u.size() && u[k] == ':' && std::isalpha(static_cast<unsigned char>(u[0])))
      fail(c.path,
           what + ": URI " + quoted(uri) + " has the scheme '" + one_line(u.substr(0, std::min<std::size_t>(k, 20))) +
               ":'; only data: URIs and file names relative to the glTF's folder are read",
           todo);
    if (u[0] == '/' || u[0] == '\\')
      fail(c.path, what + ": URI " + quoted(uri) + " is an absolute path; only files in the glTF's folder are read", todo);
    std::size_t start = 0;
    while (start <= u.size()) {
      const std::size_t end = std::min(u.find_first_of("/\\", start), u.size());
      if (u.compare(start, end - start, "..") == 0)
        fail(c.path, what + ": URI " + quoted(uri) + " climbs out of the glTF's folder ('..'); only files in it are read",
             todo);
      start = end + 1;
    }
  }
  // The file assimp opens (it does not decode %XX): inside the folder even after symbolic links.
  const fs::path file = c.folder / uri;
  const fs::path real = resolved(file);
  if (real.empty() || !strictly_inside(c.folder, real))
    fail(c.path, what + ": URI " + quoted(uri) + " leads outside the glTF's folder (a symbolic link)", todo);
  std::error_code ec;
  if (!fs::is_regular_file(real, ec)) return std::nullopt;
  const std::uintmax_t size = fs::file_size(real, ec);
  return ec ? std::nullopt : std::optional<std::uintmax_t>(size);
}

/// A JSON number that is a non-negative integer (nullopt otherwise).
std::optional<std::uintmax_t> count_of(const nlohmann::json& o, const char* key) {
  const auto it = o.find(key);
  if (it == o.end() || !it->is_number()) return std::nullopt;
  const double v = it->get<double>();
  if (!(v >= 0) || v > 9e18 || v != std::floor(v)) return std::nullopt;
  return static_cast<std::uintmax_t>(v);
}

/// Where a glTF 1.0 buffer's bytes are, for reading its index values: decoded data: URI bytes,
/// or a file (the .bin, or the binary glTF itself) from an offset.
struct BufferSource {
  std::string bytes;  // a data: URI's payload, decoded
  std::string file;   // else this file, from `offset`
  std::uintmax_t offset = 0;
  std::string read(std::uintmax_t from, std::size_t n) const {
    if (file.empty()) return from < bytes.size() ? bytes.substr(static_cast<std::size_t>(from), n) : std::string();
    return read_bytes(file, offset + from, n);
  }
};

std::string data_uri_bytes(const std::string& uri) {
  const std::size_t comma = uri.find(',');
  if (comma == std::string::npos) return {};
  if (lower(uri.substr(0, comma)).find(";base64") == std::string::npos) return uri.substr(comma + 1);
  std::string out;
  unsigned v = 0;
  int bits = 0;
  for (std::size_t i = comma + 1; i < uri.size(); ++i) {
    const char ch = uri[i];
    int d = -1;
    if (ch >= 'A' && ch <= 'Z') d = ch - 'A';
    else if (ch >= 'a' && ch <= 'z') d = ch - 'a' + 26;
    else if (ch >= '0' && ch <= '9') d = ch - '0' + 52;
    else if (ch == '+' || ch == '-') d = 62;
    else if (ch == '/' || ch == '_') d = 63;
    if (d < 0) continue;
    v = (v << 6) | static_cast<unsigned>(d);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((v >> bits) & 0xFF));
    }
  }
  return out;
}

/// glTF 2.0 lists buffers, views, accessors and meshes in arrays and refers to them by index;
/// glTF 1.0 keeps them in objects and refers to them by id (assimp reads the two with different
/// importers). Both become tables keyed by a string: the index in decimal, or the id.
using GltfTable = std::vector<std::pair<std::string, const nlohmann::json*>>;

GltfTable table_of(const nlohmann::json& j, const char* key) {
  GltfTable t;
  const auto it = j.find(key);
  if (it == j.end()) return t;
  if (it->is_array()) {
    for (std::size_t k = 0; k < it->size(); ++k) t.emplace_back(std::to_string(k), &(*it)[k]);
  } else if (it->is_object()) {
    for (const auto& item : it->items()) t.emplace_back(item.key(), &item.value());
  }
  return t;
}

/// A reference to a table entry: an index (glTF 2.0) or an id string (glTF 1.0).
std::optional<std::string> ref_of(const nlohmann::json& o, const char* key) {
  const auto it = o.find(key);
  if (it == o.end()) return std::nullopt;
  if (it->is_string()) return it->get<std::string>();
  if (const auto n = count_of(o, key)) return std::to_string(*n);
  return std::nullopt;
}

template <class T>
const T* find_in(const std::map<std::string, T>& m, const std::optional<std::string>& key) {
  if (!key) return nullptr;
  const auto it = m.find(*key);
  return it == m.end() ? nullptr : &it->second;
}

/// assimp's glTF 1.0 importer builds faces from a primitive's indices without checking them,
/// then ai_asserts (abort()s, in Debian's build) that every index is below the vertex count, and
/// its strip and fan code writes face 0 of an empty array when there are too few corners and
/// reads faces it has not built when there are more than three (all found by fuzzing). So:
/// enough corners for the mode, no strip or fan of more than one triangle, and every index
/// value, read from the buffer, below the POSITION count.
template <class AccessMap, class ViewMap>
void check_gltf1_primitive(const GltfContext& c, const std::string& mesh, std::uintmax_t mode, std::uintmax_t positions,
                           const std::optional<std::string>& idx, std::uintmax_t corners, const AccessMap& access,
                           const ViewMap& views, const std::map<std::string, BufferSource>& sources) {
  const std::string what = "mesh " + quoted(mesh);
  const std::uintmax_t need = mode == 3 ? 2 : (mode == 5 || mode == 6) ? 3 : 0;
  if (corners < need)
    fail(c.path, what + ": a strip or fan primitive with fewer than " + std::to_string(need) + " corners",
         "the file is corrupt: re-export it");
  // Past one triangle its strip and fan code reads the corners of a face it has not built yet
  // (a null dereference with indices, an ai_assert without: found by fuzzing, and it happens on
  // every such valid file), so those are refused until assimp is fixed.
  if ((mode == 5 || mode == 6) && corners > 3)
    fail(c.path, what + ": a glTF 1.0 triangle strip or fan, which assimp 5.2.5 cannot read",
         "convert the file to glTF 2.0 (e.g. import and export it in Blender) or to triangles");
  if (!idx) return;
  if (positions == 0) fail(c.path, what + ": a primitive with indices but no POSITION", "the file is corrupt: re-export it");
  const auto a = access.find(*idx);
  if (a == access.end()) fail(c.path, what + ": its indices have no bufferView", "the file is corrupt: re-export it");
  const auto v = views.find(a->second.view);
  const auto src = v == views.end() ? sources.end() : sources.find(v->second.buffer);
  const std::uintmax_t size = a->second.comp == 5121 ? 1 : a->second.comp == 5123 ? 2 : a->second.comp == 5125 ? 4 : 0;
  if (size == 0 || a->second.type != 1)
    fail(c.path, what + ": indices must be unsigned SCALARs", "the file is corrupt: re-export it");
  if (src == sources.end()) fail(c.path, what + ": the buffer of its indices is missing", "re-export the file");
  if (corners == 0) return;
  const std::uintmax_t stride = a->second.stride ? a->second.stride : size;
  const std::uintmax_t start = v->second.offset + a->second.offset, span = stride * (corners - 1) + size;
  const std::string bytes = src->second.read(start, static_cast<std::size_t>(span));
  if (bytes.size() < span) fail(c.path, what + ": its indices reach past their buffer", "the file is corrupt: re-export it");
  for (std::uintmax_t i = 0; i < corners; ++i) {
    std::uint32_t value = 0;
    std::memcpy(&value, bytes.data() + i * stride, static_cast<std::size_t>(size));  // little-endian
    if (value >= positions)
      fail(c.path,
           what + ": index " + std::to_string(value) + " is out of range (" + std::to_string(positions) + " vertices)",
           "the file is corrupt: re-export it");
  }
}

/// Buffers, buffer views and accessors: every range inside what backs it (assimp 5.2.5 allocates
/// and copies by the counts; its glTF 1.0 importer checks none of them, only ai_asserts that are
/// compiled out), and the triangle count within the limits. The rule, in both versions:
/// `byteOffset + byteLength <= buffer bytes` for a view and `byteOffset + stride * (count - 1) +
/// elementSize <= view bytes` for an accessor. glTF 1.0 differs in where things live: the stride
/// is the accessor's `byteStride`, a view's `byteLength` may be left out (then it is
/// 0, as assimp takes it, so that nothing can be read through it), assimp also asserts
/// `count * stride <= view bytes`, and a missing componentType or type takes assimp's default
/// (BYTE, SCALAR).
void check_gltf_ranges(const GltfContext& c, const nlohmann::json& j, const std::map<std::string, std::uintmax_t>& buffer_bytes,
                       const std::map<std::string, BufferSource>& sources, bool v1) {
  struct View {
    std::uintmax_t bytes, stride;
    std::string buffer;
    std::uintmax_t offset;
  };
  struct Access {
    std::string view;
    std::uintmax_t offset, stride, comp, type;
  };
  std::map<std::string, Access> access;
  std::map<std::string, View> views;
  for (const auto& [key, item] : table_of(j, "bufferViews")) {
    const auto& view = *item;
    const std::string what = "bufferView " + key;
    if (!view.is_object()) fail(c.path, what + " is not an object", "re-export the file");
    const std::uintmax_t* buffer = find_in(buffer_bytes, ref_of(view, "buffer"));
    auto len = count_of(view, "byteLength");
    if (!buffer || (!len && !v1))
      fail(c.path, what + ": no valid 'buffer' reference or 'byteLength'", "the file is corrupt: re-export it");
    const std::uintmax_t off = count_of(view, "byteOffset").value_or(0);
    if (!len) len = 0;  // glTF 1.0's default, which assimp takes: then nothing may be read through it
    if (off > *buffer || *len > *buffer - off)
      fail(c.path,
           what + " (bytes " + std::to_string(off) + " + " + std::to_string(len.value_or(0)) +
               ") reaches past the end of buffer " + *ref_of(view, "buffer") + " (" + std::to_string(*buffer) + " bytes)",
           "the file is corrupt: re-export it");
    views[key] = View{*len, v1 ? 0 : count_of(view, "byteStride").value_or(0), *ref_of(view, "buffer"), off};
  }
  const auto max_faces = static_cast<std::uintmax_t>(std::max<std::int64_t>(c.limits.max_faces, 0));
  std::map<std::string, std::uintmax_t> counts;
  for (const auto& [key, item] : table_of(j, "accessors")) {
    const auto& acc = *item;
    const std::string what = "accessor " + key;
    if (!acc.is_object()) fail(c.path, what + " is not an object", "re-export the file");
    const auto count = count_of(acc, "count");
    if (!count) fail(c.path, what + ": no valid 'count'", "the file is corrupt: re-export it");
    if (*count > 3 * max_faces) check_counts(c.path, *count, 0, c.limits, what.c_str());  // names the limit
    counts[key] = *count;
    const auto view_ref = ref_of(acc, "bufferView");
    if (!view_ref) continue;  // all zeros (or sparse): nothing read from a buffer
    const View* view = find_in(views, view_ref);
    if (!view) fail(c.path, what + ": no bufferView " + quoted(*view_ref), "re-export the file");
    const std::uintmax_t comp = [&]() -> std::uintmax_t {
      switch (count_of(acc, "componentType").value_or(v1 ? 5120 : 0)) {
        case 5120: case 5121: return 1;
        case 5122: case 5123: return 2;
        case 5125: case 5126: return 4;
        default: return 0;
      }
    }();
    const std::string type = acc.contains("type") && acc["type"].is_string() ? acc["type"].get<std::string>()
                             : v1                                            ? "SCALAR"
                                                                             : "";
    static const std::pair<const char*, std::uintmax_t> types[] = {{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4},
                                                                   {"MAT2", 4},   {"MAT3", 9}, {"MAT4", 16}};
    std::uintmax_t n = 0;
    for (const auto& [name, k] : types)
      if (type == name) n = k;
    // glTF 1.0 requires both; assimp 5.2.5's importer crashes on some accessors without them
    // (found by fuzzing), so none is taken from a default.
    if (v1 && (!acc.contains("componentType") || !acc.contains("type")))
      fail(c.path, what + ": no 'componentType' or 'type' (both are required)", "the file is corrupt: re-export it");
    if (comp == 0 || n == 0) fail(c.path, what + ": unknown componentType or type", "the file is corrupt: re-export it");
    access[key] = Access{*view_ref, count_of(acc, "byteOffset").value_or(0), count_of(acc, "byteStride").value_or(0),
                         count_of(acc, "componentType").value_or(v1 ? 5120 : 0), n};
    if (*count == 0) continue;
    const std::uintmax_t elem = comp * n;
    const std::uintmax_t stride = std::max(v1 ? count_of(acc, "byteStride").value_or(0) : view->stride, elem);
    const long double need = static_cast<long double>(count_of(acc, "byteOffset").value_or(0)) +
                             static_cast<long double>(stride) * static_cast<long double>(*count - 1) + elem;
    // assimp's glTF 1.0 importer also ai_asserts (and aborts, in Debian's build) unless
    // count * stride <= the view's bytes, with its stride: byteStride, or the element size if 0.
    const std::uintmax_t v1_stride = count_of(acc, "byteStride").value_or(0);
    const long double v1_need = static_cast<long double>(v1_stride ? v1_stride : elem) * static_cast<long double>(*count);
    if (need > static_cast<long double>(view->bytes) || (v1 && v1_need > static_cast<long double>(view->bytes)))
      fail(c.path,
           what + " (" + std::to_string(*count) + " items) reads past the end of bufferView " + *view_ref + " (" +
               std::to_string(view->bytes) + " bytes)",
           "the file is corrupt: re-export it");
  }
  std::uintmax_t faces = 0, vertices = 0;
  for (const auto& [key, mesh] : table_of(j, "meshes")) {
    if (!mesh->is_object() || !mesh->contains("primitives") || !(*mesh)["primitives"].is_array()) continue;
    for (const auto& prim : (*mesh)["primitives"]) {
      if (!prim.is_object()) continue;
      const std::uintmax_t mode = count_of(prim, "mode").value_or(4);
      std::optional<std::string> pos;
      if (prim.contains("attributes") && prim["attributes"].is_object()) pos = ref_of(prim["attributes"], "POSITION");
      const auto idx = ref_of(prim, "indices");
      const auto corners = [&](const std::optional<std::string>& a) -> std::uintmax_t {
        const std::uintmax_t* n = find_in(counts, a);
        return n ? *n : 0;
      };
      const std::uintmax_t n = idx ? corners(idx) : corners(pos);
      vertices += corners(pos);
      if (v1) check_gltf1_primitive(c, key, mode, corners(pos), idx, n, access, views, sources);
      faces += mode == 4 ? n / 3 : (mode == 5 || mode == 6) ? (n > 2 ? n - 2 : 0) : 0;
    }
  }
  check_counts(c.path, vertices, faces, c.limits, "its glTF meshes");
}

/// Parses the glTF JSON before assimp (io.h): a cut or garbled JSON is refused with a clear
/// message; URIs must stay inside the file's folder; buffer, view and accessor ranges and the
/// triangle count are checked (glTF 2.0 and 1.0); and line-loop primitives are refused: assimp
/// 5.2.5 dereferences null in its LINE_LOOP code when the indices are out of range (SIGSEGV,
/// found by fuzzing), and lines are no surface anyway.
void check_gltf_json(const GltfContext& c, const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object())
    fail(c.path, "its glTF JSON does not parse (truncated or garbage)", "re-export the file");
  // glTF 1.0: objects keyed by id (and a version "1.x"); glTF 2.0: arrays.
  bool v1 = false;
  for (const char* key : {"buffers", "bufferViews", "accessors", "meshes"})
    v1 = v1 || (j.contains(key) && j[key].is_object());
  if (j.contains("asset") && j["asset"].is_object() && j["asset"].contains("version") && j["asset"]["version"].is_string())
    v1 = v1 || j["asset"]["version"].get<std::string>().rfind("1", 0) == 0;
  std::map<std::string, std::uintmax_t> buffer_bytes;
  std::map<std::string, BufferSource> sources;  // glTF 1.0 only (its index values are read)
  for (const char* key : {"buffers", "images", "shaders"}) {
    const bool buffers = std::strcmp(key, "buffers") == 0;
    const GltfTable list = table_of(j, key);
    for (std::size_t k = 0; k < list.size(); ++k) {
      const auto& [id, item] = list[k];
      const std::string what = std::string(key).substr(0, std::strlen(key) - 1) + " " + id;
      if (!item->is_object()) continue;  // assimp refuses it when it is used; a view using it is refused below
      std::optional<std::uintmax_t> have;
      const auto uri = item->find("uri");
      if (uri != item->end()) {
        if (!uri->is_string()) fail(c.path, what + ": its 'uri' is not a string", "re-export the file");
        have = check_uri(c, what, uri->get<std::string>());
      }
      if (!buffers) continue;
      // The binary body: glTF 2.0's BIN chunk is buffer 0 without a uri; glTF 1.0's
      // KHR_binary_glTF body is the buffer "binary_glTF" (assimp ignores its uri and length).
      const bool body = c.glb_bin && (v1 ? id == "binary_glTF" || id == "KHR_binary_glTF" : k == 0 && uri == item->end());
      if (body) {
        buffer_bytes[id] = *c.glb_bin;
        if (v1) sources[id] = BufferSource{{}, c.path, c.glb_bin_offset};
        continue;
      }
      const auto stated = count_of(*item, "byteLength");
      if (uri != item->end() && !have)
        fail(c.path, what + ": its file " + quoted(uri->get<std::string>()) + " is missing from the glTF's folder",
             "copy the .bin file next to the .gltf");
      if (stated && have && *stated > *have)
        fail(c.path,
             what + " claims " + std::to_string(*stated) + " bytes but its data holds " + std::to_string(*have),
             "the file is truncated or corrupt: re-export it");
      // What assimp reads: the stated length (at most what is there), else all of the data.
      buffer_bytes[id] = have ? stated.value_or(*have) : 0;
      if (v1 && have) {
        const std::string u = uri->get<std::string>();
        if (lower(u.substr(0, 5)) == "data:")
          sources[id] = BufferSource{data_uri_bytes(u), {}, 0};
        else
          sources[id] = BufferSource{{}, (c.folder / u).string(), 0};
      }
    }
  }
  // glTF 1.0 binary: the body buffer must be listed in "buffers" (KHR_binary_glTF requires it;
  // assimp 5.2.5 dereferences a null buffer when a view names an unlisted one: found by fuzzing),
  // so it is known only through the loop above.
  for (const auto& [key, mesh] : table_of(j, "meshes")) {
    if (!mesh->is_object() || !mesh->contains("primitives") || !(*mesh)["primitives"].is_array()) continue;
    for (const auto& prim : (*mesh)["primitives"])
      if (prim.is_object() && prim.contains("mode") && prim["mode"].is_number() && prim["mode"] == 2)
        fail(c.path, "has a line-loop primitive (mode 2), which assimp 5.2.5 cannot read safely",
             "remove line primitives from the file: only triangles are read");
  }
  check_gltf_ranges(c, j, buffer_bytes, sources, v1);
}

GltfContext gltf_context(const std::string& path, const InputLimits& limits) {
  return GltfContext{path, limits, resolved(fs::absolute(fs::path(path)).parent_path()), std::nullopt};
}

void check_glb(const std::string& path, std::uintmax_t size, const InputLimits& limits) {
  const std::string head = read_bytes(path, 0, 20);
  if (head.size() < 12 || head.compare(0, 4, "glTF") != 0) {
    fail(path, "no 'glTF' magic at the start (not a binary glTF)", "check the file or its extension");
  }
  std::uint32_t version = 0, length = 0;
  std::memcpy(&version, head.data() + 4, 4);
  std::memcpy(&length, head.data() + 8, 4);
  if (length > size)
    fail(path,
         "GLB header announces " + std::to_string(length) + " bytes but the file has " + std::to_string(size) +
             " (truncated)",
         "re-export the file");
  // glTF 2.0: chunk length, type "JSON"; glTF 1.0 binary: content length, content format 0.
  std::uint32_t json_length = 0, json_type = 0;
  if (head.size() == 20) {
    std::memcpy(&json_length, head.data() + 12, 4);
    std::memcpy(&json_type, head.data() + 16, 4);
  }
  const std::uint32_t want_type = version == 2 ? 0x4E4F534Au : 0u;
  if (head.size() < 20 || json_type != want_type || 20 + static_cast<std::uintmax_t>(json_length) > size)
    fail(path, "GLB without a complete JSON chunk after its header (truncated or corrupt)", "re-export the file");
  GltfContext c = gltf_context(path, limits);
  if (version == 2) {
    const std::string bin = read_bytes(path, 20 + static_cast<std::uintmax_t>(json_length), 8);
    std::uint32_t bin_length = 0;
    if (bin.size() == 8 && bin.compare(4, 4, std::string("BIN\0", 4)) == 0) {
      std::memcpy(&bin_length, bin.data(), 4);
      c.glb_bin = std::min<std::uintmax_t>(bin_length, size - 28 - json_length);
    } else {
      c.glb_bin = 0;
    }
  } else {
    c.glb_bin = size - 20 - json_length;  // glTF 1.0 binary: the body after the content
    c.glb_bin_offset = 20 + static_cast<std::uintmax_t>(json_length);
  }
  check_gltf_json(c, read_bytes(path, 20, json_length));
}

void check_gltf(const std::string& path, std::uintmax_t size, const InputLimits& limits) {
  const std::string head = read_bytes(path, 0, 4);
  if (head == "glTF") return check_glb(path, size, limits);  // binary content under .gltf: read as GLB
  check_gltf_json(gltf_context(path, limits), read_bytes(path, 0, static_cast<std::size_t>(size)));
}

/// OBJ has no counts: one pass over its lines counts `v` records and the triangles of the `f`
/// records (n - 2 for an n-gon), so that a huge file is refused before assimp parses it.
void check_obj_counts(const std::string& path, std::string_view text, const InputLimits& limits) {
  std::uintmax_t vertices = 0, faces = 0;
  for (std::size_t begin = 0; begin < text.size();) {
    const std::size_t end = std::min(text.find('\n', begin), text.size());
    const std::string_view line = text.substr(begin, end - begin);
    begin = end + 1;
    const std::size_t p = line.find_first_not_of(" \t");
    if (p == std::string_view::npos || p + 1 >= line.size() || (line[p + 1] != ' ' && line[p + 1] != '\t')) continue;
    if (line[p] == 'v') {
      ++vertices;
    } else if (line[p] == 'f') {
      std::uintmax_t corners = 0;
      bool in_token = false;
      for (std::size_t k = p + 1; k < line.size(); ++k) {
        const bool space = line[k] == ' ' || line[k] == '\t' || line[k] == '\r';
        corners += !space && !in_token;
        in_token = !space;
      }
      if (corners >= 3) faces += corners - 2;
    }
  }
  check_counts(path, vertices, faces, limits, "the OBJ file");
}

/// assimp falls back to sniffing the content with every importer when the one for the extension
/// refuses a file: a truncated PLY named .gltf then reached assimp's PLY loader and an ai_assert
/// abort() (found by fuzzing). Only the importers that claim the extension stay registered.
void keep_only_importers_for(Assimp::Importer& importer, const std::string& ext) {
  std::vector<Assimp::BaseImporter*> others;
  for (std::size_t i = 0; i < importer.GetImporterCount(); ++i) {
    const aiImporterDesc* desc = importer.GetImporterInfo(i);
    bool claims = false;
    if (desc && desc->mFileExtensions) {
      std::istringstream list(desc->mFileExtensions);
      std::string e;
      while (list >> e) claims |= lower(e) == ext;
    }
    if (!claims) others.push_back(importer.GetImporter(i));
  }
  // UnregisterLoader hands the importer back without deleting it.
  for (Assimp::BaseImporter* b : others)
    if (b && importer.UnregisterLoader(b) == AI_SUCCESS) delete b;
}

constexpr std::uintmax_t kMaxObjBytes = std::uintmax_t(1) << 30;  // read_obj_text: the copy

/// An OBJ's whole text, read once: its counts are checked on it and assimp parses it from
/// memory (read_with_assimp). Files over kMaxObjBytes are refused (the copy).
std::string read_obj_text(const std::string& path, std::uintmax_t size) {
  if (size > kMaxObjBytes)
    fail(path, "is " + std::to_string(size >> 20) + " MiB, over the " + std::to_string(kMaxObjBytes >> 20) +
                   " MiB read for OBJ files", "convert it to binary PLY, which is read without a copy");
  std::string text = read_bytes(path, 0, static_cast<std::size_t>(size));
  if (text.size() != size) throw IoError("mesh file '" + path + "': could not be read whole; check the file");
  return text;
}

/// `obj_text`: the OBJ's text (read_obj_text) for an OBJ, else null.
void read_with_assimp(const std::string& path, const std::string& ext, const std::string& format,
                      const InputLimits& limits, Soup& soup, std::string* obj_text) {
  Assimp::Importer importer;
  keep_only_importers_for(importer, ext);
  importer.SetIOHandler(new ConfinedIOSystem(path));  // the importer owns it
  // No material library is read: surftex does not use materials, and assimp 5.2.5's MTL parser
  // crashed on a hostile library next to the file (found by fuzzing an OBJ whose `mtllib` named
  // itself). Every "mtllib" in the text is defused ('#' for its 'm', which touches no vertex or
  // face record) and assimp reads the text from memory, so it opens no file at all.
  if (obj_text)
    for (std::size_t p = obj_text->find("mtllib"); p != std::string::npos; p = obj_text->find("mtllib", p + 6))
      (*obj_text)[p] = '#';
  const aiScene* scene = nullptr;
  try {
    // No aiProcess_Triangulate: on malformed meshes it hit an ai_assert that abort()s (Debian's
    // build keeps assertions); polygons are fan-triangulated below, as for PLY and OFF.
    if (obj_text)
      scene = importer.ReadFileFromMemory(obj_text->data(), obj_text->size(), aiProcess_ValidateDataStructure, "obj");
    else
      scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
  } catch (const std::exception& e) {
    fail(path, "assimp failed: " + one_line(e.what()), "check that the file is a valid " + format + " file");
  }
  if (!scene)
    fail(path, "cannot be read as " + format + " (assimp: " + one_line(importer.GetErrorString()) + ")",
         "check that the file is a valid " + format + " file, or re-export it");

  // Walk the node tree, applying each node's accumulated transform to its meshes.
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack;
  if (scene->mRootNode) stack.emplace_back(scene->mRootNode, scene->mRootNode->mTransformation);
  std::size_t visited = 0;
  bool any_mesh_placed = false;
  auto add_mesh = [&](const aiMesh* mesh, const aiMatrix4x4& m) {
    const std::size_t base = soup.positions.size();
    checked_index(path, base + mesh->mNumVertices, "vertices");
    check_counts(path, base + mesh->mNumVertices, soup.triangles.size() + mesh->mNumFaces, limits, "its meshes");
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = m * mesh->mVertices[v];
      soup.positions.emplace_back(p.x, p.y, p.z);
    }
    const bool mirrored = m.Determinant() < 0;  // a mirroring transform reverses orientation
    const aiVector3D* uv = mesh->HasTextureCoords(0) ? mesh->mTextureCoords[0] : nullptr;
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices < 3 || !face.mIndices) {
        ++soup.skipped;  // points and lines
        continue;
      }
      for (unsigned k = 0; k < face.mNumIndices; ++k)
        if (face.mIndices[k] >= mesh->mNumVertices)
          fail(path, "a face index is out of range", "the file is corrupt: re-export it");
      for (unsigned k = 1; k + 1 < face.mNumIndices; ++k) {
        std::array<Index, 3> t{static_cast<Index>(base + face.mIndices[0]), static_cast<Index>(base + face.mIndices[k]),
                               static_cast<Index>(base + face.mIndices[k + 1])};
        if (mirrored) std::swap(t[1], t[2]);
        soup.triangles.push_back(t);
        if (uv) {
          std::array<UV, 3> c;
          for (int i = 0; i < 3; ++i) {
            const aiVector3D& w = uv[t[i] - base];
            c[i] = {w.x, w.y};
          }
          soup.corner_uvs.push_back(c);
        }
      }
      if (face.mNumIndices > 3) check_counts(path, 0, soup.triangles.size(), limits, "its polygons");
    }
  };
  while (!stack.empty()) {
    auto [node, m] = stack.back();
    stack.pop_back();
    if (++visited > 1000000) fail(path, "more than a million scene nodes", "the file is corrupt or far too complex");
    for (unsigned k = 0; k < node->mNumMeshes; ++k)
      if (node->mMeshes[k] < scene->mNumMeshes) {
        add_mesh(scene->mMeshes[node->mMeshes[k]], m);
        any_mesh_placed = true;
      }
    for (unsigned c = 0; c < node->mNumChildren; ++c)
      if (node->mChildren[c]) stack.emplace_back(node->mChildren[c], m * node->mChildren[c]->mTransformation);
  }
  if (!any_mesh_placed)  // no node references a mesh: take them as they are
    for (unsigned k = 0; k < scene->mNumMeshes; ++k) add_mesh(scene->mMeshes[k], aiMatrix4x4());
}

}  // namespace

MeshData read_mesh_file(const std::string& path, MeshReadReport* report) {
  return read_mesh_file(path, InputLimits{}, report);
}

MeshData read_mesh_file(const std::string& path, const InputLimits& limits, MeshReadReport* report) {
  MeshReadReport local;
  MeshReadReport& r = report ? *report : local;
  r = MeshReadReport{};

  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw IoError("mesh file '" + path + "' does not exist; check the path");
  if (fs::is_directory(st)) throw IoError("mesh file '" + path + "' is a directory; give the path of a mesh file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw IoError("mesh file '" + path + "': cannot read its size (" + ec.message() + "); check the file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw IoError("mesh file '" + path + "': cannot be opened for reading; check its permissions");
  }

  const std::string ext = lower(fs::path(path).extension().string());
  static const char* known[] = {".obj", ".ply", ".off", ".stl", ".gltf", ".glb"};
  if (std::none_of(std::begin(known), std::end(known), [&](const char* k) { return ext == k; }))
    fail(path, "unknown extension '" + ext + "'", "use .obj, .ply, .off, .stl, .gltf or .glb");
  r.format = ext.substr(1);
  if (size == 0) fail(path, "the file is empty", "re-export it");

  Soup soup;
  if (r.format == "ply") {
    read_ply(path, size, limits, soup);
  } else if (r.format == "off") {
    read_off(path, size, limits, soup);
  } else {
    std::string obj_text;
    if (r.format == "obj") {
      check_obj_tail(path, size);
      obj_text = read_obj_text(path, size);
      check_obj_counts(path, obj_text, limits);
    }
    if (r.format == "stl") check_stl(path, size, limits);
    if (r.format == "glb") check_glb(path, size, limits);
    if (r.format == "gltf") check_gltf(path, size, limits);
    static const std::pair<const char*, const char*> names[] = {
        {"obj", "Wavefront OBJ"}, {"stl", "STL"}, {"gltf", "glTF"}, {"glb", "GLB"}};
    std::string name = r.format;
    for (const auto& [k, v] : names)
      if (r.format == k) name = v;
    read_with_assimp(path, ext.substr(1), name, limits, soup, r.format == "obj" ? &obj_text : nullptr);
  }
  check_counts(path, soup.positions.size(), soup.triangles.size(), limits, "the file");

  for (std::size_t v = 0; v < soup.positions.size(); ++v) {
    const Vec3& p = soup.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      fail(path,
           "vertex " + std::to_string(v) + " has a NaN or infinite coordinate (or, in OBJ, STL and glTF, one beyond " +
               "+-3.4e38: their reader holds 32-bit floats)",
           "fix or rescale the model");
    // Any unit works inside (mesh/units.h), but the outputs (PLY, GLB) store 32-bit floats.
    if (std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}) > kMaxCoordinate)
      fail(path,
           "vertex " + std::to_string(v) + " has a coordinate beyond +-1e38, which the outputs' 32-bit floats cannot hold",
           "rescale the model (any unit up to that works)");
  }
  if (!soup.positions.empty()) {
    double lo = soup.positions[0].x, hi = lo, extent = 0;
    for (int axis = 0; axis < 3; ++axis) {
      auto coord = [axis](const Vec3& p) { return axis == 0 ? p.x : axis == 1 ? p.y : p.z; };
      lo = hi = coord(soup.positions[0]);
      for (const Vec3& p : soup.positions) lo = std::min(lo, coord(p)), hi = std::max(hi, coord(p));
      extent = std::max(extent, hi - lo);
    }
    char across[32];
    std::snprintf(across, sizeof across, "%.3g", extent);
    if (extent > 0 && extent < kMinExtent)
      fail(path, "the mesh is only " + std::string(across) + " units across, below 1e-30 (32-bit floats lose it)",
           "rescale the model (any unit above that works)");
  }
  if (soup.triangles.empty())
    fail(path, "no triangles (" + std::to_string(soup.positions.size()) + " vertices, no faces)",
         "the file must hold a surface, not only points or lines");
  if (soup.skipped > 0)
    r.warnings.push_back("ignored " + std::to_string(soup.skipped) + " points, lines or faces with fewer than 3 vertices");

  MeshData data;
  data.mesh.positions = std::move(soup.positions);
  data.mesh.faces = std::move(soup.triangles);
  data.face_colours = std::move(soup.colours);
  // (A mesh without UVs among meshes with them leaves fewer UV triples than triangles.)
  if (soup.corner_uvs.size() == data.mesh.faces.size()) {
    data.corner_uvs = std::move(soup.corner_uvs);
  } else if (!soup.corner_uvs.empty()) {
    r.warnings.push_back("ignored the texture coordinates: only some of the file's meshes have them");
  }
  r.raw_vertices = checked_index(path, data.mesh.positions.size(), "vertices");
  r.raw_faces = checked_index(path, data.mesh.faces.size(), "faces");
  r.welded_vertices = weld_duplicate_vertices(data.mesh);
  return data;
}

MeshData load_mesh_data(const std::string& path, const MeshReadOptions& options, MeshReadReport* report) {
  MeshReadReport local;
  MeshReadReport& r = report ? *report : local;
  MeshData data = read_mesh_file(path, options.limits, &r);
  try {
    const TriMesh raw = data.corner_uvs.empty() ? TriMesh{} : data.mesh;  // for carry_corner_uvs
    repair_mesh(data.mesh, &data.face_colours, options, &r);
    if (!data.corner_uvs.empty()) data.corner_uvs = carry_corner_uvs(raw, data.corner_uvs, data.mesh);
    Connectivity check(data.mesh);  // the contract of the result; throws if repair missed a case
  } catch (const TopologyError& e) {
    throw TopologyError("mesh file '" + path + "': " + e.what());
  }
  return data;
}

TriMesh load_mesh(const std::string& path, const MeshReadOptions& options, MeshReadReport* report) {
  return load_mesh_data(path, options, report).mesh;
}

}  // namespace surftex
