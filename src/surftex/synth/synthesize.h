// Coarse-to-fine texture synthesis on a face hierarchy (paper section 5, Algorithms 1 and 2,
// as paper-notes.md fixes them).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "surftex/exemplar/exemplar.h"
#include "surftex/synth/search.h"

namespace surftex {

enum class Method {
  kPaper,  ///< inverse-Laplacian initialisation + one pass of count-penalised matching
};
Method parse_method(const std::string& name);
std::string to_string(Method m);

struct ProgressEvent {
  int level = 0, levels = 0;
  std::int64_t done = 0, total = 0;  ///< faces matched at this level so far / in all
  int pass = 0, passes = 0;
};
using ProgressCallback = std::function<void(const ProgressEvent&)>;

struct SynthesisOptions {
  Method method = Method::kPaper;
  /// Matching passes per level (the paper: one).
  int passes = 1;
  /// The count penalty multiplies the Euclidean distance by base^(c[j] - c_min); 1 turns it off.
  double penalty_base = 2.0;
  std::uint64_t seed = 0;
  SearchKind search = SearchKind::kExact;
  /// Called every `progress_every` faces and at the end of each level (from the calling thread).
  ProgressCallback progress;
  std::int64_t progress_every = 2048;
  /// Keep per-level choices and counts in the result (for `eval` reuse statistics).
  bool keep_choices = true;
};

struct LevelRecord {
  std::vector<std::int64_t> choice;   ///< chosen candidate per synthesis face (last pass)
  std::vector<std::uint32_t> counts;  ///< times each candidate was chosen (all passes)
  double seconds = 0;
};

struct SynthesisResult {
  std::vector<FaceSignal> G;  ///< G_S[k] for every level; G.back() is the texture
  std::vector<LevelRecord> levels;
};

/// Synthesises a texture on `target` (K levels, the exemplar's K) from `exemplar`.
/// `target_ops` are the pyramid operators of `target`. Deterministic for a given seed.
/// Throws InvalidArgument when the levels disagree or an option is out of range.
SynthesisResult synthesize(const Exemplar& exemplar, const FaceHierarchy& target, const PyramidOps& target_ops,
                           const SynthesisOptions& options);

}  // namespace surftex
