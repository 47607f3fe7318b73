# One target per module, in the layering of docs/architecture.md:
#   core → thermo, geometry, gas_exchange, heat_transfer, combustion, friction, numerics → engine
#   → dynamics, governor → transient → multicyl → calibration → io → cli
# analysis (pressure-trace analysis) needs only thermo and geometry; calibration, io and above see
# it.
# study (designs of experiments, ensemble statistics) needs only core; io and above see it.
# A module's headers are reachable only through its own include root, a directory in the build
# tree that holds one link, <root>/<module> → src/<module>; a target sees them only if it links
# the module (directly or through a dependency). An include of a module above, or of one not
# declared, therefore fails to compile. Every header is also compiled on its own against its
# module's dependencies (idisim_<module>_headers), so header-only modules are held to the same rule.

set(IDISIM_INCLUDE_ROOTS ${CMAKE_BINARY_DIR}/include)

function(idisim_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS;LIBS" ${ARGN})
  set(root ${IDISIM_INCLUDE_ROOTS}/${name})
  file(MAKE_DIRECTORY ${root})
  if(NOT EXISTS ${root}/${name})
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${name} ${root}/${name} SYMBOLIC)
  endif()
  set(deps)
  foreach(d ${M_DEPS})
    list(APPEND deps idisim_${d})
  endforeach()
  if(M_SOURCES)
    add_library(idisim_${name} STATIC ${M_SOURCES})
    target_include_directories(idisim_${name} PUBLIC ${root})
    target_link_libraries(idisim_${name} PUBLIC ${deps} ${M_LIBS} PRIVATE idisim_warnings)
    target_compile_features(idisim_${name} PUBLIC cxx_std_17)
  else()
    add_library(idisim_${name} INTERFACE)
    target_include_directories(idisim_${name} INTERFACE ${root})
    target_link_libraries(idisim_${name} INTERFACE ${deps} ${M_LIBS})
    target_compile_features(idisim_${name} INTERFACE cxx_std_17)
  endif()
  add_library(idisim::${name} ALIAS idisim_${name})
  # Each header compiled on its own: it must include everything it uses, and only from below.
  file(GLOB headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.h)
  set(checks)
  foreach(h ${headers})
    get_filename_component(base ${h} NAME_WE)
    set(check ${CMAKE_BINARY_DIR}/header_checks/${name}/${base}.cpp)
    if(NOT EXISTS ${check})
      file(WRITE ${check} "#include \"${name}/${base}.h\"  // generated: compiles on its own\n")
    endif()
    list(APPEND checks ${check})
  endforeach()
  if(checks)
    add_library(idisim_${name}_headers OBJECT ${checks})
    target_link_libraries(idisim_${name}_headers PRIVATE idisim_${name} idisim_warnings)
    if(TARGET idisim_git_revision)
      add_dependencies(idisim_${name}_headers idisim_git_revision)
    endif()
  endif()
endfunction()

idisim_module(core)
idisim_module(thermo SOURCES thermo/gas.cpp DEPS core)
idisim_module(geometry DEPS core)
idisim_module(gas_exchange DEPS core)
idisim_module(heat_transfer DEPS core)
idisim_module(combustion DEPS core)
idisim_module(friction DEPS core)
idisim_module(numerics DEPS core)
idisim_module(engine SOURCES engine/cycle.cpp engine/synthetic_trace.cpp
  DEPS thermo geometry gas_exchange heat_transfer combustion friction numerics)
idisim_module(dynamics DEPS geometry)
idisim_module(governor DEPS core)
file(GLOB IDISIM_TRANSIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/transient/*.cpp)
idisim_module(transient SOURCES ${IDISIM_TRANSIENT_SOURCES} DEPS engine dynamics governor)
file(GLOB IDISIM_MULTICYL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/multicyl/*.cpp)
idisim_module(multicyl SOURCES ${IDISIM_MULTICYL_SOURCES} DEPS transient)
# Designs of experiments and ensemble statistics for `idisim study` (docs/studies.md).
idisim_module(study SOURCES study/designs.cpp DEPS core LIBS Eigen3::Eigen)
file(GLOB IDISIM_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/analysis/*.cpp)
idisim_module(analysis SOURCES ${IDISIM_ANALYSIS_SOURCES} DEPS thermo geometry)
file(GLOB IDISIM_CALIBRATION_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/calibration/*.cpp)
# The calibration's multi-start search draws its starts from the study designs (Sobol, LHS); it
# passes model traces through the filter of the measured ones (analysis/savitzky_golay.h).
idisim_module(calibration SOURCES ${IDISIM_CALIBRATION_SOURCES} DEPS multicyl study analysis
  LIBS Ceres::ceres Threads::Threads)
file(GLOB IDISIM_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp)
idisim_module(io SOURCES ${IDISIM_IO_SOURCES} DEPS calibration analysis study
  LIBS nlohmann_json::nlohmann_json OpenSSL::Crypto)
target_compile_definitions(idisim_io PRIVATE IDISIM_VERSION="${PROJECT_VERSION}")
target_include_directories(idisim_io PRIVATE ${IDISIM_GENERATED_DIR})
add_dependencies(idisim_io idisim_git_revision)
target_include_directories(idisim_io_headers PRIVATE ${IDISIM_GENERATED_DIR})

# The commands (cli/*.cpp but main.cpp) are a library: the executable and the Python module run
# the same functions (cli/commands.h). Its include root is cli's own, like a module's.
file(GLOB IDISIM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM IDISIM_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cpp)
set(IDISIM_CLI_ROOT ${IDISIM_INCLUDE_ROOTS}/cli)
file(MAKE_DIRECTORY ${IDISIM_CLI_ROOT})
if(NOT EXISTS ${IDISIM_CLI_ROOT}/cli)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/cli ${IDISIM_CLI_ROOT}/cli SYMBOLIC)
endif()
add_library(idisim_cli STATIC ${IDISIM_CLI_SOURCES})
target_include_directories(idisim_cli PUBLIC ${IDISIM_CLI_ROOT})
target_link_libraries(idisim_cli PUBLIC idisim_io CLI11::CLI11 PRIVATE idisim_warnings)
target_compile_definitions(idisim_cli PRIVATE IDISIM_VERSION="${PROJECT_VERSION}")
# `idisim init` starts from the shipped IDI and DI models, built into the binary.
set(IDISIM_INIT_TEMPLATES ${CMAKE_SOURCE_DIR}/models/ricardo-e6/engine.json
  ${CMAKE_SOURCE_DIR}/models/tue-1d90/engine.json)
add_custom_command(OUTPUT ${IDISIM_GENERATED_DIR}/idisim_init_templates.h
  COMMAND ${CMAKE_COMMAND} -DIDI=${CMAKE_SOURCE_DIR}/models/ricardo-e6/engine.json
    -DDI=${CMAKE_SOURCE_DIR}/models/tue-1d90/engine.json
    -DOUT=${IDISIM_GENERATED_DIR}/idisim_init_templates.h
    -P ${CMAKE_SOURCE_DIR}/cmake/embed_templates.cmake
  DEPENDS ${IDISIM_INIT_TEMPLATES} ${CMAKE_SOURCE_DIR}/cmake/embed_templates.cmake
  COMMENT "Embedding the init templates")
target_sources(idisim_cli PRIVATE ${IDISIM_GENERATED_DIR}/idisim_init_templates.h)
target_include_directories(idisim_cli PRIVATE ${IDISIM_GENERATED_DIR})
if(IDISIM_WITH_MPI)  # idisim study: ranks take runs from rank 0 (docs/studies.md)
  target_link_libraries(idisim_cli PUBLIC MPI::MPI_CXX)
  target_compile_definitions(idisim_cli PRIVATE IDISIM_WITH_MPI=1)
endif()

add_executable(idisim cli/main.cpp)
target_link_libraries(idisim PRIVATE idisim_cli idisim_warnings)
target_compile_definitions(idisim PRIVATE IDISIM_VERSION="${PROJECT_VERSION}")

include(GNUInstallDirs)
install(TARGETS idisim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Python module `idisim` (docs/python.md), installed to PREFIX/lib/python3.X/dist-packages (on
# Debian's sys.path for the default prefix /usr/local; elsewhere PYTHONPATH names it).
if(IDISIM_WITH_PYTHON)
  pybind11_add_module(idisim_python MODULE NO_EXTRAS python/module.cpp)
  set_target_properties(idisim_python PROPERTIES OUTPUT_NAME idisim
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  target_link_libraries(idisim_python PRIVATE idisim_cli idisim_warnings)
  target_compile_definitions(idisim_python PRIVATE IDISIM_VERSION="${PROJECT_VERSION}"
    IDISIM_BUILD_BINARY="$<TARGET_FILE:idisim>")
  add_dependencies(idisim_python idisim)
  set(IDISIM_PYTHON_INSTALL_DIR
    lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
    CACHE STRING "where cmake --install puts the Python module (relative to the prefix)")
  # The installed module finds the installed binary (idisim.study runs it) by this relative path.
  file(RELATIVE_PATH IDISIM_BIN_FROM_MODULE /p/${IDISIM_PYTHON_INSTALL_DIR} /p/${CMAKE_INSTALL_BINDIR})
  target_compile_definitions(idisim_python PRIVATE IDISIM_BIN_FROM_MODULE="${IDISIM_BIN_FROM_MODULE}")
  install(TARGETS idisim_python LIBRARY DESTINATION ${IDISIM_PYTHON_INSTALL_DIR})
endif()
