# The Python module: python/nfoc/*.py and the extension nfoc/_nfoc*.so, laid out in
# build/python/nfoc so that PYTHONPATH=build/python imports it straight from the build.
#
# Debian's python3 is the one with Debian's numpy, scipy and matplotlib; another interpreter
# first on PATH (pyenv, conda) would build a module those cannot load. -DPython_EXECUTABLE=...
# picks another (its numpy must be importable for the tests).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module QUIET)
set(PYBIND11_FINDPYTHON ON)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "nfoc: no Python module (needs python3-dev and pybind11-dev; "
                 "scripts/install-deps.sh installs them)")
  return()
endif()
message(STATUS "nfoc: Python module for ${Python_EXECUTABLE} (${Python_VERSION}), "
               "pybind11 ${pybind11_VERSION}")

# libnfoc.a goes into a shared object, so it is compiled position-independent. The lean start's
# static numeric archives are not all fit for one (libgfortran.a's thread-locals), so the module
# links the shared LAPACK, BLAS, SLICOT, MPFR and GMP (NFOC_SHARED_NUMERIC_LIBS, top CMakeLists).
set_target_properties(nfoc PROPERTIES POSITION_INDEPENDENT_CODE ON)

file(GLOB NFOC_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(nfoc_python MODULE ${NFOC_PY_SOURCES})
set(NFOC_PY_DIR ${PROJECT_BINARY_DIR}/python/nfoc)
set_target_properties(nfoc_python PROPERTIES OUTPUT_NAME _nfoc LIBRARY_OUTPUT_DIRECTORY
                                             ${NFOC_PY_DIR})
target_compile_options(nfoc_python PRIVATE ${NFOC_WARNINGS})
# examples/cart_pendulum.hpp: the C++ twin of the tests' Python pendulum (nfoc._testing).
target_include_directories(nfoc_python PRIVATE ${PROJECT_SOURCE_DIR}/examples)
target_link_libraries(nfoc_python PRIVATE nfoc)
set_target_properties(nfoc_python PROPERTIES NFOC_SHARED_NUMERIC_LIBS ON)

# The pure-Python part, copied (configure_file re-copies when a file changes).
file(GLOB NFOC_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nfoc/*.py)
foreach(f ${NFOC_PY_FILES})
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${NFOC_PY_DIR}/${name} COPYONLY)
endforeach()

# `cmake --install build --component python` (not part of a plain `cmake --install`, which
# installs the C++ package into a prefix): into the active venv ($VIRTUAL_ENV) when there is
# one, else into the site directory of the interpreter the module was built for (for Debian's
# python3 as root, /usr/local/lib/python3.11/dist-packages). The interpreter must share the
# module's ABI (its extension suffix is checked).
install(CODE "
  set(py \"${Python_EXECUTABLE}\")
  if(DEFINED ENV{VIRTUAL_ENV})
    set(py \"\$ENV{VIRTUAL_ENV}/bin/python\")
  endif()
  execute_process(COMMAND \"\${py}\" -c \"import sysconfig; print(sysconfig.get_path('platlib')); print(sysconfig.get_config_var('EXT_SUFFIX'))\"
                  OUTPUT_VARIABLE out RESULT_VARIABLE rc OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR \"nfoc: cannot run \${py}\")
  endif()
  string(REPLACE \"\\n\" \";\" out \"\${out}\")
  list(GET out 0 site)
  list(GET out 1 suffix)
  if(NOT suffix STREQUAL \"${PYTHON_MODULE_EXTENSION}\")
    message(FATAL_ERROR \"nfoc: \${py} loads *\${suffix} modules, this one is ${PYTHON_MODULE_EXTENSION}\")
  endif()
  message(STATUS \"nfoc: installing the Python package into \${site}/nfoc\")
  file(INSTALL DESTINATION \"\${site}\" TYPE DIRECTORY FILES \"${NFOC_PY_DIR}\")
" COMPONENT python EXCLUDE_FROM_ALL)

if(NFOC_BUILD_TESTS)
  # pytest on the build tree. Skipped (77) where numpy, scipy or pytest cannot be imported.
  add_test(NAME python_pytest
           COMMAND bash -c "\"$0\" -c 'import numpy, scipy, pytest' 2>/dev/null || exit 77; \
exec \"$0\" -m pytest -q -p no:cacheprovider \"$1\"" ${Python_EXECUTABLE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  # The example script, headless: Figure 6 and a coarse basin map.
  add_test(NAME python_example
           COMMAND bash -c "\"$0\" -c 'import matplotlib' 2>/dev/null || exit 77; \
out=$(mktemp -d) && \"$0\" \"$1\" --quick --out \"$out\" && test -s \"$out/figure6.png\" && \
test -s \"$out/basin.png\"; rc=$?; rm -rf \"$out\"; exit $rc" ${Python_EXECUTABLE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/examples/figure6_basin.py)
  set_tests_properties(python_pytest python_example PROPERTIES
                       ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MPLBACKEND=Agg"
                       SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
