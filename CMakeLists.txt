cmake_minimum_required(VERSION 3.25)
project(ropegrip VERSION 0.1.0 LANGUAGES CXX)

option(ROPEGRIP_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ROPEGRIP_BUILD_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(ROPEGRIP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# MCU-only: just the freestanding-friendly libraries (src/CMakeLists.txt), no
# host dependencies, tests or benchmarks. On by default when cross-compiling.
option(ROPEGRIP_MCU_ONLY "Build only the MCU-portable libraries" ${CMAKE_CROSSCOMPILING})
if(ROPEGRIP_MCU_ONLY AND ROPEGRIP_SANITIZE)
  message(FATAL_ERROR "ROPEGRIP_SANITIZE is for host builds, not with ROPEGRIP_MCU_ONLY")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(cmake/RopegripTargets.cmake)

if(ROPEGRIP_MCU_ONLY)
  add_subdirectory(src)
  return()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

if(ROPEGRIP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(ROPEGRIP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

add_subdirectory(src)
if(ROPEGRIP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(ROPEGRIP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
