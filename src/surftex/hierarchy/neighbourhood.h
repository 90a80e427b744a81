// Ordered face neighbourhoods (paper section 5.1, Figure 6).
//
// The one-distant neighbours of a face are the faces that share at least a vertex with it
// (12 on a regular grid); the two-distant ones the next ring (24 more). A neighbourhood of 3p
// faces is ordered {a_1..a_p, b_1..b_p, c_1..c_p}: a_1, b_1, c_1 are the faces across the
// face's halfedges 0, 1, 2 (counter-clockwise, where the paper draws them clockwise: only the
// convention, the same on both sides), and sector b is sector a turned by 120 degrees about the
// face, so a rotation of the neighbourhood by 120 degrees is a shift by one sector.
//
// Each of the p positions of sector a is a fixed walk of "opposite / next / prev" halfedge
// steps from the face's halfedge 0; sectors b and c are the same walks from halfedges 1 and 2
// (docs/method.md "Neighbourhoods"). The walks are derived once from a regular planar grid. On a
// regular patch this is exact; at an irregular vertex it produces the gaps and overlaps the
// paper ignores; a walk that has to cross a boundary marks the position missing (kNone).
#pragma once

#include <cstdint>
#include <vector>

#include "surftex/hierarchy/face_hierarchy.h"

namespace surftex {

enum class Step : std::uint8_t { kOpposite, kNext, kPrev };

struct Stencil {
  int size = 0;        ///< 3p
  int per_sector = 0;  ///< p
  /// walks[q] for q in [0, p): the steps from halfedge s to position q of sector s.
  std::vector<std::vector<Step>> walks;
};

/// The stencil of 12 one-distant, 36 one- and two-distant, or 72 faces of three rings (size
/// must be 12, 36 or 72; 72 is beyond the paper: larger elements at the coarse levels).
const Stencil& stencil(int size);

/// Neighbourhoods of every face of one level: faces(f)[s * p + q], kNone where missing.
struct Neighbourhoods {
  int size = 0;
  std::vector<Index> table;

  const Index* of(Index f) const { return table.data() + static_cast<std::size_t>(f) * size; }
  bool complete(Index f) const;
  Index num_faces() const { return size ? static_cast<Index>(table.size() / size) : 0; }
};

Neighbourhoods build_neighbourhoods(const Connectivity& conn, Index num_faces, int size);

/// Applies one walk from halfedge h; returns the halfedge reached, or kNone.
Index walk(const Connectivity& conn, Index h, const std::vector<Step>& steps);

}  // namespace surftex
