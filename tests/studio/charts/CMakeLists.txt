find_package(Qt6 6.2 COMPONENTS Gui Widgets Charts REQUIRED)

ropegrip_test(chart_png_test SOURCES chart_png_test.cpp DEPS ropegrip_studio_charts Qt6::Gui)

# ropegrip_test gives the discovered tests only ROPEGRIP_SOURCE_DIR, so this
# ctest include file, run after gtest_discover_tests' own (which lists the
# tests in chart_png_test_TESTS), adds: the offscreen platform, so that a
# developer's DISPLAY is not used; under the sanitizers, the fontconfig leak
# suppression (tests/studio/lsan.supp says why).
set(chart_env "QT_QPA_PLATFORM=set:offscreen")
if(ROPEGRIP_SANITIZE)
  list(APPEND chart_env
    "LSAN_OPTIONS=string_append::suppressions=${PROJECT_SOURCE_DIR}/tests/studio/lsan.supp")
endif()
set(env_file ${CMAKE_CURRENT_BINARY_DIR}/chart_png_test_env.cmake)
file(WRITE ${env_file}
  "if(chart_png_test_TESTS)\n"
  "  set_tests_properties(\${chart_png_test_TESTS} PROPERTIES\n"
  "    ENVIRONMENT_MODIFICATION \"${chart_env}\")\n"
  "endif()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${env_file})
