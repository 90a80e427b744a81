# libFuzzer targets for every reader of a user's file (scripts/fuzz.sh builds and runs them; see
# docs/security.md). Configure with -DSURFTEX_BUILD_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++. The
# targets link surftex_fuzzlib: the library sources the readers need (not synth, whose SIMD code
# is GCC-only), compiled here with fuzzer coverage and AddressSanitizer.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SURFTEX_BUILD_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)

set(FUZZ_LIB_SOURCES
  core/atomic_file.cpp
  mesh/trimesh.cpp mesh/subdivide.cpp mesh/displace.cpp mesh/io.cpp mesh/io_soup.cpp mesh/repair.cpp mesh/units.cpp mesh/uv.cpp mesh/export.cpp
  image/image.cpp image/raster.cpp
  hierarchy/face_hierarchy.cpp hierarchy/neighbourhood.cpp
  eval/result.cpp)
list(TRANSFORM FUZZ_LIB_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/src/surftex/)
add_library(surftex_fuzzlib STATIC ${FUZZ_LIB_SOURCES})
target_compile_features(surftex_fuzzlib PUBLIC cxx_std_20)
target_include_directories(surftex_fuzzlib PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(surftex_fuzzlib PUBLIC SURFTEX_VERSION="${PROJECT_VERSION}")
target_compile_options(surftex_fuzzlib PUBLIC -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address)
target_link_options(surftex_fuzzlib PUBLIC -fsanitize=address)
# PkgConfig::STB before assimp: libdraco (an assimp dependency) exports its own stb_image build,
# which the targets otherwise bound to instead of libstb (the library links in the same order).
target_link_libraries(surftex_fuzzlib PUBLIC OpenMP::OpenMP_CXX Threads::Threads PkgConfig::STB assimp::assimp
  ZLIB::ZLIB TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json CGAL::CGAL)

function(surftex_fuzz_target name source)
  add_executable(${name} ${source})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address)
  target_link_libraries(${name} PRIVATE surftex_fuzzlib)
  target_compile_definitions(${name} PRIVATE ${ARGN})
endfunction()

# Meshes: one target per format, so that each input goes through one reader only.
foreach(fmt obj ply off stl gltf glb)
  surftex_fuzz_target(fuzz_mesh_${fmt} fuzz_mesh.cpp SURFTEX_FUZZ_EXT=".${fmt}")
endforeach()
target_compile_definitions(fuzz_mesh_obj PRIVATE SURFTEX_FUZZ_OBJ_CACHE)  # see fuzz_mesh.cpp
# Images: PNG and JPEG (the same entry; the seed corpus differs).
surftex_fuzz_target(fuzz_image_png fuzz_image.cpp SURFTEX_FUZZ_EXT=".png")
surftex_fuzz_target(fuzz_image_jpeg fuzz_image.cpp SURFTEX_FUZZ_EXT=".jpg")
# The result reader of `surftex eval` (eval/result.h): PLY with face colours, or a planar PNG.
surftex_fuzz_target(fuzz_eval_result fuzz_eval_result.cpp)

# Seed corpus writer (links the same library; runs once per fuzz.sh call).
add_executable(make_seed_corpus make_seed_corpus.cpp)
target_link_libraries(make_seed_corpus PRIVATE surftex_fuzzlib CGAL::CGAL nlohmann_json::nlohmann_json PNG::PNG JPEG::JPEG)
