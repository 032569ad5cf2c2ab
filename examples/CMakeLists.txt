# The examples, a project of its own that uses nfoc as an installed package would be used:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=<where nfoc is installed>
# tests/install_consumer.sh builds and runs them against a fresh install.
cmake_minimum_required(VERSION 3.20)
project(nfoc_examples LANGUAGES CXX)

find_package(nfoc CONFIG REQUIRED)
message(STATUS "nfoc ${nfoc_VERSION} in ${nfoc_DIR}")

foreach(example cart_pendulum care_from_arrays twr_from_cpp)
  add_executable(${example} ${example}.cpp)
  target_link_libraries(${example} PRIVATE nfoc::nfoc)
  target_compile_options(${example} PRIVATE -Wall -Wextra -Werror)
endforeach()
