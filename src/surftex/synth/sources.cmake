list(APPEND SURFTEX_SOURCES
  src/surftex/synth/search.cpp
  src/surftex/synth/synthesize.cpp
  src/surftex/synth/targets.cpp
  src/surftex/synth/matching_pass.cpp
  src/surftex/synth/search_exact.cpp
  src/surftex/synth/search_approx.cpp
  src/surftex/synth/coherence.cpp
  src/surftex/synth/direction_field.cpp
  src/surftex/synth/oriented_search.cpp
)
