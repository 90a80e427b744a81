list(APPEND SURFTEX_SOURCES
  src/surftex/hierarchy/face_hierarchy.cpp
  src/surftex/hierarchy/neighbourhood.cpp
  src/surftex/hierarchy/base_stats.cpp
  src/surftex/hierarchy/surface_fit.cpp
)
