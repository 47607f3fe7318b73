# Header-only physics modules (scalar-generic templates) share one include root: src/.
add_library(idisim_core INTERFACE)
add_library(idisim::core ALIAS idisim_core)
target_include_directories(idisim_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(idisim_core INTERFACE cxx_std_17)

add_library(idisim_thermo STATIC thermo/gas.cpp)
add_library(idisim::thermo ALIAS idisim_thermo)
target_link_libraries(idisim_thermo PUBLIC idisim_core PRIVATE idisim_warnings)

# Physics submodels: header-only.
add_library(idisim_physics INTERFACE)
add_library(idisim::physics ALIAS idisim_physics)
target_link_libraries(idisim_physics INTERFACE idisim_thermo)

add_library(idisim_engine STATIC engine/cycle.cpp)
add_library(idisim::engine ALIAS idisim_engine)
target_link_libraries(idisim_engine PUBLIC idisim_physics PRIVATE idisim_warnings)

# Transient simulator: crank-train dynamics, governor and pump, the multi-cycle loop.
file(GLOB IDISIM_TRANSIENT_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/dynamics/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/governor/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/transient/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/multicyl/*.cpp)
add_library(idisim_transient STATIC ${IDISIM_TRANSIENT_SOURCES} transient/transient_lib.cpp)
add_library(idisim::transient ALIAS idisim_transient)
target_link_libraries(idisim_transient PUBLIC idisim_engine PRIVATE idisim_warnings)

file(GLOB IDISIM_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp)
add_library(idisim_io STATIC ${IDISIM_IO_SOURCES})
add_library(idisim::io ALIAS idisim_io)
target_link_libraries(idisim_io PUBLIC idisim_transient nlohmann_json::nlohmann_json
  PRIVATE idisim_warnings OpenSSL::Crypto)
target_compile_definitions(idisim_io PRIVATE IDISIM_VERSION="${PROJECT_VERSION}")
target_include_directories(idisim_io PRIVATE ${IDISIM_GENERATED_DIR})
add_dependencies(idisim_io idisim_git_revision)

# Calibration: Ceres problem assembly, residuals, covariance, reports.
file(GLOB IDISIM_CALIBRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/calibration/*.cpp)
add_library(idisim_calibration STATIC ${IDISIM_CALIBRATION_SOURCES} calibration/calibration_lib.cpp)
add_library(idisim::calibration ALIAS idisim_calibration)
target_link_libraries(idisim_calibration PUBLIC idisim_io Ceres::ceres PRIVATE idisim_warnings)
target_compile_definitions(idisim_calibration PRIVATE IDISIM_VERSION="${PROJECT_VERSION}")

file(GLOB IDISIM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(idisim ${IDISIM_CLI_SOURCES})
target_link_libraries(idisim PRIVATE idisim_calibration CLI11::CLI11 idisim_warnings)
target_compile_definitions(idisim PRIVATE IDISIM_VERSION="${PROJECT_VERSION}")
