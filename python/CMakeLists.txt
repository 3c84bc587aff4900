# SPDX-License-Identifier: Apache-2.0
# The Python extension module kdskip._kdskip, built by scikit-build-core
# (`pip install .`, see ../pyproject.toml) over the static kdskip libraries.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
# nanobind comes from the build environment (pyproject's build requirements);
# ask it where its CMake package is in case CMAKE_PREFIX_PATH does not say.
if(NOT nanobind_DIR)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_VARIABLE nanobind_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_kdskip NB_STATIC src/bindings.cpp)
# Public headers and the tools' report serialisers (src/tools/report.hpp),
# which give the dicts the CLI's field names (cmake/check_layers.cmake).
target_link_libraries(_kdskip PRIVATE kdskip::core kdskip::render kdskip_gl kdskip_front kdskip_tools)
install(TARGETS _kdskip LIBRARY DESTINATION kdskip)
# The `kdskip` command, the same C++ CLI as `make build`'s, installed into the
# wheel's scripts folder: pip puts it beside python in the environment's bin/
# (no Python launcher in between, so it starts and exits as the C++ binary).
install(TARGETS kdskip_cli RUNTIME DESTINATION "${SKBUILD_SCRIPTS_DIR}")
