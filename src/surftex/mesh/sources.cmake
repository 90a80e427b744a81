list(APPEND SURFTEX_SOURCES
  src/surftex/mesh/trimesh.cpp
  src/surftex/mesh/subdivide.cpp
)
list(APPEND SURFTEX_SOURCES src/surftex/mesh/export.cpp)
# export.cpp (GLB writer) uses Debian's compiled libtinygltf.so (no TINYGLTF_IMPLEMENTATION
# anywhere); the top CMakeLists links TinyGLTF::TinyGLTF.
list(APPEND SURFTEX_SOURCES src/surftex/mesh/mesh_stats.cpp)
# remesh.cpp is the only translation unit that includes CGAL (built as its own object library).
list(APPEND SURFTEX_CGAL_SOURCES src/surftex/mesh/remesh.cpp)
# io.cpp includes CGAL's header-only PLY/OFF soup readers (Simple_cartesian<double>, no filtered
# predicates, so no -frounding-math needed) besides assimp; repair.cpp is plain C++.
list(APPEND SURFTEX_SOURCES src/surftex/mesh/io.cpp src/surftex/mesh/repair.cpp)
