# libFuzzer target for the mesh readers (scripts/fuzz.sh builds and runs it).
# Configure with -DSURFTEX_BUILD_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++. The target compiles the
# reader sources itself, instrumented (fuzzer coverage + AddressSanitizer), rather than linking
# the uninstrumented surftex library, so that libFuzzer sees coverage of our code.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SURFTEX_BUILD_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

add_executable(fuzz_mesh_reader
  fuzz_mesh_reader.cpp
  ${PROJECT_SOURCE_DIR}/src/surftex/mesh/io.cpp
  ${PROJECT_SOURCE_DIR}/src/surftex/mesh/io_soup.cpp
  ${PROJECT_SOURCE_DIR}/src/surftex/mesh/repair.cpp
  ${PROJECT_SOURCE_DIR}/src/surftex/mesh/trimesh.cpp)
target_compile_features(fuzz_mesh_reader PRIVATE cxx_std_20)
target_include_directories(fuzz_mesh_reader PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(fuzz_mesh_reader PRIVATE -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer,address)
target_link_options(fuzz_mesh_reader PRIVATE -fsanitize=fuzzer,address)
target_link_libraries(fuzz_mesh_reader PRIVATE assimp::assimp)

# Seed corpus writer (not instrumented): each input mesh converted to every format.
add_executable(make_seed_corpus make_seed_corpus.cpp)
target_compile_features(make_seed_corpus PRIVATE cxx_std_20)
target_include_directories(make_seed_corpus PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(make_seed_corpus PRIVATE assimp::assimp)
