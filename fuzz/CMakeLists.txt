# libFuzzer targets (clang only): -DCMAKE_CXX_COMPILER=clang++ -DROPEGRIP_BUILD_FUZZERS=ON.
# The library sources are compiled into the fuzzer so that libFuzzer's
# coverage instrumentation sees them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "ROPEGRIP_BUILD_FUZZERS: libFuzzer needs clang++, not ${CMAKE_CXX_COMPILER_ID}; no fuzzers built")
  return()
endif()

add_executable(protocol_decoder_fuzz protocol_decoder_fuzz.cpp
  ${PROJECT_SOURCE_DIR}/src/protocol/framing.cpp
  ${PROJECT_SOURCE_DIR}/src/protocol/messages.cpp
  ${PROJECT_SOURCE_DIR}/src/sensing/sensing_tables.cpp)  # crc32
target_include_directories(protocol_decoder_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_compile_options(protocol_decoder_fuzz PRIVATE -g -fsanitize=fuzzer,address,undefined
  -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_link_options(protocol_decoder_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(protocol_decoder_fuzz PRIVATE ropegrip_warnings)
# Seed corpus: fuzz/corpus (the golden frames of docs/protocol.md).
