# `cmake --install`: the headers, libnfoc, a CMake package (nfocConfig.cmake, its version file and
# the exported target nfoc::nfoc) and a pkg-config file. Included from the top CMakeLists.txt
# after the nfoc target is complete. tests/install_consumer.sh checks both packages.
include(CMakePackageConfigHelpers)

set(NFOC_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/nfoc)

install(TARGETS nfoc EXPORT nfocTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/nfoc ${NFOC_GENERATED_INCLUDE}/nfoc
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT nfocTargets NAMESPACE nfoc:: DESTINATION ${NFOC_CMAKE_DIR})

configure_package_config_file(cmake/nfocConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/generated/nfocConfig.cmake
                              INSTALL_DESTINATION ${NFOC_CMAKE_DIR})
# Before 1.0 a minor release may change the API, so 0.x asks for the same minor version.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(NFOC_COMPATIBILITY SameMinorVersion)
else()
  set(NFOC_COMPATIBILITY SameMajorVersion)
endif()
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/generated/nfocConfigVersion.cmake
                                 COMPATIBILITY ${NFOC_COMPATIBILITY})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/nfocConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/generated/nfocConfigVersion.cmake
        DESTINATION ${NFOC_CMAKE_DIR})

# pkg-config. libnfoc is a static archive, so Libs carries everything it links (pkg-config
# --libs without --static ignores Libs.private): the numeric libraries as CMake found them
# (files by path, bare names as -l), threads, and under NFOC_LEAN_START=OFF the shared fmt and
# toml++ through Requires.
set(NFOC_PC_LIBS "")
foreach(lib IN LISTS NFOC_NUMERIC_LIBS)
  if(IS_ABSOLUTE "${lib}" OR lib MATCHES "^-")
    string(APPEND NFOC_PC_LIBS " ${lib}")
  else()
    string(APPEND NFOC_PC_LIBS " -l${lib}")
  endif()
endforeach()
set(NFOC_PC_REQUIRES "eigen3 nlohmann_json")
if(NOT NFOC_LEAN_START)
  string(APPEND NFOC_PC_REQUIRES " fmt tomlplusplus")
endif()
# prefix relative to the .pc file, so that `cmake --install --prefix DIR` works for any DIR.
file(RELATIVE_PATH NFOC_PC_PREFIX_FROM_PCDIR "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
string(REGEX REPLACE "/$" "" NFOC_PC_PREFIX_FROM_PCDIR "${NFOC_PC_PREFIX_FROM_PCDIR}")
configure_file(cmake/nfoc.pc.in ${CMAKE_CURRENT_BINARY_DIR}/generated/nfoc.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/nfoc.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
