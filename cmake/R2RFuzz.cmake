# R2R_FUZZ: build the libFuzzer executables of fuzz/ (clang only). Included before any target is defined:
# fuzz/CMakeLists.txt compiles the code under test with coverage instrumentation (-fsanitize=fuzzer-no-link),
# so every executable that links it (r2rd, the tests, ...) must link the runtime that defines the coverage
# callbacks; -fsanitize=fuzzer-no-link at link time does that (with a sanitizer, its own runtime does).
option(R2R_FUZZ "Build the libFuzzer targets fuzz_<target> in fuzz/ (needs clang)" OFF)
if(R2R_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang" OR NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "R2R_FUZZ=ON needs clang (libFuzzer), but the compilers are ${CMAKE_C_COMPILER_ID} "
                        "(${CMAKE_C_COMPILER}) and ${CMAKE_CXX_COMPILER_ID} (${CMAKE_CXX_COMPILER}). Configure with "
                        "-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14, or use the asan preset.")
  endif()
  if(NOT R2R_BUILD_TESTS)
    message(FATAL_ERROR "R2R_FUZZ=ON needs R2R_BUILD_TESTS=ON (the fuzz targets are built with the tests)")
  endif()
  add_link_options(-fsanitize=fuzzer-no-link)
endif()
