# libFuzzer targets (issue 5 item 2), built with the rest of the tree when NFOC_BUILD_FUZZERS is
# on: scripts/sanitizer-build.sh configures one clang tree (build-asan) instrumented with
# -fsanitize=fuzzer-no-link,address,undefined through CMAKE_CXX_FLAGS, whose test suite
# scripts/test-sanitizers.sh runs and whose fuzzers scripts/fuzz.sh runs: one sanitized build.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "NFOC_BUILD_FUZZERS: libFuzzer needs clang; configure with "
                      "-DCMAKE_CXX_COMPILER=clang++")
endif()

foreach(target fuzz_config fuzz_care_json fuzz_care_solver)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE nfoc)
endforeach()
