# libFuzzer targets (issue 5 item 2). A project of its own on top of the library, so the main
# build never needs clang: scripts/fuzz.sh configures it with clang++ into build-fuzz, with the
# library instrumented by -fsanitize=fuzzer-no-link,address,undefined via CMAKE_CXX_FLAGS.
cmake_minimum_required(VERSION 3.20)
project(nfoc_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "libFuzzer needs clang; configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(NFOC_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(NFOC_BUILD_BENCHMARKS OFF CACHE BOOL "" FORCE)
# EXCLUDE_FROM_ALL: only the library the fuzzers link is built, not the command line.
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. nfoc EXCLUDE_FROM_ALL)

foreach(target fuzz_config fuzz_care_json fuzz_care_solver)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE nfoc)
endforeach()
