# make bench (scripts/bench.sh): synthesis timings of the three searches; see bench_synthesis.cpp.
find_package(benchmark REQUIRED)
add_executable(bench_synthesis bench_synthesis.cpp)
target_link_libraries(bench_synthesis PRIVATE surftex benchmark::benchmark nlohmann_json::nlohmann_json)
get_filename_component(SURFTEX_BENCH_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
target_compile_definitions(bench_synthesis PRIVATE SURFTEX_SHARED_DATA="${SURFTEX_BENCH_DATA}"
  SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data")
