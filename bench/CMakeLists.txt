# ropegrip_benchmark(NAME SOURCES... DEPS ...): a Google Benchmark program.
function(ropegrip_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark benchmark::benchmark_main
                        ropegrip_warnings)
endfunction()

add_subdirectory(model)
add_subdirectory(twin)
add_subdirectory(sensing)
add_subdirectory(studio)
