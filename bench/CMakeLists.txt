# make bench (scripts/bench.sh): synthesis timings of the three searches; see bench_synthesis.cpp.
find_package(benchmark REQUIRED)
add_executable(bench_synthesis bench_synthesis.cpp)
target_link_libraries(bench_synthesis PRIVATE surftex benchmark::benchmark nlohmann_json::nlohmann_json)
target_compile_definitions(bench_synthesis PRIVATE SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data")
