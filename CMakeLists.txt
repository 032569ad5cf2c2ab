cmake_minimum_required(VERSION 3.20)
project(nfoc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(NFOC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(NFOC_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(LAPACK REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Boost 1.70 REQUIRED)  # header-only: odeint
find_library(SLICOT_LIBRARY NAMES slicot REQUIRED)
find_package(Threads REQUIRED)

set(NFOC_WARNINGS -Wall -Wextra -Werror)

# One library; every src/**/*.cpp belongs to it, so adding a file needs no edit here.
file(GLOB_RECURSE NFOC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(nfoc ${NFOC_SOURCES})
add_library(nfoc::nfoc ALIAS nfoc)
target_include_directories(nfoc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(nfoc PRIVATE ${NFOC_WARNINGS})
# A lean start for the nfoc executable: on this project's VM a start-up pays about 40 us per page
# fault (the loader's work included), and each shared library costs a dozen faults or more.
# Linked as below, nfoc loads only libc and libm: its start went from 10-11 ms to about 6 ms
# (BENCHMARKS.md), against issue 4's 30 ms for a whole LOC run. fmt and toml++ are used
# header-only (about 3 s more compile time per file that formats), and SLICOT, LAPACK, BLAS and
# libgfortran come from their static archives. Off: the shared libraries, as any other build.
option(NFOC_LEAN_START "Link static LAPACK/BLAS/SLICOT and libstdc++, header-only fmt/toml++" ON)
set(NFOC_NUMERIC_LIBS ${SLICOT_LIBRARY} ${LAPACK_LIBRARIES} quadmath)
if(NFOC_LEAN_START)
  # libgfortran.a and libquadmath.a are GCC's and sit in its private directory.
  execute_process(COMMAND gcc -print-file-name=libgfortran.a OUTPUT_VARIABLE NFOC_GFORTRAN_A
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND gcc -print-file-name=libquadmath.a OUTPUT_VARIABLE NFOC_QUADMATH_A
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  find_library(NFOC_SLICOT_A NAMES libslicot.a)
  find_library(NFOC_LAPACK_A NAMES liblapack.a)
  find_library(NFOC_BLAS_A NAMES libblas.a)
  if(NFOC_SLICOT_A AND NFOC_LAPACK_A AND NFOC_BLAS_A AND IS_ABSOLUTE "${NFOC_GFORTRAN_A}"
     AND EXISTS "${NFOC_GFORTRAN_A}" AND IS_ABSOLUTE "${NFOC_QUADMATH_A}")
    set(NFOC_NUMERIC_LIBS ${NFOC_SLICOT_A} ${NFOC_LAPACK_A} ${NFOC_BLAS_A} ${NFOC_GFORTRAN_A}
        ${NFOC_QUADMATH_A} m)
  else()
    message(STATUS "nfoc: a static archive of SLICOT, LAPACK, BLAS or libgfortran is missing; "
                   "linking the shared ones (a slower start)")
  endif()
  set(NFOC_FMT fmt::fmt-header-only)
  # toml++'s package target selects its shared library; its headers alone are the library.
  get_target_property(NFOC_TOML_INCLUDE tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
  add_library(nfoc_toml_header_only INTERFACE)
  target_include_directories(nfoc_toml_header_only SYSTEM INTERFACE ${NFOC_TOML_INCLUDE})
  target_compile_definitions(nfoc_toml_header_only INTERFACE TOML_HEADER_ONLY=1)
  set(NFOC_TOML nfoc_toml_header_only)
else()
  set(NFOC_FMT fmt::fmt)
  set(NFOC_TOML tomlplusplus::tomlplusplus)
endif()
target_link_libraries(nfoc
  PUBLIC Eigen3::Eigen ${NFOC_FMT} nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE ${NFOC_TOML} Boost::boost ${NFOC_NUMERIC_LIBS})
# Boost's binary128 type needs the GNU __float128 extensions (the Q literal suffix, quadmath),
# which GCC and clang (x86-64) both give only in gnu++ mode; libquadmath is GCC's, for either.
if(CMAKE_CXX_COMPILER_ID MATCHES "^(GNU|Clang)$")
  set_source_files_properties(src/riccati/care_extended.cpp PROPERTIES COMPILE_OPTIONS "-std=gnu++20")
endif()
# quadmath.h sits in GCC's private include directory, which clang does not search (and must not:
# GCC's intrinsics headers there would shadow clang's), so clang gets a copy of that one header.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  execute_process(COMMAND gcc -print-file-name=include OUTPUT_VARIABLE NFOC_GCC_INCLUDE
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT EXISTS "${NFOC_GCC_INCLUDE}/quadmath.h")
    message(FATAL_ERROR "quadmath.h not found in GCC's include directory '${NFOC_GCC_INCLUDE}'")
  endif()
  configure_file(${NFOC_GCC_INCLUDE}/quadmath.h ${CMAKE_CURRENT_BINARY_DIR}/quadmath/quadmath.h
                 COPYONLY)
  set_property(SOURCE src/riccati/care_extended.cpp APPEND PROPERTY INCLUDE_DIRECTORIES
               ${CMAKE_CURRENT_BINARY_DIR}/quadmath)
endif()

file(GLOB NFOC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/nfoc/*.cpp)
add_executable(nfoc_cli ${NFOC_CLI_SOURCES})
set_target_properties(nfoc_cli PROPERTIES OUTPUT_NAME nfoc)
target_compile_options(nfoc_cli PRIVATE ${NFOC_WARNINGS})
target_link_libraries(nfoc_cli PRIVATE nfoc CLI11::CLI11)
if(NFOC_LEAN_START)  # the rest of the lean start: libstdc++ and libgcc_s not loaded either
  target_link_options(nfoc_cli PRIVATE -static-libstdc++ -static-libgcc)
endif()
# Optional: sweeps split across the ranks of an MPI job (`mpirun -n K nfoc basin ...`). Without
# MPI the tool builds and runs as one process. With it, MPI lives in a module (nfoc_mpi) that nfoc
# dlopens only under mpirun: linking Open MPI into nfoc itself made every start load nine more
# shared libraries, 3-4 ms of a 12 ms start-up (mostly the loader's page faults).
option(NFOC_WITH_MPI "Use MPI for the sweep commands when it is installed" ON)
# The module's source is not nfoc's, though the glob above takes every apps/nfoc/*.cpp.
set(NFOC_MPI_SHIM ${CMAKE_CURRENT_SOURCE_DIR}/apps/nfoc/mpi_shim.cpp)
list(REMOVE_ITEM NFOC_CLI_SOURCES ${NFOC_MPI_SHIM})
set_property(TARGET nfoc_cli PROPERTY SOURCES ${NFOC_CLI_SOURCES})
if(NFOC_WITH_MPI)
  include(CheckLanguage)
  check_language(C)
  if(CMAKE_C_COMPILER)
    enable_language(C)  # FindMPI finds MPI's C interface only with C enabled
    find_package(MPI COMPONENTS C QUIET)
  endif()
endif()
if(MPI_C_FOUND)
  add_library(nfoc_mpi MODULE ${NFOC_MPI_SHIM})
  target_compile_options(nfoc_mpi PRIVATE ${NFOC_WARNINGS})
  # mpi.h in C++ would otherwise pull in the deprecated C++ bindings.
  target_compile_definitions(nfoc_mpi PRIVATE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(nfoc_mpi PRIVATE MPI::MPI_C)
  # Beside nfoc, where it looks for it; only the mpi_shim.h functions exported.
  set_target_properties(nfoc_mpi PROPERTIES LIBRARY_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:nfoc_cli>
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  add_dependencies(nfoc_cli nfoc_mpi)  # building nfoc builds what it loads under mpirun
  target_compile_definitions(nfoc_cli PRIVATE NFOC_HAVE_MPI=1
                             NFOC_MPI_MODULE="$<TARGET_FILE_NAME:nfoc_mpi>")
  target_link_libraries(nfoc_cli PRIVATE ${CMAKE_DL_LIBS})
  message(STATUS "nfoc: MPI found (${MPIEXEC_EXECUTABLE}): sweeps can run under mpirun")
else()
  message(STATUS "nfoc: no MPI; sweeps run in one process")
endif()

if(NFOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NFOC_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
