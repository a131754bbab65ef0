# kiln as a build step: the bundled samples baked with add_custom_command + DEPFILE, driven by Ninja
# (docs/pipeline.md). Each bake writes a depfile of every file it read, so Ninja rebakes exactly the
# outputs whose inputs changed, and kiln itself skips a bake whose inputs' contents did not change.
#   cmake -S samples/pipeline -B build/pipeline -G Ninja -DKILN_EXE=$PWD/build/release/kiln
#   ninja -C build/pipeline
cmake_minimum_required(VERSION 3.20)  # CMP0116: Ninja reads the depfiles relative to the build folder
project(kiln_pipeline_sample NONE)

set(KILN_EXE kiln CACHE FILEPATH "The kiln executable")
set(KILN_SAMPLES_DIR ${CMAKE_CURRENT_SOURCE_DIR}/.. CACHE PATH "Folder holding rock.glb and rock_h.png")
set(KILN_SIZE 128 CACHE STRING "Output size of the sample bakes")

# kiln_bake(NAME OUTPUTS out... ARGS kiln-bake-options...): one bake, its outputs in the build folder.
function(kiln_bake name)
  cmake_parse_arguments(PARSE_ARGV 1 BAKE "" "" "OUTPUTS;ARGS")
  set(outputs)
  foreach(o IN LISTS BAKE_OUTPUTS)
    list(APPEND outputs ${CMAKE_CURRENT_BINARY_DIR}/${o})
  endforeach()
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${KILN_EXE} bake ${BAKE_ARGS} --quiet --depfile ${CMAKE_CURRENT_BINARY_DIR}/${name}.d
    DEPFILE ${CMAKE_CURRENT_BINARY_DIR}/${name}.d
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    COMMENT "kiln: ${name}"
    VERBATIM)
  set_property(GLOBAL APPEND PROPERTY KILN_SAMPLE_OUTPUTS ${outputs})
endfunction()

set(rock ${KILN_SAMPLES_DIR}/rock.glb)
set(height ${KILN_SAMPLES_DIR}/rock_h.png)
kiln_bake(rock_normals OUTPUTS rock_n.png rock_nos.exr
          ARGS --mesh ${rock} --height ${height} --height-scale 0.03 --size ${KILN_SIZE}
               --normal-ts ${CMAKE_CURRENT_BINARY_DIR}/rock_n.png --normal-os ${CMAKE_CURRENT_BINARY_DIR}/rock_nos.exr)
kiln_bake(rock_frames OUTPUTS rock_frames.exr
          ARGS --mesh ${rock} --size ${KILN_SIZE} --frames ${CMAKE_CURRENT_BINARY_DIR}/rock_frames.exr)
kiln_bake(quad_normals OUTPUTS quad_n.exr
          ARGS --height ${height} --height-scale 0.02 --size ${KILN_SIZE}
               --normal-ts ${CMAKE_CURRENT_BINARY_DIR}/quad_n.exr)

get_property(all_outputs GLOBAL PROPERTY KILN_SAMPLE_OUTPUTS)
add_custom_target(bakes ALL DEPENDS ${all_outputs})
