# Tests by kind (STYLE.md 7), selected with ctest labels:
#   unit: no Vulkan;  gpu: any Vulkan device (lavapipe on CI), validation layer on;  cli: the kiln
#   executable's exit codes, messages and files.
#   stress: numerical regimes (docs/numerics.md); KILN_STRESS_FULL=1 adds the long cases.
find_package(GTest CONFIG REQUIRED)

add_library(kiln_test_support STATIC reference.cpp test_support.cpp)
target_include_directories(kiln_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(kiln_test_support PUBLIC kiln_core GTest::gtest OpenImageIO::OpenImageIO
                      PRIVATE kiln_warnings)
target_compile_definitions(kiln_test_support PRIVATE KILN_EXE="$<TARGET_FILE:kiln>")

function(kiln_test name label)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE kiln_test_support kiln_core GTest::gtest_main kiln_warnings nlohmann_json::nlohmann_json
                        OpenImageIO::OpenImageIO OpenEXR::OpenEXR PNG::PNG)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/compute)
  target_compile_definitions(${name} PRIVATE KILN_EXE="$<TARGET_FILE:kiln>"
                             KILN_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(${name} kiln_oiio)  # formats other than EXR and PNG: build/*/libkiln_oiio.so
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS ${label}
                       ENVIRONMENT "KILN_VALIDATE=1;MESA_SHADER_CACHE_DIR=${CMAKE_BINARY_DIR}/mesa-shader-cache")
endfunction()

kiln_test(kiln_unit_tests unit unit_tiling.cpp unit_reference.cpp unit_misc.cpp unit_gltf.cpp unit_mesh_out.cpp unit_png.cpp
          unit_image_read.cpp)
kiln_test(kiln_tangent_tests unit unit_tangents.cpp)
kiln_test(kiln_bench_compare_tests unit unit_bench_compare.cpp)
kiln_test(kiln_eval_tests unit unit_normal_eval.cpp)
kiln_test(kiln_gpu_tests gpu gpu_height_normal.cpp)
kiln_test(kiln_raster_tests gpu gpu_uv_raster.cpp raster_reference.cpp)
kiln_test(kiln_mesh_normal_tests gpu gpu_mesh_normal.cpp normal_reference.cpp raster_reference.cpp)
kiln_test(kiln_stress_tests stress stress_mesh_normal.cpp normal_reference.cpp raster_reference.cpp)
kiln_test(kiln_stress_cli_tests stress stress_cli.cpp solid_reference.cpp)
add_dependencies(kiln_stress_cli_tests kiln)
kiln_test(kiln_eval_gpu_tests gpu gpu_normal_eval.cpp)
kiln_test(kiln_solid_unit_tests unit unit_solid.cpp solid_reference.cpp)
kiln_test(kiln_solid_gpu_tests gpu gpu_solid.cpp solid_reference.cpp)
kiln_test(kiln_cli_tests cli cli_tests.cpp)
add_dependencies(kiln_cli_tests kiln)
kiln_test(kiln_cli_eval_tests cli cli_eval_tests.cpp)
add_dependencies(kiln_cli_eval_tests kiln)
kiln_test(kiln_cli_solid_tests cli cli_solid_tests.cpp)
add_dependencies(kiln_cli_solid_tests kiln)
kiln_test(kiln_cli_bench_tests cli cli_bench_tests.cpp)
add_dependencies(kiln_cli_bench_tests kiln)
kiln_test(kiln_cli_compare_tests cli cli_compare_tests.cpp)
add_dependencies(kiln_cli_compare_tests kiln)
# Golden references (tests/golden/, docs/ci.md): rebaked and compared with `kiln compare`.
add_test(NAME kiln_golden_tests COMMAND bash ${CMAKE_SOURCE_DIR}/tests/golden/run.sh $<TARGET_FILE:kiln>
         ${CMAKE_CURRENT_BINARY_DIR}/golden)
set_tests_properties(kiln_golden_tests PROPERTIES LABELS "cli;golden"
                     ENVIRONMENT "KILN_VALIDATE=1;MESA_SHADER_CACHE_DIR=${CMAKE_BINARY_DIR}/mesa-shader-cache")
add_test(NAME kiln_golden_selftest COMMAND bash ${CMAKE_SOURCE_DIR}/tests/golden/selftest.sh $<TARGET_FILE:kiln>
         ${CMAKE_CURRENT_BINARY_DIR}/golden-selftest)
set_tests_properties(kiln_golden_selftest PROPERTIES LABELS "cli;golden"
                     ENVIRONMENT "KILN_VALIDATE=1;MESA_SHADER_CACHE_DIR=${CMAKE_BINARY_DIR}/mesa-shader-cache")
kiln_test(kiln_cli_recipe_tests cli cli_recipe_tests.cpp)
add_dependencies(kiln_cli_recipe_tests kiln)
add_test(NAME kiln_pipeline_sample COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pipeline_sample_test.sh $<TARGET_FILE:kiln>
         ${CMAKE_SOURCE_DIR})
set_tests_properties(kiln_pipeline_sample PROPERTIES LABELS cli
                     ENVIRONMENT "MESA_SHADER_CACHE_DIR=${CMAKE_BINARY_DIR}/mesa-shader-cache")
kiln_test(kiln_preview_gpu_tests gpu gpu_preview.cpp)
kiln_test(kiln_cli_check_tests cli cli_check_tests.cpp)
add_dependencies(kiln_cli_check_tests kiln)
