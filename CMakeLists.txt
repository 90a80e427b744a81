cmake_minimum_required(VERSION 3.20)
project(surftex VERSION 0.1.0 LANGUAGES CXX)

set(SURFTEX_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(SURFTEX_TOP_LEVEL ON)
endif()
option(SURFTEX_BUILD_TESTS "Build the GoogleTest suite" ${SURFTEX_TOP_LEVEL})
option(SURFTEX_BUILD_BENCH "Build the benchmarks" ${SURFTEX_TOP_LEVEL})
option(SURFTEX_BUILD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(SURFTEX_NATIVE "Compile for the build machine's CPU (-march=native)" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# make sanitize (docs/security.md): every target with AddressSanitizer + UBSan, in its own build
# folder. -O1 comes after the build type's -O3 on the command line, so it wins.
option(SURFTEX_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(SURFTEX_SANITIZE)
  add_compile_options(-g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CGAL CONFIG REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)  # CGAL's LSCM solver (bake/atlas_cgal.cpp)
include(CGAL_Eigen3_support)
find_package(assimp CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(ZLIB REQUIRED)  # image.cpp: bounds a PNG's inflated size before stb inflates it

# One source list per room (src/surftex/<room>/sources.cmake appends to SURFTEX_SOURCES).
set(SURFTEX_SOURCES "")
set(SURFTEX_CGAL_SOURCES "")
set(SURFTEX_EIGEN_SOURCES "")
foreach(room core mesh hierarchy pyramid image exemplar synth render bake eval pipeline)
  include(src/surftex/${room}/sources.cmake OPTIONAL)
endforeach()

add_library(surftex STATIC ${SURFTEX_SOURCES})
target_compile_features(surftex PUBLIC cxx_std_20)
target_include_directories(surftex PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_compile_options(surftex PRIVATE -Wall -Wextra)
if(SURFTEX_NATIVE)
  target_compile_options(surftex PUBLIC -march=native)
endif()
target_compile_definitions(surftex PUBLIC SURFTEX_VERSION="${PROJECT_VERSION}")
target_link_libraries(surftex
  PUBLIC OpenMP::OpenMP_CXX Threads::Threads
  PRIVATE PkgConfig::STB assimp::assimp ZLIB::ZLIB PkgConfig::OSMESA TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
target_link_libraries(surftex PRIVATE Eigen3::Eigen)  # eval/spectrum.cpp: Eigen's FFT module
# CGAL (and its -frounding-math) only reaches the files rooms list in SURFTEX_CGAL_SOURCES,
# compiled as one unity translation unit (CGAL's headers are the slowest part of the build).
if(SURFTEX_CGAL_SOURCES)
  add_library(surftex_cgal OBJECT ${SURFTEX_CGAL_SOURCES})
  set_target_properties(surftex_cgal PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
  target_compile_features(surftex_cgal PRIVATE cxx_std_20)
  target_include_directories(surftex_cgal PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(surftex_cgal PRIVATE CGAL::CGAL CGAL::Eigen3_support OpenMP::OpenMP_CXX)  # (OpenMP: displace.cpp runs its queries on all threads)
  set_target_properties(surftex_cgal PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_sources(surftex PRIVATE $<TARGET_OBJECTS:surftex_cgal>)
  target_link_libraries(surftex PRIVATE $<LINK_ONLY:CGAL::CGAL>)
endif()

# Eigen's dense module outside the CGAL unit (SURFTEX_EIGEN_SOURCES) is compiled with that
# unit's flags (no -march=native): both instantiate the same Eigen templates, and one binary
# must hold one alignment setting, or memory aligned by one copy is freed by the other (a
# double free in CGAL's LSCM solver, found by test_cli).
if(SURFTEX_EIGEN_SOURCES)
  add_library(surftex_eigen OBJECT ${SURFTEX_EIGEN_SOURCES})
  target_compile_features(surftex_eigen PRIVATE cxx_std_20)
  target_include_directories(surftex_eigen PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(surftex_eigen PRIVATE Eigen3::Eigen)
  set_target_properties(surftex_eigen PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_sources(surftex PRIVATE $<TARGET_OBJECTS:surftex_eigen>)
endif()

add_executable(surftex_cli src/app/main.cpp)
set_target_properties(surftex_cli PROPERTIES OUTPUT_NAME surftex RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(surftex_cli PRIVATE surftex CLI11::CLI11)

if(SURFTEX_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SURFTEX_BUILD_BENCH)
  if(EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
    add_subdirectory(bench)
  endif()
endif()
if(SURFTEX_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
