list(APPEND SURFTEX_SOURCES
  src/surftex/mesh/trimesh.cpp
  src/surftex/mesh/subdivide.cpp
)
# io.cpp includes CGAL's header-only PLY/OFF soup readers (Simple_cartesian<double>, no filtered
# predicates, so no -frounding-math needed) besides assimp; repair.cpp is plain C++.
list(APPEND SURFTEX_SOURCES src/surftex/mesh/io.cpp src/surftex/mesh/repair.cpp)
