find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/test_*.cpp is one test program, registered test by test with CTest.
file(GLOB NFOC_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${NFOC_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${NFOC_WARNINGS})
  target_link_libraries(${name} PRIVATE nfoc GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    NFOC_CLI_PATH="$<TARGET_FILE:nfoc_cli>"
    NFOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} nfoc_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# The MPI split of `nfoc basin` against the single-process map (only when built with MPI).
if(MPI_C_FOUND)
  add_test(NAME basin_mpi_two_ranks
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/basin_mpi.sh $<TARGET_FILE:nfoc_cli>
                   ${MPIEXEC_EXECUTABLE})
  set_tests_properties(basin_mpi_two_ranks PROPERTIES TIMEOUT 300)
endif()

# scripts/check-report.sh in headless Chromium: it passes a page whose images load and fails one
# with a missing or broken image or none (skipped, exit 77, where Chromium is not installed).
add_test(NAME check_report_browser
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_report.sh
                 ${PROJECT_SOURCE_DIR}/scripts/check-report.sh)
set_tests_properties(check_report_browser PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)

# The layers (scripts/check-layers.sh): no header or source includes one from a layer above it.
add_test(NAME layers
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.sh
                 ${PROJECT_SOURCE_DIR}/scripts/check-layers.sh ${PROJECT_SOURCE_DIR})

# nfoc as a package: this build installed into a scratch prefix, examples/ built against it with
# find_package(nfoc) and run (their output checked), and a one-file program built through
# pkg-config. PROCESSORS: it compiles with -j2. Skipped in a sanitizer build.
add_test(NAME install_consumer
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(install_consumer PROPERTIES TIMEOUT 900 PROCESSORS 2 SKIP_RETURN_CODE 77)

# nfoc-ev3 against the emulated brick (tests/ev3_brick.cpp): balancing from 10 deg through the
# ev3dev files, every safety stop ending with the motors commanded `stop`, and the bad inputs
# refused with the motors untouched. The loop runs in real time at 4 ms, so these run alone
# (PROCESSORS 2 on CI's two cores): a loaded machine would make overruns the test's subject.
add_executable(ev3_brick ev3_brick.cpp)
target_compile_options(ev3_brick PRIVATE ${NFOC_WARNINGS})
target_link_libraries(ev3_brick PRIVATE nfoc)
add_dependencies(ev3_brick nfoc_ev3)
function(nfoc_ev3_test name)
  cmake_parse_arguments(T "" "" "BRICK;RUNTIME" ${ARGN})
  add_test(NAME ev3_${name}
           COMMAND ev3_brick ${T_BRICK} -- $<TARGET_FILE:nfoc_ev3> --calibration 0.5 ${T_RUNTIME})
  set_tests_properties(ev3_${name} PROPERTIES TIMEOUT 120 PROCESSORS 2)
endfunction()
nfoc_ev3_test(balance_nfoc_10deg BRICK --pitch 10 RUNTIME --controller nfoc --pitch 10 --duration 4)
nfoc_ev3_test(balance_loc_10deg BRICK --pitch 10 RUNTIME --controller loc --pitch 10 --duration 4)
nfoc_ev3_test(stop_sigint BRICK --fault sigint --expect stopped RUNTIME --pitch 10)
nfoc_ev3_test(stop_sigterm BRICK --fault sigterm --expect stopped RUNTIME --pitch 10)
nfoc_ev3_test(stop_fall BRICK --expect stopped --expect-exit 1
              RUNTIME --pitch 10 --fall-pitch 3 --fall-time 0.05 --duration 4)
nfoc_ev3_test(stop_gyro_removed BRICK --fault gyro-removed --expect stopped --expect-exit 1
              RUNTIME --pitch 10 --duration 4)
nfoc_ev3_test(stop_gyro_nan BRICK --fault gyro-nan --expect stopped --expect-exit 1
              RUNTIME --pitch 10 --duration 4)
nfoc_ev3_test(stop_stall BRICK --fault stall --expect stopped --expect-exit 1
              RUNTIME --pitch 10 --duration 4)
nfoc_ev3_test(stop_period_too_short BRICK --expect stopped --expect-exit 1
              RUNTIME --period 1e-5 --duration 2)
nfoc_ev3_test(refuse_missing_value0 BRICK --layout no-value0 --expect untouched --expect-exit 2
              RUNTIME --pitch 10)
nfoc_ev3_test(refuse_wrong_gyro BRICK --layout wrong-gyro --expect untouched --expect-exit 2
              RUNTIME --pitch 10)
