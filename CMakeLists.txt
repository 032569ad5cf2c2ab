cmake_minimum_required(VERSION 3.20)
project(nfoc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# PROJECT_IS_TOP_LEVEL is CMake 3.21's; this is the same test on 3.20. A project that adds nfoc
# with add_subdirectory gets the library without our tests and benchmarks.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(NFOC_TOP_LEVEL ON)
else()
  set(NFOC_TOP_LEVEL OFF)
endif()
# OFF: the library alone, without CLI11 or MPI (README, "Using nfoc as a library").
option(NFOC_BUILD_APPS "Build the nfoc command line" ON)
# Tests and benchmarks are on by default in nfoc's own full build only: the suite runs the
# command line, and a library-only build should not need GoogleTest or Google Benchmark.
if(NFOC_TOP_LEVEL AND NFOC_BUILD_APPS)
  set(NFOC_DEV_DEFAULT ON)
else()
  set(NFOC_DEV_DEFAULT OFF)
endif()
option(NFOC_BUILD_TESTS "Build the GoogleTest suite" ${NFOC_DEV_DEFAULT})
option(NFOC_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${NFOC_DEV_DEFAULT})
# The Python module (python/, `import nfoc`): on in the dev build when Debian's pybind11 is found.
option(NFOC_BUILD_PYTHON "Build the Python module when pybind11 is found" ${NFOC_DEV_DEFAULT})
if(NFOC_BUILD_TESTS AND NOT NFOC_BUILD_APPS)
  message(FATAL_ERROR "NFOC_BUILD_TESTS needs NFOC_BUILD_APPS (the suite runs the nfoc command "
                      "line); configure with -DNFOC_BUILD_TESTS=OFF for the library alone")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(LAPACK REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus REQUIRED)
if(NFOC_BUILD_APPS)
  find_package(CLI11 REQUIRED)
endif()
find_package(Boost 1.70 REQUIRED)  # header-only: odeint
find_library(SLICOT_LIBRARY NAMES slicot REQUIRED)
# MPFR (LGPL-3+) on GMP (LGPL-3+ / GPL-2+): the multiprecision CARE of the saturated windup.
find_path(MPFR_INCLUDE_DIR NAMES mpfr.h REQUIRED)
find_library(MPFR_LIBRARY NAMES mpfr REQUIRED)
find_library(GMP_LIBRARY NAMES gmp REQUIRED)
# MPFI (LGPL-2.1+), intervals on MPFR with outward rounding: the validated enclosure that proves
# a fall from where a run stopped (twr/fall_certificate.hpp), through Boost.Multiprecision.
find_path(MPFI_INCLUDE_DIR NAMES mpfi.h REQUIRED)
find_library(MPFI_LIBRARY NAMES mpfi REQUIRED)
find_package(Threads REQUIRED)
# IPOPT (EPL) with its MUMPS (CeCILL-C) solver: the NLPs of the recovery bound
# (analysis/recovery_bound.hpp). Debian ships no CMake config, only ipopt.pc.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED ipopt)

set(NFOC_WARNINGS -Wall -Wextra -Werror)

# One library; every src/**/*.cpp belongs to it, so adding a file needs no edit here.
file(GLOB_RECURSE NFOC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(nfoc ${NFOC_SOURCES})
add_library(nfoc::nfoc ALIAS nfoc)
include(GNUInstallDirs)
# nfoc/version.hpp, generated so that the version lives in project() alone.
set(NFOC_GENERATED_INCLUDE ${CMAKE_CURRENT_BINARY_DIR}/generated/include)
configure_file(cmake/version.hpp.in ${NFOC_GENERATED_INCLUDE}/nfoc/version.hpp @ONLY)
target_include_directories(nfoc PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                       $<BUILD_INTERFACE:${NFOC_GENERATED_INCLUDE}>
                                       $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(nfoc PUBLIC cxx_std_20)  # the public headers are C++20
target_compile_options(nfoc PRIVATE ${NFOC_WARNINGS})
# A lean start for the nfoc executable: on this project's VM every shared library costs a dozen
# page faults or more at start-up, a visible share of a whole LOC run (BENCHMARKS.md, section 3).
# Linked as below, nfoc loads only libc and libm. fmt's compiled part is built into libnfoc
# (src/io/fmt_impl.cpp; header-only fmt would recompile it in every file that formats), toml++
# is used header-only, and SLICOT, LAPACK, BLAS and libgfortran come from their static archives.
# Off: the shared libraries, as any other build.
option(NFOC_LEAN_START "Link static LAPACK/BLAS/SLICOT and libstdc++, header-only fmt/toml++" ON)
set(NFOC_NUMERIC_LIBS ${IPOPT_LINK_LIBRARIES} ${SLICOT_LIBRARY} ${LAPACK_LIBRARIES} quadmath
    ${MPFI_LIBRARY} ${MPFR_LIBRARY} ${GMP_LIBRARY})
# The shared ones, for a consumer that is itself a shared object (the Python module): Debian's
# libgfortran.a uses a TLS model that cannot go into one. Chosen per consumer by its property
# NFOC_SHARED_NUMERIC_LIBS, below.
set(NFOC_NUMERIC_SHARED_LIBS ${NFOC_NUMERIC_LIBS})
if(NFOC_LEAN_START)
  # libgfortran.a and libquadmath.a are GCC's and sit in its private directory.
  execute_process(COMMAND gcc -print-file-name=libgfortran.a OUTPUT_VARIABLE NFOC_GFORTRAN_A
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND gcc -print-file-name=libquadmath.a OUTPUT_VARIABLE NFOC_QUADMATH_A
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  find_library(NFOC_SLICOT_A NAMES libslicot.a)
  find_library(NFOC_LAPACK_A NAMES liblapack.a)
  find_library(NFOC_BLAS_A NAMES libblas.a)
  find_library(NFOC_MPFI_A NAMES libmpfi.a)
  find_library(NFOC_MPFR_A NAMES libmpfr.a)
  find_library(NFOC_GMP_A NAMES libgmp.a)
  # IPOPT's static archive and those of the sequential MUMPS it calls, with SCOTCH's orderings
  # and the compression libraries SCOTCH reads graphs through (libscotch-dev, zlib1g-dev, ...).
  set(NFOC_IPOPT_A_NAMES ipopt dmumps_seq mumps_common_seq pord_seq mpiseq_seq esmumps scotch
      scotcherr z bz2 lzma)
  set(NFOC_IPOPT_A "")
  foreach(lib ${NFOC_IPOPT_A_NAMES})
    find_library(NFOC_${lib}_A NAMES lib${lib}.a PATHS /usr/lib ${IPOPT_LIBRARY_DIRS})
    if(NFOC_${lib}_A)
      list(APPEND NFOC_IPOPT_A ${NFOC_${lib}_A})
    else()
      set(NFOC_IPOPT_A_MISSING ${lib})
    endif()
  endforeach()
  if(NFOC_SLICOT_A AND NFOC_LAPACK_A AND NFOC_BLAS_A AND NFOC_MPFI_A AND NFOC_MPFR_A AND NFOC_GMP_A
     AND NOT NFOC_IPOPT_A_MISSING
     AND IS_ABSOLUTE "${NFOC_GFORTRAN_A}" AND EXISTS "${NFOC_GFORTRAN_A}"
     AND IS_ABSOLUTE "${NFOC_QUADMATH_A}")
    set(NFOC_NUMERIC_LIBS ${NFOC_IPOPT_A} ${NFOC_SLICOT_A} ${NFOC_LAPACK_A} ${NFOC_BLAS_A} ${NFOC_GFORTRAN_A}
        ${NFOC_QUADMATH_A} ${NFOC_MPFI_A} ${NFOC_MPFR_A} ${NFOC_GMP_A} m ${CMAKE_DL_LIBS})
  else()
    message(STATUS "nfoc: a static archive of SLICOT, LAPACK, BLAS, libgfortran or IPOPT's "
                   "(${NFOC_IPOPT_A_MISSING}) is missing; "
                   "linking the shared ones (a slower start)")
  endif()
  # Header-only pieces stay out of the installed interface (BUILD_INTERFACE): the public
  # headers include neither, and nothing of theirs is left to link.
  get_target_property(NFOC_FMT_INCLUDE fmt::fmt INTERFACE_INCLUDE_DIRECTORIES)
  add_library(nfoc_fmt_compiled_in INTERFACE)
  target_include_directories(nfoc_fmt_compiled_in SYSTEM INTERFACE ${NFOC_FMT_INCLUDE})
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/io/fmt_impl.cpp
                              PROPERTIES COMPILE_DEFINITIONS NFOC_FMT_IMPL=1)
  set(NFOC_FMT $<BUILD_INTERFACE:nfoc_fmt_compiled_in>)
  # toml++'s package target selects its shared library; its headers alone are the library.
  get_target_property(NFOC_TOML_INCLUDE tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
  add_library(nfoc_toml_header_only INTERFACE)
  target_include_directories(nfoc_toml_header_only SYSTEM INTERFACE ${NFOC_TOML_INCLUDE})
  target_compile_definitions(nfoc_toml_header_only INTERFACE TOML_HEADER_ONLY=1)
  set(NFOC_TOML $<BUILD_INTERFACE:nfoc_toml_header_only>)
else()
  set(NFOC_FMT fmt::fmt)
  set(NFOC_TOML tomlplusplus::tomlplusplus)
endif()
target_link_libraries(nfoc
  PUBLIC Eigen3::Eigen ${NFOC_FMT} nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE ${NFOC_TOML} $<BUILD_INTERFACE:Boost::boost>
          "$<IF:$<BOOL:$<TARGET_PROPERTY:NFOC_SHARED_NUMERIC_LIBS>>,${NFOC_NUMERIC_SHARED_LIBS},${NFOC_NUMERIC_LIBS}>")
target_include_directories(nfoc PRIVATE ${MPFR_INCLUDE_DIR} ${MPFI_INCLUDE_DIR})
# IPOPT's headers for the one file that solves with it (the others' flags stay as they were).
set(NFOC_IPOPT_FLAGS ${IPOPT_CFLAGS_OTHER})
foreach(dir ${IPOPT_INCLUDE_DIRS})
  list(APPEND NFOC_IPOPT_FLAGS -isystem ${dir})
endforeach()
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/analysis/recovery_bound.cpp
                            PROPERTIES COMPILE_OPTIONS "${NFOC_IPOPT_FLAGS}")
include(cmake/install.cmake)

if(NFOC_BUILD_APPS)
  file(GLOB NFOC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/nfoc/*.cpp)
  # The robot and controller flags that nfoc-ev3 shares, compiled once for both.
  set(NFOC_CLI_SHARED ${CMAKE_CURRENT_SOURCE_DIR}/apps/nfoc/common.cpp
                      ${CMAKE_CURRENT_SOURCE_DIR}/apps/nfoc/scenario_options.cpp)
  list(REMOVE_ITEM NFOC_CLI_SOURCES ${NFOC_CLI_SHARED})
  add_library(nfoc_cli_shared OBJECT ${NFOC_CLI_SHARED})
  target_compile_options(nfoc_cli_shared PRIVATE ${NFOC_WARNINGS})
  target_link_libraries(nfoc_cli_shared PUBLIC nfoc CLI11::CLI11)
  add_executable(nfoc_cli ${NFOC_CLI_SOURCES})
  set_target_properties(nfoc_cli PROPERTIES OUTPUT_NAME nfoc)
  target_compile_options(nfoc_cli PRIVATE ${NFOC_WARNINGS})
  target_link_libraries(nfoc_cli PRIVATE nfoc_cli_shared nfoc CLI11::CLI11)
  # `nfoc reproduce` shows the range ladders recorded in the repository (results/ranges/README.md).
  target_compile_definitions(nfoc_cli PRIVATE
                             NFOC_RECORDED_RANGES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/results/ranges")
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
  # The commit nfoc is built from (`nfoc --version`, `nfoc range --json`), so a result kept for
  # hours names the binary that made it. Rewritten at every build, replaced only when it changes.
  set(NFOC_BUILD_COMMIT_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/build_commit.cpp)
  add_custom_target(nfoc_build_commit
                    COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}
                            -DOUT=${NFOC_BUILD_COMMIT_CPP} -P
                            ${CMAKE_CURRENT_SOURCE_DIR}/cmake/build_commit.cmake
                    BYPRODUCTS ${NFOC_BUILD_COMMIT_CPP} VERBATIM)
  target_sources(nfoc_cli PRIVATE ${NFOC_BUILD_COMMIT_CPP})
  target_include_directories(nfoc_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/apps/nfoc)
  add_dependencies(nfoc_cli nfoc_build_commit)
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
  # The brick's runtime (README, "On the EV3"): the CLI's robot and controller flags, shared.
  add_executable(nfoc_ev3 apps/nfoc-ev3/main.cpp)
  set_target_properties(nfoc_ev3 PROPERTIES OUTPUT_NAME nfoc-ev3)
  target_compile_options(nfoc_ev3 PRIVATE ${NFOC_WARNINGS})
  target_link_libraries(nfoc_ev3 PRIVATE nfoc_cli_shared nfoc CLI11::CLI11)
  if(NFOC_LEAN_START)
    target_link_options(nfoc_ev3 PRIVATE -static-libstdc++ -static-libgcc)
  endif()
  install(TARGETS nfoc_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  if(MPI_C_FOUND)  # beside nfoc, where it looks for it
    install(TARGETS nfoc_mpi LIBRARY DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
else()
  message(STATUS "nfoc: the library alone (NFOC_BUILD_APPS=OFF)")
endif()

if(NFOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NFOC_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
# After the tests: its pytest run is registered with CTest only once enable_testing() is on.
if(NFOC_BUILD_PYTHON)
  add_subdirectory(python)
endif()
# The libFuzzer targets, for the sanitized clang tree of scripts/sanitizer-build.sh.
option(NFOC_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang only)" OFF)
if(NFOC_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
