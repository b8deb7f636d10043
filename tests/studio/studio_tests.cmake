# ropegrip_studio_test(NAME SOURCES... DEPS ...): a studio test under ctest,
# headless. Like tests/studio/charts/CMakeLists.txt: a ctest include file,
# run after gtest_discover_tests' own, gives every discovered test Qt's
# offscreen platform and, under the sanitizers, the fontconfig leak
# suppression (tests/studio/lsan.supp).
function(ropegrip_studio_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  ropegrip_test(${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS})
  set(env "QT_QPA_PLATFORM=set:offscreen")
  if(ROPEGRIP_SANITIZE)
    list(APPEND env
      "LSAN_OPTIONS=string_append::suppressions=${PROJECT_SOURCE_DIR}/tests/studio/lsan.supp")
  endif()
  set(env_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_env.cmake)
  file(WRITE ${env_file}
    "if(${name}_TESTS)\n"
    "  set_tests_properties(\${${name}_TESTS} PROPERTIES\n"
    "    ENVIRONMENT_MODIFICATION \"${env}\")\n"
    "endif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${env_file})
endfunction()
