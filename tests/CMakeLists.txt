find_package(Catch2 2 REQUIRED)
include(Catch)

# Every *_test.cpp under tests/ goes into one Catch2 binary; each TEST_CASE becomes a ctest test.
file(GLOB_RECURSE IDISIM_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/physics/*_test.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/numerics/*_test.cpp)

add_executable(idisim_tests support/main.cpp ${IDISIM_TEST_SOURCES})
target_link_libraries(idisim_tests PRIVATE idisim_io Ceres::ceres Catch2::Catch2 idisim_warnings)
target_include_directories(idisim_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
get_filename_component(IDISIM_SHARED_DIR ${CMAKE_SOURCE_DIR}/../shared ABSOLUTE)
target_compile_definitions(idisim_tests PRIVATE
  IDISIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  IDISIM_SHARED_DIR="${IDISIM_SHARED_DIR}"
  IDISIM_GIT_REVISION_OVERRIDE="${IDISIM_GIT_REVISION}"
  IDISIM_BINARY="$<TARGET_FILE:idisim>")
add_dependencies(idisim_tests idisim)
catch_discover_tests(idisim_tests)

# Source formatting (.clang-format); skipped where clang-format is not installed.
add_test(NAME "sources are clang-format clean" COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/check_format.sh)
set_tests_properties("sources are clang-format clean" PROPERTIES SKIP_RETURN_CODE 77)

# Layering (src/CMakeLists.txt, docs/architecture.md): a module cannot include a header of a
# module above it or of one it does not declare. Each probe is a one-line source built on demand
# (EXCLUDE_FROM_ALL) against one module's target; the test builds it and expects "No such file".
set(IDISIM_LAYER_PROBES
  "engine:governor/governor.h:fail" "engine:dynamics/crank_train.h:fail"
  "engine:transient/hardware.h:fail" "heat_transfer:engine/model.h:fail"
  "combustion:thermo/gas.h:fail" "transient:multicyl/engine.h:fail"
  "calibration:io/model_json.h:fail" "multicyl:calibration/recipe.h:fail"
  "io:cli/commands.h:fail" "analysis:engine/model.h:fail" "engine:thermo/gas.h:pass"
  "io:calibration/recipe.h:pass" "io:analysis/analysis.h:pass")
foreach(probe ${IDISIM_LAYER_PROBES})
  string(REPLACE ":" ";" parts "${probe}")
  list(GET parts 0 module)
  list(GET parts 1 header)
  list(GET parts 2 expect)
  string(MAKE_C_IDENTIFIER "${module}_${header}" id)
  set(src ${CMAKE_CURRENT_BINARY_DIR}/layering/${id}.cpp)
  if(NOT EXISTS ${src})
    file(WRITE ${src} "#include \"${header}\"  // generated layering probe\n")
  endif()
  add_library(idisim_layering_${id} OBJECT EXCLUDE_FROM_ALL ${src})
  target_link_libraries(idisim_layering_${id} PRIVATE idisim_${module})
  if(expect STREQUAL "fail")
    set(name "layering: ${module} cannot include ${header}")
  else()
    set(name "layering: ${module} can include ${header}")
  endif()
  add_test(NAME "${name}"
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DTARGET=idisim_layering_${id}
      -DMODULE=${module} -DHEADER=${header} -DEXPECT=${expect}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_include.cmake)
  set_tests_properties("${name}" PROPERTIES RUN_SERIAL TRUE)
endforeach()

# Mutation fuzzer over the readers (tests/fuzz, docs/testing.md): a short bounded run in the suite.
add_executable(idisim_fuzz fuzz/fuzz_readers.cpp)
target_link_libraries(idisim_fuzz PRIVATE idisim_io idisim_warnings)
target_compile_definitions(idisim_fuzz PRIVATE IDISIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set(IDISIM_FUZZ_MUTANTS 2000)
add_test(NAME "fuzz: readers survive ${IDISIM_FUZZ_MUTANTS} mutants"
  COMMAND idisim_fuzz --iterations ${IDISIM_FUZZ_MUTANTS} --seed 1)

# JSON Schemas (docs/schema/README.md): every shipped JSON file and the files of idisim init
# validate against docs/schema, and files with an unknown key or an out-of-range value do not.
# Needs python3-jsonschema (scripts/setup.sh installs it); skipped, saying so, without it.
foreach(mode positive negative)
  if(mode STREQUAL "positive")
    set(name "schema: shipped JSON files and init output validate against docs/schema")
    set(flag "")
  else()
    set(name "schema: an unknown key or an out-of-range value fails the schema")
    set(flag "--negative")
  endif()
  add_test(NAME "${name}"
    COMMAND bash -c "command -v python3 >/dev/null || { echo 'SKIPPED: no python3' >&2; exit 77; }; exec python3 \"$0\" \"$@\""
      ${CMAKE_CURRENT_SOURCE_DIR}/schema/validate_files.py ${CMAKE_SOURCE_DIR} $<TARGET_FILE:idisim>
      ${flag})
  set_tests_properties("${name}" PROPERTIES SKIP_RETURN_CODE 77)
endforeach()

# The edges' function-length rule (issue 26; docs/architecture.md): no function in io/, cli/ or
# python/ over 120 lines.
add_test(NAME "style: no function in io/, cli/ or python/ is over 120 lines"
  COMMAND bash -c "command -v python3 >/dev/null || { echo 'SKIPPED: no python3' >&2; exit 77; }; exec python3 \"$0\" \"$@\""
    ${CMAKE_SOURCE_DIR}/scripts/function_lengths.py --max 120 ${CMAKE_SOURCE_DIR}/src/io
    ${CMAKE_SOURCE_DIR}/src/cli ${CMAKE_SOURCE_DIR}/src/python)
set_tests_properties("style: no function in io/, cli/ or python/ is over 120 lines"
  PROPERTIES SKIP_RETURN_CODE 77)

# The MPI variant of idisim study (-DIDISIM_WITH_MPI=ON, docs/studies.md): two ranks under mpirun.
if(IDISIM_WITH_MPI)
  add_test(NAME "study under mpirun with two ranks gives the table of one process"
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/study/mpi_study_test.sh $<TARGET_FILE:idisim>
      ${CMAKE_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
endif()

# report.html of every command in headless Chromium (tests/report, docs/testing.md); skipped
# (exit 77) where /usr/bin/chromium is missing. Screenshots stay in the build tree.
# The checker needs only Python's standard library: the bindings' interpreter, else python3.
if(Python_EXECUTABLE)
  set(IDISIM_TEST_PYTHON ${Python_EXECUTABLE})
else()
  set(IDISIM_TEST_PYTHON python3)
endif()
add_test(NAME "report.html of every command loads in headless Chromium with its images"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report/report_html_test.sh $<TARGET_FILE:idisim>
    ${CMAKE_SOURCE_DIR} ${IDISIM_TEST_PYTHON} ${CMAKE_BINARY_DIR}/report_screenshots)
set_tests_properties("report.html of every command loads in headless Chromium with its images"
  PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)

# cmake --install into a temporary prefix (tests/install).
if(IDISIM_WITH_PYTHON)
  set(IDISIM_INSTALL_TEST_PYTHON ${Python_EXECUTABLE})
else()
  set(IDISIM_INSTALL_TEST_PYTHON "")
endif()
add_test(NAME "cmake --install puts the binary and the Python module and the docs under the prefix"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${CMAKE_BINARY_DIR}
    ${CMAKE_SOURCE_DIR} "${IDISIM_INSTALL_TEST_PYTHON}")

# The Python module (tests/python, docs/python.md): pytest, and the notebook example.
if(IDISIM_WITH_PYTHON)
  set(IDISIM_PYTEST_ENV "PYTHONPATH=${CMAKE_BINARY_DIR}/python" "PYTHONDONTWRITEBYTECODE=1"
    "IDISIM_SOURCE_DIR=${CMAKE_SOURCE_DIR}" "IDISIM_BINARY=$<TARGET_FILE:idisim>")
  add_test(NAME "python: pytest of the idisim module"
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
      --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest_module
      ${CMAKE_CURRENT_SOURCE_DIR}/python/test_idisim.py
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  add_test(NAME "python: the notebook example calibrates and simulates and runs a transient"
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
      --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest_notebook
      ${CMAKE_CURRENT_SOURCE_DIR}/python/test_notebook.py
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties("python: pytest of the idisim module"
    "python: the notebook example calibrates and simulates and runs a transient"
    PROPERTIES ENVIRONMENT "${IDISIM_PYTEST_ENV}" TIMEOUT 900)
endif()
