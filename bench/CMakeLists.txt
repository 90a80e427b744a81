# make bench (scripts/bench.sh): synthesis timings of the three searches; see bench_synthesis.cpp.
find_package(benchmark REQUIRED)
add_executable(bench_synthesis bench_synthesis.cpp)
target_link_libraries(bench_synthesis PRIVATE surftex benchmark::benchmark nlohmann_json::nlohmann_json)
target_compile_definitions(bench_synthesis PRIVATE SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data")
# The texture figures of issue 20 (bake time at 1M faces into 4096^2, textured vs per-face GLB size).
add_executable(bench_bake bench_bake.cpp)
target_link_libraries(bench_bake PRIVATE surftex)
target_compile_definitions(bench_bake PRIVATE SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data")
# Oriented synthesis against isotropic (docs/direction.md): planes at asked angles, a cylinder.
add_executable(bench_direction bench_direction.cpp)
target_link_libraries(bench_direction PRIVATE surftex)
target_compile_definitions(bench_direction PRIVATE SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data")
