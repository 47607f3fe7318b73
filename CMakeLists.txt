cmake_minimum_required(VERSION 3.22...3.31)
project(idisim VERSION 0.1.0 LANGUAGES CXX)

option(IDISIM_BUILD_TESTS "Build the test suite" ON)
option(IDISIM_BUILD_VALIDATION "Build validation tests against ../shared/validation" ON)
set(IDISIM_SANITIZE "" CACHE STRING
  "Sanitizers for every target, a list such as address,undefined (empty: none; docs/testing.md)")
option(IDISIM_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(IDISIM_WITH_MPI "idisim study under MPI (CMake's FindMPI, e.g. Debian's libopenmpi-dev)" OFF)

# Python bindings (docs/python.md): built when pybind11 and the Python headers are found, unless
# -DIDISIM_WITH_PYTHON=OFF. The interpreter is Debian's /usr/bin/python3 unless Python_EXECUTABLE
# is given: a pyenv or venv python3 earlier on PATH would not match pybind11-dev and
# python3-numpy (Debian packages built for /usr/bin/python3).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH
    "Python interpreter of the bindings and their tests (default: Debian's /usr/bin/python3)")
endif()
find_package(Python 3.7 QUIET COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)  # pybind11 uses the Python found above (FindPython)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
# Not by default in a sanitizer build: an instrumented extension module cannot be loaded by the
# uninstrumented python3 (the sanitizer runtime must come first).
if(Python_FOUND AND pybind11_FOUND AND NOT IDISIM_SANITIZE)
  set(IDISIM_PYTHON_DEFAULT ON)
else()
  set(IDISIM_PYTHON_DEFAULT OFF)
endif()
option(IDISIM_WITH_PYTHON "Python module idisim (pybind11; default ON when pybind11 is found)"
  ${IDISIM_PYTHON_DEFAULT})
if(IDISIM_WITH_PYTHON)
  if(NOT (Python_FOUND AND pybind11_FOUND))
    message(FATAL_ERROR "IDISIM_WITH_PYTHON=ON needs pybind11 and the Python headers "
      "(Debian: apt-get install pybind11-dev python3-dev python3-numpy)")
  endif()
  # Every static library goes into the Python extension module too.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  message(STATUS "idisim: Python bindings for ${Python_EXECUTABLE} (${Python_VERSION}), "
    "pybind11 ${pybind11_VERSION}")
else()
  message(STATUS "idisim: no Python bindings (pybind11 or the Python headers not found, or OFF)")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Sanitizer build (-DIDISIM_SANITIZE=address,undefined): compile and link flags of every target
# of the project (libraries, CLI, tests, fuzzer, header checks, layering probes). UB ends the
# process (-fno-sanitize-recover) so that a test fails on it. Under __SANITIZE_ADDRESS__ Eigen
# stops trusting glibc's malloc to be 16-byte aligned and switches to its own aligned allocator
# (a shifted block), while Debian's prebuilt Ceres, built without ASan, uses plain malloc/free;
# Eigen memory crossing between the two is then freed by the wrong one (ASan: bad free in Ceres'
# covariance). EIGEN_MALLOC_ALREADY_ALIGNED=1 gives our code the allocator Ceres was built with.
string(REPLACE "," ";" IDISIM_SANITIZERS "${IDISIM_SANITIZE}")
if(IDISIM_SANITIZERS)
  foreach(s ${IDISIM_SANITIZERS})
    if(NOT s MATCHES "^(address|undefined|leak)$")
      message(FATAL_ERROR "IDISIM_SANITIZE: unknown sanitizer '${s}' (address, undefined, leak)")
    endif()
  endforeach()
  string(REPLACE ";" "," IDISIM_SANITIZE_FLAG "${IDISIM_SANITIZERS}")
  add_compile_options(-fsanitize=${IDISIM_SANITIZE_FLAG} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${IDISIM_SANITIZE_FLAG})
  if("undefined" IN_LIST IDISIM_SANITIZERS)
    # GCC leaves float-cast-overflow (a NaN or out-of-range double converted to an integer, UB in
    # C++) out of "undefined"; it is the typical bug of a reader given 1e999 or of a diverged run.
    add_compile_options(-fsanitize=float-cast-overflow
      -fno-sanitize-recover=undefined,float-cast-overflow)
    add_link_options(-fsanitize=float-cast-overflow)
  endif()
  if("address" IN_LIST IDISIM_SANITIZERS)
    add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
    # GCC 12's uninitialised-use analysis misreads ASan's instrumentation: std::regex inside
    # catch.hpp (tests/support/main.cpp) warns only in this build. The normal build keeps it.
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  message(STATUS "idisim: sanitizers ${IDISIM_SANITIZE_FLAG}")
endif()

find_package(Eigen3 3.3 NO_MODULE REQUIRED)
find_package(Ceres CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)
if(IDISIM_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
endif()

add_library(idisim_warnings INTERFACE)
target_compile_options(idisim_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  $<$<BOOL:${IDISIM_WARNINGS_AS_ERRORS}>:-Werror>)

# Git revision for provenance blocks: regenerated at every build (not only at configure time),
# with "-dirty" for uncommitted changes to tracked files.
set(IDISIM_GENERATED_DIR ${CMAKE_BINARY_DIR}/generated)
set(IDISIM_GIT_REVISION "" CACHE STRING "revision for provenance (empty: from git at build time)")
add_custom_target(idisim_git_revision
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DREV=${IDISIM_GIT_REVISION}
    -DOUT=${IDISIM_GENERATED_DIR}/idisim_git_revision.h -P ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${IDISIM_GENERATED_DIR}/idisim_git_revision.h
  COMMENT "git revision for provenance")

add_subdirectory(src)

# cmake --install: the binary and the Python module (src/CMakeLists.txt), and the documentation.
include(GNUInstallDirs)
install(FILES README.md LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)

if(IDISIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
