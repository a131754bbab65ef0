# SPIR-V is built, not committed (STYLE.md 4): each compute shader becomes a C array header in
# ${CMAKE_BINARY_DIR}/shaders, with a depfile so that editing an included GLSL file rebuilds it.
# -Os runs SPIRV-Tools' optimizer (glslang-tools depends on spirv-tools): functions inlined, locals in
# SSA form, dead code gone. A driver translates the SPIR-V at every pipeline creation, whether or not its
# shader cache holds the machine code; lavapipe takes a sixth to a half less time over the optimized
# module (the solid atlas pass 36 -> 17 ms, the mesh normal pass 34 -> 26 ms: docs/benchmarks.md,
# "Optimized SPIR-V").
set(KILN_SHADER_HEADERS "")
function(kiln_add_shader name source)
  cmake_parse_arguments(ARG "" "" "DEFINES" ${ARGN})
  set(out ${CMAKE_BINARY_DIR}/shaders/${name}.spv.h)
  set(dep ${CMAKE_BINARY_DIR}/shaders/${name}.spv.d)
  set(defines "")
  foreach(d IN LISTS ARG_DEFINES)
    list(APPEND defines "-D${d}")
  endforeach()
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/shaders
    COMMAND Vulkan::glslangValidator --quiet --target-env vulkan1.2 -Os -I${CMAKE_SOURCE_DIR}/compute
            ${defines} --vn kiln_spirv_${name} --depfile ${dep} -o ${out} ${CMAKE_SOURCE_DIR}/${source}
    MAIN_DEPENDENCY ${CMAKE_SOURCE_DIR}/${source}
    DEPFILE ${dep}
    COMMENT "glslang: ${source} -> ${name}"
    VERBATIM)
  list(APPEND KILN_SHADER_HEADERS ${out})
  set(KILN_SHADER_HEADERS ${KILN_SHADER_HEADERS} PARENT_SCOPE)
endfunction()
