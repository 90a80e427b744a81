list(APPEND SURFTEX_SOURCES
  src/surftex/eval/metrics.cpp
)
