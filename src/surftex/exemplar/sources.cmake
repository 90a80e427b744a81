list(APPEND SURFTEX_SOURCES
  src/surftex/exemplar/exemplar.cpp
)
