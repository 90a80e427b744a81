#include "surftex/mesh/repair.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <unordered_map>
#include <utility>

#include "surftex/core/error.h"

namespace surftex {

namespace {

using Colours = std::vector<std::array<std::uint8_t, 3>>;

std::string pos_str(const Vec3& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", p.x, p.y, p.z);
  return buf;
}

std::uint64_t undirected_key(Index a, Index b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

Index source_of(const TriMesh& m, Index h) { return m.faces[he_face(h)][h % 3]; }

/// Halfedges sorted by undirected edge; group g is rec[start[g]] .. rec[start[g + 1] - 1].
struct EdgeGroups {
  std::vector<std::pair<std::uint64_t, Index>> rec;
  std::vector<std::size_t> start;
  std::size_t count() const { return start.size() - 1; }
  std::size_t size(std::size_t g) const { return start[g + 1] - start[g]; }
  Index he(std::size_t g, std::size_t k) const { return rec[start[g] + k].second; }
};

EdgeGroups group_edges(const TriMesh& m) {
  EdgeGroups g;
  g.rec.reserve(static_cast<std::size_t>(m.num_faces()) * 3);
  for (Index f = 0; f < m.num_faces(); ++f)
    for (int i = 0; i < 3; ++i)
      g.rec.emplace_back(undirected_key(m.faces[f][i], m.faces[f][(i + 1) % 3]), 3 * f + i);
  std::sort(g.rec.begin(), g.rec.end());
  for (std::size_t k = 0; k < g.rec.size(); ++k)
    if (k == 0 || g.rec[k].first != g.rec[k - 1].first) g.start.push_back(k);
  g.start.push_back(g.rec.size());
  return g;
}

Vec3 edge_midpoint(const TriMesh& m, Index h) {
  return (m.positions[source_of(m, h)] + m.positions[source_of(m, he_next(h))]) * 0.5;
}

struct UnionFind {
  std::vector<Index> parent;
  explicit UnionFind(std::size_t n) : parent(n) {
    for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<Index>(i);
  }
  Index find(Index x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(Index a, Index b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

/// Keeps faces (and their colours) with keep[f] != 0, in order. Returns how many were dropped.
Index filter_faces(TriMesh& m, Colours* colours, const std::vector<char>& keep) {
  std::size_t out = 0;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    if (!keep[f]) continue;
    m.faces[out] = m.faces[f];
    if (colours) (*colours)[out] = (*colours)[f];
    ++out;
  }
  const Index dropped = static_cast<Index>(m.faces.size() - out);
  m.faces.resize(out);
  if (colours) colours->resize(out);
  return dropped;
}

Index drop_degenerate_faces(TriMesh& m, Colours* colours) {
  std::vector<char> keep(m.faces.size(), 1);
  for (Index f = 0; f < m.num_faces(); ++f) {
    const auto& t = m.faces[f];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      keep[f] = 0;
      continue;
    }
    const Vec3 &a = m.positions[t[0]], &b = m.positions[t[1]], &c = m.positions[t[2]];
    const double twice_area = norm(cross(b - a, c - a));
    const double longest2 = std::max({dot(b - a, b - a), dot(c - b, c - b), dot(a - c, a - c)});
    // Zero area relative to the face's own size: sin(angle) below 1e-12 is rounding noise.
    if (!(twice_area > 1e-12 * longest2)) keep[f] = 0;
  }
  return filter_faces(m, colours, keep);
}

Index drop_duplicate_faces(TriMesh& m, Colours* colours) {
  std::vector<std::pair<std::array<Index, 3>, Index>> sorted(m.faces.size());
  for (Index f = 0; f < m.num_faces(); ++f) {
    auto t = m.faces[f];
    std::sort(t.begin(), t.end());
    sorted[f] = {t, f};
  }
  std::sort(sorted.begin(), sorted.end());
  std::vector<char> keep(m.faces.size(), 1);
  for (std::size_t k = 1; k < sorted.size(); ++k)
    if (sorted[k].first == sorted[k - 1].first) keep[sorted[k].second] = 0;
  return filter_faces(m, colours, keep);
}

/// Step 3: glue faces pairwise along edges, then give every fan of every vertex its own vertex.
void split_nonmanifold(TriMesh& m, const MeshReadOptions& options, MeshReadReport* report) {
  const EdgeGroups groups = group_edges(m);
  const std::size_t nc = m.faces.size() * 3;  // corner 3f+i sits at faces[f][i]
  UnionFind fans(nc);
  auto glue = [&](Index h1, Index h2) {
    const Index a = source_of(m, h1);
    const bool same_direction = source_of(m, h2) == a;
    fans.unite(h1, same_direction ? h2 : he_next(h2));
    fans.unite(he_next(h1), same_direction ? he_next(h2) : h2);
  };
  // Corner of the face of h at vertex v (v is an end of h).
  auto corner_at = [&](Index h, Index v) { return source_of(m, h) == v ? h : he_next(h); };
  std::vector<char> on_nonmanifold_edge(m.positions.size(), 0);
  std::vector<std::size_t> nonmanifold;
  for (std::size_t g = 0; g < groups.count(); ++g) {
    if (groups.size(g) == 2) glue(groups.he(g, 0), groups.he(g, 1));
    if (groups.size(g) > 2) nonmanifold.push_back(g);
  }
  const Index nm_edges = static_cast<Index>(nonmanifold.size());
  const Vec3 nm_edge_at = nonmanifold.empty() ? Vec3{} : edge_midpoint(m, groups.he(nonmanifold[0], 0));
  // On an edge with more than two faces, keep glued the pairs that cross it in opposite
  // directions: first those already in one fan through manifold edges (the two sides of one
  // sheet, e.g. two closed parts sharing an edge), then any; the others are detached.
  for (std::size_t g : nonmanifold) {
    const std::size_t n = groups.size(g);
    const Index a = source_of(m, groups.he(g, 0)), b = source_of(m, he_next(groups.he(g, 0)));
    on_nonmanifold_edge[a] = on_nonmanifold_edge[b] = 1;
    std::vector<char> paired(n, 0);
    bool any = false;
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t i = 0; i < n; ++i) {
        if (paired[i]) continue;
        const Index hi = groups.he(g, i);
        for (std::size_t j = i + 1; j < n; ++j) {
          const Index hj = groups.he(g, j);
          if (paired[j] || source_of(m, hi) == source_of(m, hj)) continue;
          const bool same_fan = fans.find(corner_at(hi, a)) == fans.find(corner_at(hj, a)) ||
                                fans.find(corner_at(hi, b)) == fans.find(corner_at(hj, b));
          if (pass == 0 && !same_fan) continue;
          glue(hi, hj);
          paired[i] = paired[j] = 1;
          any = true;
          break;
        }
      }
    if (!any) glue(groups.he(g, 0), groups.he(g, 1));
  }

  // One vertex per fan: the first fan met (in face order) keeps the original index.
  const Index nv = m.num_vertices();
  std::vector<Index> fan_vertex(nc, kNone);
  std::vector<Index> fan_count(nv, 0);
  std::vector<std::array<Index, 3>> faces = m.faces;
  std::vector<Vec3> extra;
  for (std::size_t c = 0; c < nc; ++c) {
    const Index r = fans.find(static_cast<Index>(c));
    const Index v = m.faces[c / 3][c % 3];
    if (fan_vertex[r] == kNone) {
      if (fan_count[v]++ == 0) {
        fan_vertex[r] = v;
      } else {
        fan_vertex[r] = nv + static_cast<Index>(extra.size());
        extra.push_back(m.positions[v]);
      }
    }
    faces[c / 3][c % 3] = fan_vertex[r];
  }
  Index nm_vertices = 0;
  Vec3 nm_vertex_at;
  for (Index v = 0; v < nv; ++v)
    if (fan_count[v] > 1 && !on_nonmanifold_edge[v] && nm_vertices++ == 0) nm_vertex_at = m.positions[v];

  if (!options.repair_nonmanifold && (nm_edges > 0 || nm_vertices > 0)) {
    throw TopologyError(std::to_string(nm_edges) + " non-manifold edges (more than two faces)" +
                        (nm_edges ? ", first at " + pos_str(nm_edge_at) : std::string()) + ", and " +
                        std::to_string(nm_vertices) + " non-manifold vertices" +
                        (nm_vertices ? ", first at " + pos_str(nm_vertex_at) : std::string()) +
                        "; allow repair (repair_nonmanifold) or fix the mesh in a modeller");
  }
  m.faces = std::move(faces);
  m.positions.insert(m.positions.end(), extra.begin(), extra.end());
  if (report) {
    report->nonmanifold_edges_split = nm_edges;
    report->nonmanifold_vertices_split = nm_vertices;
    if (nm_edges || nm_vertices)
      report->warnings.push_back("split " + std::to_string(nm_edges) + " non-manifold edges and " +
                                 std::to_string(nm_vertices) + " non-manifold vertices (" +
                                 std::to_string(extra.size()) + " vertices duplicated)");
  }

  // A fan that meets the same edge twice keeps the edge non-manifold: that cannot be split here.
  const EdgeGroups after = group_edges(m);
  Index left = 0;
  Vec3 left_at;
  for (std::size_t g = 0; g < after.count(); ++g)
    if (after.size(g) > 2 && left++ == 0) left_at = edge_midpoint(m, after.he(g, 0));
  if (left > 0)
    throw TopologyError(std::to_string(left) + " edges keep more than two faces after splitting (first at " +
                        pos_str(left_at) + "): the surface folds onto itself there; fix the mesh in a modeller");
}

/// Step 4 and 5: orientation per component, outward closed components, small components.
void orient_and_filter(TriMesh& m, Colours* colours, const MeshReadOptions& options, MeshReadReport* report) {
  const Index nf = m.num_faces();
  const EdgeGroups groups = group_edges(m);
  std::vector<Index> across(static_cast<std::size_t>(nf) * 3, kNone);
  for (std::size_t g = 0; g < groups.count(); ++g)
    if (groups.size(g) == 2) {
      across[groups.he(g, 0)] = groups.he(g, 1);
      across[groups.he(g, 1)] = groups.he(g, 0);
    }

  std::vector<signed char> flip(nf, -1);
  std::vector<Index> comp(nf, kNone);
  std::vector<Index> comp_size;
  Index conflicts = 0;
  Vec3 conflict_at;
  std::vector<Index> queue;
  for (Index seed = 0; seed < nf; ++seed) {
    if (comp[seed] != kNone) continue;
    const Index c = static_cast<Index>(comp_size.size());
    comp_size.push_back(0);
    queue.assign(1, seed);
    comp[seed] = c;
    flip[seed] = 0;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const Index f = queue[q];
      ++comp_size[c];
      for (int i = 0; i < 3; ++i) {
        const Index h = 3 * f + i, o = across[h];
        if (o == kNone) continue;
        const Index g = he_face(o);
        // Consistent neighbours traverse the shared edge in opposite directions.
        const signed char want = static_cast<signed char>(flip[f] ^ (source_of(m, h) == source_of(m, o)));
        if (flip[g] == -1) {
          flip[g] = want;
          comp[g] = c;
          queue.push_back(g);
        } else if (flip[g] != want && conflicts++ == 0) {
          conflict_at = edge_midpoint(m, h);
        }
      }
    }
  }
  if (conflicts > 0)
    throw TopologyError("a component is non-orientable (" + std::to_string(conflicts) +
                        " edges with no consistent orientation, first at " + pos_str(conflict_at) +
                        "); the method needs an orientable surface: cut it open in a modeller");

  const std::size_t ncomp = comp_size.size();
  // Flip the smaller side of each component, then turn closed components outward.
  std::vector<Index> flipped(ncomp, 0);
  for (Index f = 0; f < nf; ++f) flipped[comp[f]] += flip[f];
  std::vector<char> invert(ncomp, 0), closed(ncomp, 1);
  for (std::size_t c = 0; c < ncomp; ++c) invert[c] = 2 * flipped[c] > comp_size[c];
  for (Index f = 0; f < nf; ++f) {
    if (invert[comp[f]]) flip[f] ^= 1;
    if (flip[f]) std::swap(m.faces[f][1], m.faces[f][2]);
    for (int i = 0; i < 3; ++i)
      if (across[3 * f + i] == kNone) closed[comp[f]] = 0;
  }
  std::vector<double> volume(ncomp, 0.0);
  std::vector<Index> anchor(ncomp, kNone);
  for (Index f = 0; f < nf; ++f) {
    const Index c = comp[f];
    if (!closed[c]) continue;
    if (anchor[c] == kNone) anchor[c] = m.faces[f][0];
    const Vec3& o = m.positions[anchor[c]];  // relative coordinates: less cancellation
    const auto& t = m.faces[f];
    volume[c] += dot(m.positions[t[0]] - o, cross(m.positions[t[1]] - o, m.positions[t[2]] - o));
  }
  for (Index f = 0; f < nf; ++f)
    if (closed[comp[f]] && volume[comp[f]] < 0) {
      flip[f] ^= 1;
      std::swap(m.faces[f][1], m.faces[f][2]);
    }
  if (report) {
    report->flipped_faces = 0;
    for (Index f = 0; f < nf; ++f) report->flipped_faces += flip[f];
  }

  if (options.drop_components_below > 0 && ncomp > 1) {
    const double threshold = options.drop_components_below * nf;
    std::vector<char> keep_comp(ncomp, 1), keep(nf, 1);
    Index dropped = 0;
    for (std::size_t c = 0; c < ncomp; ++c)
      if (comp_size[c] < threshold) {
        keep_comp[c] = 0;
        ++dropped;
      }
    for (Index f = 0; f < nf; ++f) keep[f] = keep_comp[comp[f]];
    filter_faces(m, colours, keep);
    if (report) report->small_components_dropped = dropped;
  }
}

}  // namespace

Index weld_duplicate_vertices(TriMesh& mesh) {
  struct Key {
    std::uint64_t x, y, z;
    bool operator==(const Key&) const = default;
  };
  struct Hash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
      h ^= k.y + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
      h ^= k.z + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
      return static_cast<std::size_t>(h);
    }
  };
  auto bits = [](double d) {
    if (d == 0) d = 0;  // -0 and +0 weld
    std::uint64_t u;
    std::memcpy(&u, &d, sizeof u);
    return u;
  };
  std::unordered_map<Key, Index, Hash> first;
  first.reserve(mesh.positions.size());
  std::vector<Index> remap(mesh.positions.size());
  std::vector<Vec3> kept;
  kept.reserve(mesh.positions.size());
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const Vec3& p = mesh.positions[v];
    auto [it, inserted] = first.emplace(Key{bits(p.x), bits(p.y), bits(p.z)}, static_cast<Index>(kept.size()));
    if (inserted) kept.push_back(p);
    remap[v] = it->second;
  }
  const Index merged = static_cast<Index>(mesh.positions.size() - kept.size());
  for (auto& t : mesh.faces)
    for (Index& v : t) v = remap[v];
  mesh.positions = std::move(kept);
  return merged;
}

Index remove_unreferenced_vertices(TriMesh& mesh) {
  std::vector<Index> remap(mesh.positions.size(), kNone);
  for (const auto& t : mesh.faces)
    for (Index v : t) remap[v] = 0;
  Index next = 0;
  for (std::size_t v = 0; v < remap.size(); ++v)
    if (remap[v] != kNone) {
      mesh.positions[next] = mesh.positions[v];
      remap[v] = next++;
    }
  const Index removed = static_cast<Index>(mesh.positions.size()) - next;
  mesh.positions.resize(next);
  for (auto& t : mesh.faces)
    for (Index& v : t) v = remap[v];
  return removed;
}

void repair_mesh(TriMesh& mesh, Colours* face_colours, const MeshReadOptions& options, MeshReadReport* report) {
  if (!(options.drop_components_below >= 0 && options.drop_components_below < 1))
    throw InvalidArgument("drop_components_below is " + std::to_string(options.drop_components_below) +
                          "; it must be a fraction of all faces in [0, 1)");
  if (face_colours && face_colours->empty()) face_colours = nullptr;
  if (face_colours && face_colours->size() != mesh.faces.size())
    throw InvalidArgument("repair_mesh: " + std::to_string(face_colours->size()) + " face colours for " +
                          std::to_string(mesh.faces.size()) + " faces; pass one colour per face or none");
  for (const auto& t : mesh.faces)
    for (Index v : t)
      if (v < 0 || v >= mesh.num_vertices())
        throw InvalidArgument("repair_mesh: vertex index " + std::to_string(v) + " out of range (" +
                              std::to_string(mesh.num_vertices()) + " vertices)");

  const Index degenerate = drop_degenerate_faces(mesh, face_colours);
  const Index duplicate = drop_duplicate_faces(mesh, face_colours);
  if (report) {
    report->degenerate_faces = degenerate;
    report->duplicate_faces = duplicate;
  }
  if (mesh.faces.empty())
    throw TopologyError("no faces left after dropping " + std::to_string(degenerate) + " degenerate and " +
                        std::to_string(duplicate) + " duplicate faces; the file holds no surface");
  split_nonmanifold(mesh, options, report);
  orient_and_filter(mesh, face_colours, options, report);
  remove_unreferenced_vertices(mesh);
  if (mesh.faces.empty())
    throw TopologyError("no faces left after dropping small components; lower drop_components_below");
}

}  // namespace surftex
