find_package(benchmark REQUIRED)
# Every bench/bench_*.cpp is one Google Benchmark program.
file(GLOB NFOC_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${NFOC_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${NFOC_WARNINGS})
  target_link_libraries(${name} PRIVATE nfoc benchmark::benchmark benchmark::benchmark_main)
endforeach()
# Not a benchmark: a fixed number of updates for scripts/count-instructions.sh (callgrind).
add_executable(update_instructions update_instructions.cpp)
target_compile_options(update_instructions PRIVATE ${NFOC_WARNINGS})
target_link_libraries(update_instructions PRIVATE nfoc)
# Not a benchmark either: the brick's per-sample computation, for instruction counts under qemu
# (scripts/ev3-cost.sh, BENCHMARKS.md "On the EV3"); scripts/build-ev3.sh builds it for armel.
add_executable(ev3_update_cost ev3_update_cost.cpp)
target_compile_options(ev3_update_cost PRIVATE ${NFOC_WARNINGS})
target_link_libraries(ev3_update_cost PRIVATE nfoc)
# The accuracy the EV3's NFOC gain table loses (BENCHMARKS.md, "On the EV3").
add_executable(ev3_gain_table ev3_gain_table.cpp)
target_compile_options(ev3_gain_table PRIVATE ${NFOC_WARNINGS})
target_link_libraries(ev3_gain_table PRIVATE nfoc)
