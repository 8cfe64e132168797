cmake_minimum_required(VERSION 3.25)
project(visgrasp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(VISGRASP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(VISGRASP_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
set(VISGRASP_SANITIZE "" CACHE STRING "Sanitizers: '', 'address' (ASan+UBSan) or 'thread' (TSan)")
# The Python package (pybind11): not with the sanitizers (an instrumented module needs the
# sanitizer's runtime preloaded into the interpreter).
if(VISGRASP_SANITIZE STREQUAL "")
  set(VISGRASP_PYTHON_DEFAULT ON)
else()
  set(VISGRASP_PYTHON_DEFAULT OFF)
endif()
option(VISGRASP_BUILD_PYTHON "Build the Python package (python/)" ${VISGRASP_PYTHON_DEFAULT})

# The readers' fuzz harnesses (tests/fuzz, docs/fuzzing.md): clang's libFuzzer, in the
# AddressSanitizer build only; the readers' sources carry its coverage instrumentation.
option(VISGRASP_FUZZ "Build the libFuzzer harnesses (clang, VISGRASP_SANITIZE=address)" OFF)
if(VISGRASP_FUZZ AND NOT (CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND VISGRASP_SANITIZE STREQUAL "address"))
  message(FATAL_ERROR "VISGRASP_FUZZ needs clang (CXX=clang++-14) and VISGRASP_SANITIZE=address")
endif()

if(VISGRASP_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(VISGRASP_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
# Installed programs find the library next to them (relocatable install).
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(VisgraspDependencies)

# Where the real public data lives (tests and benchmarks skip when it is absent).
set(VISGRASP_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Folder of the shared public data")

add_subdirectory(src)
add_subdirectory(apps/visgrasp)
if(VISGRASP_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(VISGRASP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Packages: cpack -G DEB in the build tree gives a .deb of the installed files.
set(CPACK_PACKAGE_NAME visgrasp)
set(CPACK_PACKAGE_CONTACT "visgrasp developers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Human-like visual grasp of unknown objects")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libeigen3-dev")
include(CPack)
if(VISGRASP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
