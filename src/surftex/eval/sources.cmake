list(APPEND SURFTEX_SOURCES
  src/surftex/eval/metrics.cpp
  src/surftex/eval/emd.cpp
  src/surftex/eval/result.cpp
  src/surftex/eval/evaluate.cpp
  src/surftex/eval/synth_stats.cpp
  src/surftex/eval/elements.cpp
  src/surftex/eval/spectrum.cpp
  src/surftex/eval/orientation.cpp
)
