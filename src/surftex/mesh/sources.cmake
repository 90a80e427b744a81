list(APPEND SURFTEX_SOURCES
  src/surftex/mesh/trimesh.cpp
  src/surftex/mesh/subdivide.cpp
)
# io.cpp includes CGAL's header-only PLY/OFF soup readers (Simple_cartesian<double>, no filtered
# predicates, so no -frounding-math needed) besides assimp; repair.cpp is plain C++.
list(APPEND SURFTEX_SOURCES src/surftex/mesh/io.cpp src/surftex/mesh/repair.cpp)
list(APPEND SURFTEX_SOURCES src/surftex/mesh/export.cpp)
# export.cpp (GLB writer) uses Debian's compiled libtinygltf.so (libtinygltf-dev ships the
# implementation; no TINYGLTF_IMPLEMENTATION anywhere). The top CMakeLists only finds it QUIET
# and does not link it, so the link is added here, deferred until the surftex target exists.
# TODO(top CMakeLists): find_package(TinyGLTF CONFIG REQUIRED) + PRIVATE TinyGLTF::TinyGLTF there.
if(NOT TARGET TinyGLTF::TinyGLTF)
  message(FATAL_ERROR "TinyGLTF not found: install libtinygltf-dev (scripts/install-deps.sh)")
endif()
cmake_language(DEFER CALL target_link_libraries surftex PRIVATE TinyGLTF::TinyGLTF)
list(APPEND SURFTEX_SOURCES src/surftex/mesh/mesh_stats.cpp)
# remesh.cpp is the only translation unit that includes CGAL (built as its own object library).
list(APPEND SURFTEX_CGAL_SOURCES src/surftex/mesh/remesh.cpp)
