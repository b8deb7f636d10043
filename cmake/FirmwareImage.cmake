# Helpers for bare-metal firmware images (arm-none-eabi): flash images, a
# memory report printed by every build, and a link that must fail.

get_filename_component(_fw_compiler_dir ${CMAKE_CXX_COMPILER} DIRECTORY)
find_program(ARM_OBJCOPY NAMES arm-none-eabi-objcopy HINTS ${_fw_compiler_dir} REQUIRED)
find_program(ARM_SIZE NAMES arm-none-eabi-size HINTS ${_fw_compiler_dir} REQUIRED)
find_program(ARM_OBJDUMP NAMES arm-none-eabi-objdump HINTS ${_fw_compiler_dir})
# The stack estimate only; Debian's interpreter, not whatever is first on PATH.
if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter QUIET)
set(_fw_cmake_dir ${CMAKE_CURRENT_LIST_DIR})

# ropegrip_firmware_image(TARGET LINKER_SCRIPT <ld> LINK_OPTIONS <opts...>
#                         FLASH_BUDGET <bytes> RAM_BYTES <bytes>
#                         [STACK_BYTES <bytes> STACK_ROOTS <entry> <handlers...>])
# Links TARGET as <name>.elf with the script, writes <name>.bin and <name>.hex
# next to it, and adds <TARGET>-memory-report (ALL): arm-none-eabi-size and
# text/data/bss, flash against FLASH_BUDGET, RAM against RAM_BYTES, and (with
# Python) the worst-case stack depth from STACK_ROOTS (stack-depth.py); the
# build fails when the image is over its flash budget.
function(ropegrip_firmware_image target)
  cmake_parse_arguments(ARG "" "LINKER_SCRIPT;FLASH_BUDGET;RAM_BYTES;STACK_BYTES"
                        "LINK_OPTIONS;STACK_ROOTS" ${ARGN})
  set_target_properties(${target} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${ARG_LINKER_SCRIPT})
  target_link_options(${target} PRIVATE -T${ARG_LINKER_SCRIPT} ${ARG_LINK_OPTIONS}
                      "-Wl,-Map=$<TARGET_FILE_DIR:${target}>/${target}.map")
  set(elf $<TARGET_FILE:${target}>)
  set(dir ${CMAKE_CURRENT_BINARY_DIR})
  add_custom_command(OUTPUT ${dir}/${target}.bin ${dir}/${target}.hex
    COMMAND ${ARM_OBJCOPY} -O binary ${elf} ${dir}/${target}.bin
    COMMAND ${ARM_OBJCOPY} -O ihex ${elf} ${dir}/${target}.hex
    DEPENDS ${target}
    COMMENT "Flash images ${target}.bin, ${target}.hex"
    VERBATIM)
  set(stack_command "")
  if(ARG_STACK_ROOTS AND Python3_Interpreter_FOUND AND ARM_OBJDUMP)
    set(stack_command COMMAND ${Python3_EXECUTABLE} ${_fw_cmake_dir}/stack-depth.py
                      ${ARM_OBJDUMP} ${elf} ${ARG_STACK_BYTES} ${ARG_STACK_ROOTS})
  endif()
  add_custom_target(${target}-memory-report ALL
    COMMAND ${ARM_SIZE} ${elf}
    COMMAND ${CMAKE_COMMAND} -DSIZE=${ARM_SIZE} -DELF=${elf} -DBIN=${dir}/${target}.bin
            -DFLASH_BUDGET=${ARG_FLASH_BUDGET} -DRAM_BYTES=${ARG_RAM_BYTES}
            -P ${_fw_cmake_dir}/firmware-memory-report.cmake
    ${stack_command}
    DEPENDS ${dir}/${target}.bin ${dir}/${target}.hex
    COMMENT "Memory of ${target}"
    VERBATIM)
endfunction()

# ropegrip_expect_link_failure(NAME OBJECT_TARGETS <t...> LINK_OPTIONS <opts...>
#                              EXPECT <text>)
# A build step (target NAME, ALL) that links the objects of OBJECT_TARGETS with
# the compiler driver and the options, and fails the build unless that link
# fails with a message containing EXPECT.
function(ropegrip_expect_link_failure name)
  cmake_parse_arguments(ARG "" "EXPECT" "OBJECT_TARGETS;LINK_OPTIONS" ${ARGN})
  string(TOUPPER "${CMAKE_BUILD_TYPE}" build_type)
  separate_arguments(flags NATIVE_COMMAND "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${build_type}}")
  # One argument a line (a GCC response file); the output goes next to it.
  set(lines ${flags} ${ARG_LINK_OPTIONS})
  foreach(t IN LISTS ARG_OBJECT_TARGETS)
    list(APPEND lines "$<JOIN:$<TARGET_OBJECTS:${t}>,\n>")
  endforeach()
  set(object_files "")
  foreach(t IN LISTS ARG_OBJECT_TARGETS)
    list(APPEND object_files "$<TARGET_OBJECTS:${t}>")
  endforeach()
  list(APPEND lines -o ${CMAKE_CURRENT_BINARY_DIR}/${name}.elf)
  string(JOIN "\n" content ${lines})
  set(rsp ${CMAKE_CURRENT_BINARY_DIR}/${name}.rsp)
  file(GENERATE OUTPUT ${rsp} CONTENT "${content}\n")
  set(stamp ${CMAKE_CURRENT_BINARY_DIR}/${name}.stamp)
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DRSP=${rsp} -DEXPECT=${ARG_EXPECT}
            -DSTAMP=${stamp} -DNAME=${name} -P ${_fw_cmake_dir}/check-link-fails.cmake
    DEPENDS ${ARG_OBJECT_TARGETS} ${object_files} ${rsp}
    COMMENT "Check: ${name} must not link"
    VERBATIM)
  add_custom_target(${name} ALL DEPENDS ${stamp})
endfunction()
