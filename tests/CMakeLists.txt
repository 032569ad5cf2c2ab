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
