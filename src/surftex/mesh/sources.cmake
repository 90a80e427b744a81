list(APPEND SURFTEX_SOURCES
  src/surftex/mesh/trimesh.cpp
  src/surftex/mesh/subdivide.cpp
)
