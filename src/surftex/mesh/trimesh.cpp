#include "surftex/mesh/trimesh.h"

#include <algorithm>
#include <string>
#include <vector>

#include "surftex/core/error.h"

namespace surftex {

Connectivity::Connectivity(const TriMesh& mesh) {
  const Index nf = mesh.num_faces();
  source_.resize(static_cast<std::size_t>(nf) * 3);
  for (Index f = 0; f < nf; ++f)
    for (int i = 0; i < 3; ++i) {
      const Index v = mesh.faces[f][i];
      if (v < 0 || v >= mesh.num_vertices())
        throw TopologyError("face " + std::to_string(f) + " has vertex index " + std::to_string(v) +
                            " out of range (mesh has " + std::to_string(mesh.num_vertices()) + " vertices)");
      source_[3 * f + i] = v;
    }
  opposite_.assign(static_cast<std::size_t>(nf) * 3, kNone);
  vertex_he_.assign(mesh.num_vertices(), kNone);
  // Halfedge h = 3 f + i runs from source_[h] to target(h). The outgoing halfedges of every
  // vertex, sorted by target and then index (a counting sort by source, then each vertex's own
  // few; a hash map of the directed edges spent seconds on a million faces, and sorting keeps a
  // vertex of very high valence, such as a fan's centre, from costing its valence squared): a
  // repeat of a directed edge sits next to its first use in its source's list, a halfedge's
  // twin is the one in its target's list that runs back.
  const Index nh = 3 * nf;
  const auto target = [&](Index h) { return source_[he_next(h)]; };
  std::vector<Index> first(static_cast<std::size_t>(mesh.num_vertices()) + 1, 0), out(static_cast<std::size_t>(nh));
  for (Index h = 0; h < nh; ++h) ++first[source_[h] + 1];
  for (Index v = 0; v < mesh.num_vertices(); ++v) first[v + 1] += first[v];
  {
    std::vector<Index> fill(first.begin(), first.end() - 1);
    for (Index h = 0; h < nh; ++h) out[fill[source_[h]]++] = h;
  }
  const auto by_target = [&](Index x, Index y) { return target(x) < target(y) || (target(x) == target(y) && x < y); };
  for (Index v = 0; v < mesh.num_vertices(); ++v) std::sort(out.begin() + first[v], out.begin() + first[v + 1], by_target);
  // The first halfedge in face order that is degenerate or repeats an earlier directed edge
  // is the one reported (as the hash map's insertion in that order found it).
  Index bad = nh;
  bool degenerate = false;
  for (Index h = 0; h < nh; ++h)
    if (source_[h] == target(h)) {
      bad = h;
      degenerate = true;
      break;
    }
  for (Index v = 0; v < mesh.num_vertices(); ++v)
    for (Index i = first[v] + 1; i < first[v + 1]; ++i) {
      const Index h = out[i];
      if (target(out[i - 1]) == target(h) && source_[h] != target(h) && h < bad) {
        bad = h;
        degenerate = false;
      }
    }
  if (bad < nh) {
    const Index f = bad / 3;
    if (degenerate) throw TopologyError("face " + std::to_string(f) + " is degenerate (repeated vertex)");
    throw TopologyError("edge " + std::to_string(source_[bad]) + "-" + std::to_string(target(bad)) +
                        " is used twice in the same direction (non-manifold or inconsistent orientation)");
  }
  for (Index h = 0; h < nh; ++h) {
    const Index a = source_[h], b = target(h);
    const auto end = out.begin() + first[b + 1];
    const auto it = std::lower_bound(out.begin() + first[b], end, a, [&](Index x, Index value) { return target(x) < value; });
    if (it != end && target(*it) == a) opposite_[h] = *it;
  }
  num_edges_ = 0;
  num_boundary_edges_ = 0;
  for (Index h = 0; h < static_cast<Index>(opposite_.size()); ++h) {
    if (opposite_[h] == kNone) {
      ++num_edges_;
      ++num_boundary_edges_;
    } else if (h < opposite_[h]) {
      ++num_edges_;
    }
  }
  // Vertex halfedges: at a boundary vertex, the outgoing halfedge that is itself a boundary
  // (its face has no clockwise neighbour around the vertex, so it starts the CCW fan).
  for (Index h = 0; h < static_cast<Index>(opposite_.size()); ++h) {
    const Index v = source(h);
    if (vertex_he_[v] == kNone || opposite_[h] == kNone) vertex_he_[v] = h;
  }
  // Check that every vertex has a single fan (manifold vertex): walking around it from its
  // halfedge must reach every outgoing halfedge.
  std::vector<int> outgoing(mesh.num_vertices(), 0);
  for (Index h = 0; h < static_cast<Index>(opposite_.size()); ++h) ++outgoing[source(h)];
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    if (vertex_he_[v] == kNone) continue;
    int seen = 0;
    Index h = vertex_he_[v];
    do {
      ++seen;
      const Index o = opposite_[he_prev(h)];  // rotate counter-clockwise around v
      if (o == kNone) break;
      h = o;
    } while (h != vertex_he_[v] && seen <= outgoing[v]);
    if (seen != outgoing[v])
      throw TopologyError("vertex " + std::to_string(v) + " is non-manifold (its faces form " +
                          "more than one fan)");
  }
}

int Connectivity::valence(Index v) const {
  const Index start = vertex_he_[v];
  if (start == kNone) return 0;
  int n = 0;
  Index h = start;
  do {
    ++n;
    const Index o = opposite_[he_prev(h)];
    if (o == kNone) return n + 1;  // boundary fan: one more edge than faces
    h = o;
  } while (h != start);
  return n;
}

bool Connectivity::is_boundary_vertex(Index v) const {
  const Index h = vertex_he_[v];
  return h != kNone && opposite_[h] == kNone;
}

Index Connectivity::num_boundary_loops() const {
  std::vector<char> seen(opposite_.size(), 0);
  Index loops = 0;
  for (Index h = 0; h < static_cast<Index>(opposite_.size()); ++h) {
    if (opposite_[h] != kNone || seen[h]) continue;
    ++loops;
    // Follow the boundary: from boundary halfedge h (a->b), the next boundary halfedge starts
    // at b; rotate clockwise around b until the boundary is met.
    Index cur = h;
    while (!seen[cur]) {
      seen[cur] = 1;
      Index g = he_next(cur);  // leaves b inside the same face
      while (opposite_[g] != kNone) g = he_next(opposite_[g]);
      cur = g;
    }
  }
  return loops;
}

std::vector<Index> Connectivity::face_components(Index* count) const {
  const Index nf = static_cast<Index>(opposite_.size() / 3);
  std::vector<Index> label(nf, kNone);
  Index n = 0;
  std::vector<Index> stack;
  for (Index f = 0; f < nf; ++f) {
    if (label[f] != kNone) continue;
    label[f] = n;
    stack.push_back(f);
    while (!stack.empty()) {
      const Index g = stack.back();
      stack.pop_back();
      for (int i = 0; i < 3; ++i) {
        const Index o = across(3 * g + i);
        if (o != kNone && label[o] == kNone) {
          label[o] = n;
          stack.push_back(o);
        }
      }
    }
    ++n;
  }
  if (count) *count = n;
  return label;
}

void bounding_box(const TriMesh& m, Vec3& lo, Vec3& hi) {
  lo = hi = m.positions.empty() ? Vec3{} : m.positions[0];
  for (const Vec3& p : m.positions) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
}

Vec3 face_centroid(const TriMesh& m, Index f) {
  const auto& t = m.faces[f];
  return (m.positions[t[0]] + m.positions[t[1]] + m.positions[t[2]]) / 3.0;
}

double face_area(const TriMesh& m, Index f) {
  const auto& t = m.faces[f];
  return 0.5 * norm(cross(m.positions[t[1]] - m.positions[t[0]], m.positions[t[2]] - m.positions[t[0]]));
}

Vec3 face_normal(const TriMesh& m, Index f) {
  const auto& t = m.faces[f];
  return normalized(cross(m.positions[t[1]] - m.positions[t[0]], m.positions[t[2]] - m.positions[t[0]]));
}

bool is_crease_edge(const TriMesh& m, Index h, Index o, double cos_angle) {
  const Vec3 a = face_normal(m, he_face(h)), b = face_normal(m, he_face(o));
  return norm(a) > 0 && norm(b) > 0 && dot(a, b) < cos_angle;
}

Topology topology(const TriMesh& m, const Connectivity& c) {
  Topology t;
  Index used = 0;
  for (Index v = 0; v < m.num_vertices(); ++v) used += c.vertex_halfedge(v) != kNone;
  t.vertices = used;
  t.faces = m.num_faces();
  t.edges = c.num_edges();
  c.face_components(&t.components);
  t.boundary_loops = c.num_boundary_loops();
  t.euler = t.vertices - t.edges + t.faces;
  t.genus = (2 * t.components - t.euler - t.boundary_loops) / 2;
  return t;
}

}  // namespace surftex
