cmake_minimum_required(VERSION 3.25)
project(kiln VERSION 0.1.0 LANGUAGES CXX)

# Every dependency is a Debian 12 package (README: "Set-up"); nothing is vendored.
option(KILN_BUILD_TESTS "Build the test suite" ON)
option(KILN_WERROR "Treat compiler warnings as errors (CI)" OFF)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

# NOTES.md: Threads must be found before glslang, or glslang::OSDependent is missing.
find_package(Threads REQUIRED)
find_package(Vulkan REQUIRED COMPONENTS glslangValidator)
find_package(glslang CONFIG REQUIRED)  # run-time compilation of user patterns (src/solid_user.cpp)
find_package(SPIRV-Tools-opt CONFIG REQUIRED)  # their indices clamped (spirv-tools, glslang-dev's dependency)
find_package(OpenImageIO CONFIG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(Imath CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(PNG REQUIRED)  # libpng 1.6: 16-bit PNG output (src/png_writer.cpp)
find_package(TinyGLTF CONFIG REQUIRED)  # NOTES.md: the target is TinyGLTF::TinyGLTF
find_package(tomlplusplus CONFIG REQUIRED)  # recipes (src/recipe.cpp)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)  # EXR zip/zips chunks (src/exr_zip.cpp)

# NOTES.md: Debian's OpenImageIO config names a non-existent /usr/include/opencv4.
get_target_property(_oiio_includes OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
if(_oiio_includes)
  list(FILTER _oiio_includes EXCLUDE REGEX "opencv4")
  set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_includes}")
endif()

# One place for warnings (STYLE.md 9).
add_library(kiln_warnings INTERFACE)
target_compile_options(kiln_warnings INTERFACE
  -Wall -Wextra -Wshadow -Wimplicit-fallthrough
  -Wno-missing-field-initializers   # every VkFoo x{VK_STRUCTURE_TYPE_...} (NOTES.md)
  -Wno-restrict                     # GCC 12 false positives inside std::string at -O3 (GCC bug 105329)
  $<$<BOOL:${KILN_WERROR}>:-Werror>)

include(cmake/KilnShaders.cmake)
kiln_add_shader(height_normal_half  compute/height_normal.comp DEFINES KILN_HALF_OUTPUT=1)
kiln_add_shader(height_normal_float compute/height_normal.comp DEFINES KILN_HALF_OUTPUT=0)
kiln_add_shader(uv_raster compute/uv_raster.comp)
kiln_add_shader(uv_raster_frames compute/uv_raster_frames.comp)
kiln_add_shader(uv_raster_owners compute/uv_raster_owners.comp)
kiln_add_shader(uv_raster_jfa compute/uv_raster_jfa.comp)
kiln_add_shader(mesh_normal compute/mesh_normal.comp)
# The raster preview's graphics pipeline (src/preview.cpp).
kiln_add_shader(preview_vert shaders/preview.vert)
kiln_add_shader(preview_frag shaders/preview.frag)

# Solid textures (src/solid.cpp): built-in patterns compiled here; the GLSL around a user pattern is
# embedded as text for glslang at run time (src/solid_user.cpp).
# One module a built-in pattern (KILN_PATTERN_* of compute/solid_layout.h: noise 0 ... ramp 6), for the
# atlas and for the volume: src/shaders.cpp solid_shader_code.
foreach(pattern IN ITEMS 0 1 2 3 4 5 6)
  kiln_add_shader(solid_${pattern} compute/solid.comp DEFINES KILN_ONLY_PATTERN=${pattern})
  kiln_add_shader(solid_volume_${pattern} compute/solid_volume.comp DEFINES KILN_ONLY_PATTERN=${pattern})
endforeach()
set(KILN_SOLID_GLSL ${CMAKE_BINARY_DIR}/generated/solid_glsl.h)
add_custom_command(
  OUTPUT ${KILN_SOLID_GLSL}
  COMMAND ${CMAKE_COMMAND} -DCOMPUTE_DIR=${CMAKE_SOURCE_DIR}/compute -DOUTPUT=${KILN_SOLID_GLSL}
          -DENTRIES=user_head=solid_user_head.glsl,user_atlas_tail=solid_user_atlas_tail.glsl,user_volume_tail=solid_user_volume_tail.glsl,user_check_tail=solid_user_check_tail.glsl
          -P ${CMAKE_SOURCE_DIR}/cmake/KilnEmbedGlsl.cmake
  DEPENDS cmake/KilnEmbedGlsl.cmake compute/solid_user_head.glsl compute/solid_user_atlas_tail.glsl
          compute/solid_user_volume_tail.glsl compute/solid_user_check_tail.glsl compute/solid_layout.h compute/layouts.h compute/common/noise.glsl
          compute/common/solid_pattern.glsl compute/common/solid_params.glsl compute/common/solid_params_push.glsl
          compute/common/solid_user_api.glsl
          compute/common/solid_user_api_impl.glsl compute/common/solid_user_value.glsl compute/common/solid_color.glsl
          compute/common/solid_atlas_main.glsl compute/common/solid_volume_main.glsl
          compute/common/shading_pass.glsl compute/common/raster_setup.glsl compute/common/coverage.glsl
  COMMENT "embed: the GLSL around user patterns"
  VERBATIM)

# Scripts `kiln bench` writes out and runs: the Blender bake of its Pareto planes and the plot.
set(KILN_BENCH_TEXT ${CMAKE_BINARY_DIR}/generated/kiln_bench_text.h)
add_custom_command(
  OUTPUT ${KILN_BENCH_TEXT}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${KILN_BENCH_TEXT}
          -DENTRIES=blender_bake_normal=${CMAKE_SOURCE_DIR}/bench/blender/bake_normal.py,pareto=${CMAKE_SOURCE_DIR}/bench/pareto.py
          -P ${CMAKE_SOURCE_DIR}/cmake/KilnEmbedText.cmake
  DEPENDS cmake/KilnEmbedText.cmake bench/blender/bake_normal.py bench/pareto.py
  COMMENT "embed: the benchmark's Python scripts"
  VERBATIM)

configure_file(src/version.h.in ${CMAKE_BINARY_DIR}/generated/kiln_version.h @ONLY)

add_library(kiln_core STATIC
  src/analytic.cpp
  src/bake.cpp
  src/bake_record.cpp
  src/bench.cpp
  src/bench_compare.cpp
  src/compare.cpp
  src/exr_reader.cpp
  src/exr_writer.cpp
  src/exr_zip.cpp
  src/half_bits.cpp
  src/frames_output.cpp
  src/gltf_scene.cpp
  src/gltf_writer.cpp
  src/hash.cpp
  src/height_map.cpp
  src/height_derivatives.cpp
  src/height_normal.cpp
  src/image_read.cpp
  src/mesh_frames.cpp
  src/mesh_normal.cpp
  src/normal_outputs.cpp
  src/normal_eval.cpp
  src/output_file.cpp
  src/plan.cpp
  src/preview.cpp
  src/check.cpp
  src/png_reader.cpp
  src/png_writer.cpp
  src/recipe.cpp
  src/report.cpp
  src/shaders.cpp
  src/solid.cpp
  src/solid_user.cpp
  src/tangents.cpp
  src/tiling.cpp
  src/uv_raster.cpp
  src/version.cpp
  src/vk_context.cpp
  ${KILN_SHADER_HEADERS}
  ${KILN_SOLID_GLSL}
  ${KILN_BENCH_TEXT})
target_include_directories(kiln_core
  PUBLIC src
  PRIVATE ${CMAKE_BINARY_DIR}/generated ${CMAKE_BINARY_DIR}/shaders compute)
target_link_libraries(kiln_core
  PUBLIC Threads::Threads glm::glm
  PRIVATE kiln_warnings Vulkan::Vulkan OpenEXR::OpenEXR OpenEXR::OpenEXRCore Imath::Imath
          nlohmann_json::nlohmann_json glm::glm PkgConfig::XXHASH PkgConfig::DEFLATE TinyGLTF::TinyGLTF PNG::PNG ${CMAKE_DL_LIBS}
          glslang::glslang glslang::SPIRV glslang::glslang-default-resource-limits SPIRV-Tools-opt
          tomlplusplus::tomlplusplus)

# OpenImageIO (260 shared libraries, ~0.25 s of dynamic loading) only for the formats kiln has no
# native reader for: a module beside the kiln executable, dlopen()ed on first use (src/image_read.cpp).
add_library(kiln_oiio MODULE src/oiio_module.cpp)
set_target_properties(kiln_oiio PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
target_link_libraries(kiln_oiio PRIVATE kiln_warnings OpenImageIO::OpenImageIO)

# Debian's glslang is built without RTTI, so UBSan's vptr check (part of -fsanitize=undefined in the asan
# preset) finds no typeinfo for its classes: the one file that uses them is compiled without it.
set_source_files_properties(src/solid_user.cpp PROPERTIES COMPILE_OPTIONS "-fno-sanitize=vptr")

add_executable(kiln cli/main.cpp cli/compare_command.cpp cli/recipe_command.cpp cli/preview_cli.cpp)
target_link_libraries(kiln PRIVATE kiln_core kiln_warnings CLI11::CLI11)
add_dependencies(kiln kiln_oiio)

if(KILN_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
