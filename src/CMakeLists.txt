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

add_library(idisim_io STATIC io/model_json.cpp io/files.cpp io/outputs.cpp)
add_library(idisim::io ALIAS idisim_io)
target_link_libraries(idisim_io PUBLIC idisim_engine nlohmann_json::nlohmann_json
  PRIVATE idisim_warnings OpenSSL::Crypto)
target_compile_definitions(idisim_io PRIVATE IDISIM_VERSION="${PROJECT_VERSION}"
  IDISIM_GIT_REVISION="${IDISIM_GIT_REVISION}")

add_executable(idisim cli/main.cpp cli/simulate.cpp cli/bench.cpp)
target_link_libraries(idisim PRIVATE idisim_io CLI11::CLI11 Ceres::ceres idisim_warnings)
target_compile_definitions(idisim PRIVATE IDISIM_VERSION="${PROJECT_VERSION}"
  IDISIM_GIT_REVISION="${IDISIM_GIT_REVISION}")
