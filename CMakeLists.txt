cmake_minimum_required(VERSION 3.22...3.31)
project(idisim VERSION 0.1.0 LANGUAGES CXX)

option(IDISIM_BUILD_TESTS "Build the test suite" ON)
option(IDISIM_BUILD_VALIDATION "Build validation tests against ../shared/validation" ON)
option(IDISIM_ENABLE_SANITIZERS "Build with address and undefined-behaviour sanitizers" OFF)
option(IDISIM_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.3 NO_MODULE REQUIRED)
find_package(Ceres CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)

add_library(idisim_warnings INTERFACE)
target_compile_options(idisim_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  $<$<BOOL:${IDISIM_WARNINGS_AS_ERRORS}>:-Werror>)
if(IDISIM_ENABLE_SANITIZERS)
  target_compile_options(idisim_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(idisim_warnings INTERFACE -fsanitize=address,undefined)
endif()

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

if(IDISIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
