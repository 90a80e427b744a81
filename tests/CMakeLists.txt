find_package(GTest REQUIRED)
include(GoogleTest)

# Tests read real data from the repo's data/ only (licences in data/LICENSES.md).

function(surftex_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE surftex GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data"
    SURFTEX_CLI="$<TARGET_FILE:surftex_cli>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endfunction()

surftex_test(test_hierarchy test_hierarchy.cpp)
surftex_test(test_image test_image.cpp)
# libpng / libjpeg: independent decoder and the 16-bit PNG and progressive JPEG writers of the test.
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
target_link_libraries(test_image PRIVATE PNG::PNG JPEG::JPEG)
surftex_test(test_export test_export.cpp)
surftex_test(test_pyramid test_pyramid.cpp)
# Not a test: prints the per-step remeshing table of docs/remeshing.md.
add_executable(remesh_stats remesh_stats.cpp)
target_link_libraries(remesh_stats PRIVATE surftex)
target_compile_definitions(remesh_stats PRIVATE SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data")
# Not a test: prints the fidelity table of docs/remeshing.md (displaced and plain hierarchies).
add_executable(displace_stats displace_stats.cpp)
target_link_libraries(displace_stats PRIVATE surftex)
target_compile_definitions(displace_stats PRIVATE SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data")
surftex_test(test_mesh_io test_mesh_io.cpp)
# The test writes its format copies with independent writers: assimp's exporters, CGAL's PLY/OFF.
target_link_libraries(test_mesh_io PRIVATE assimp::assimp)
target_link_libraries(test_export PRIVATE assimp::assimp)  # an independent reader of the files written
surftex_test(test_synth test_synth.cpp)
surftex_test(test_optimise test_optimise.cpp)
surftex_test(test_cli test_cli.cpp)
target_link_libraries(test_cli PRIVATE nlohmann_json::nlohmann_json assimp::assimp)
add_dependencies(test_cli surftex_cli)
# Not a test: the helper of scripts/report.sh (make report): sample reduction, HTML and tables.
add_executable(report_tool ${PROJECT_SOURCE_DIR}/tools/report_tool.cpp)
target_link_libraries(report_tool PRIVATE surftex nlohmann_json::nlohmann_json)
surftex_test(test_eval test_eval.cpp)
target_link_libraries(test_eval PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(test_eval surftex_cli)
surftex_test(test_remesh test_remesh.cpp)
target_link_libraries(test_remesh PRIVATE nlohmann_json::nlohmann_json)
surftex_test(test_search test_search.cpp)
surftex_test(test_coherence test_coherence.cpp)
surftex_test(test_appearance test_appearance.cpp)
surftex_test(test_golden test_golden.cpp)
# Includes follow the room table of docs/architecture.md (cmake/check_layering.cmake).
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake)
# Hostile inputs (issue 23, docs/security.md): containment, limits, absurd units, fuzz regressions.
surftex_test(test_untrusted test_untrusted.cpp)
find_package(ZLIB REQUIRED)
target_link_libraries(test_untrusted PRIVATE ZLIB::ZLIB)
target_compile_definitions(test_untrusted PRIVATE SURFTEX_REGRESS_DIR="${PROJECT_SOURCE_DIR}/tests/regress")
add_dependencies(test_untrusted surftex_cli)
surftex_test(test_bake test_bake.cpp)
# Not a test: prints the atlas table of docs/texture-maps.md (SURFTEX_DUMP=DIR: pictures).
add_executable(atlas_stats atlas_stats.cpp)
target_link_libraries(atlas_stats PRIVATE surftex)
target_compile_definitions(atlas_stats PRIVATE SURFTEX_REPO_DATA="${PROJECT_SOURCE_DIR}/data")
target_link_libraries(test_bake PRIVATE assimp::assimp)  # an independent reader of the files written
# node (glTF validator) and headless Chromium (viewer page): skipped, with the reason, without them.
surftex_test(test_web test_web.cpp)
add_dependencies(test_web surftex_cli)
surftex_test(test_surface_fit test_surface_fit.cpp)
surftex_test(test_displace test_displace.cpp)
target_link_libraries(test_displace PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(test_displace surftex_cli)
surftex_test(test_direction test_direction.cpp)
add_dependencies(test_direction surftex_cli)
