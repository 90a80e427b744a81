list(APPEND SURFTEX_SOURCES
  src/surftex/mesh/trimesh.cpp
  src/surftex/mesh/subdivide.cpp
  src/surftex/mesh/sizing.cpp
)
list(APPEND SURFTEX_SOURCES src/surftex/mesh/export.cpp)
# export.cpp (GLB writer) uses Debian's compiled libtinygltf.so (no TINYGLTF_IMPLEMENTATION
# anywhere); the top CMakeLists links TinyGLTF::TinyGLTF.
list(APPEND SURFTEX_SOURCES src/surftex/mesh/mesh_stats.cpp)
# The CGAL sources (built as their own object library, compiled as one unity translation unit:
# CGAL's headers are parsed once): the remesher and the PLY/OFF soup readers.
list(APPEND SURFTEX_CGAL_SOURCES src/surftex/mesh/remesh.cpp src/surftex/mesh/io_soup.cpp)
# displace.cpp: the displacement onto the input surface and the fidelity measures (AABB trees).
list(APPEND SURFTEX_CGAL_SOURCES src/surftex/mesh/displace.cpp)
# decimate.cpp: the quadric edge collapses of a huge input before remeshing (decimate.h).
list(APPEND SURFTEX_CGAL_SOURCES src/surftex/mesh/decimate.cpp)
# io.cpp: assimp for the other formats, and the checks; repair.cpp is plain C++.
list(APPEND SURFTEX_SOURCES src/surftex/mesh/io.cpp src/surftex/mesh/repair.cpp)
# units.cpp: the power-of-two rescaling of meshes in absurd units (units.h).
list(APPEND SURFTEX_SOURCES src/surftex/mesh/units.cpp)
list(APPEND SURFTEX_SOURCES src/surftex/mesh/uv.cpp)
