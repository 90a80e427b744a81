list(APPEND SURFTEX_SOURCES
  src/surftex/synth/search.cpp
  src/surftex/synth/synthesize.cpp
  src/surftex/synth/targets.cpp
  src/surftex/synth/matching_pass.cpp
  src/surftex/synth/search_factory.cpp
  src/surftex/synth/search_exact.cpp
  src/surftex/synth/search_exact_basis.cpp
  src/surftex/synth/search_exact_tree.cpp
  src/surftex/synth/search_exact_blocks.cpp
  src/surftex/synth/search_exact_counts.cpp
  src/surftex/synth/search_exact_traversal.cpp
  src/surftex/synth/search_exact_scan_portable.cpp
  src/surftex/synth/search_exact_scan_avx512.cpp
  src/surftex/synth/search_approx.cpp
  src/surftex/synth/coherence.cpp
  src/surftex/synth/optimise.cpp
  src/surftex/synth/direction_field.cpp
  src/surftex/synth/oriented_search.cpp
)
# direction_ply.cpp: --direction FILE.ply (CGAL's PLY reader), in the one CGAL unity unit.
list(APPEND SURFTEX_CGAL_SOURCES src/surftex/synth/direction_ply.cpp)
# appearance.cpp: Eigen's dense module, built with the CGAL unit's flags (CMakeLists.txt).
list(APPEND SURFTEX_EIGEN_SOURCES src/surftex/synth/appearance.cpp)
