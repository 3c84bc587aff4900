# The Python extension module kdskip._kdskip, built by scikit-build-core
# (`pip install .`, see ../pyproject.toml) over the static kdskip library.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
# nanobind comes from the build environment (pyproject's build requirements);
# ask it where its CMake package is in case CMAKE_PREFIX_PATH does not say.
if(NOT nanobind_DIR)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_VARIABLE nanobind_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_kdskip NB_STATIC src/bindings.cpp)
target_link_libraries(_kdskip PRIVATE kdskip nlohmann_json::nlohmann_json)
# The report serialisers (src/util/report.hpp) give the dicts their field names.
target_include_directories(_kdskip PRIVATE ${PROJECT_SOURCE_DIR}/src)
install(TARGETS _kdskip LIBRARY DESTINATION kdskip)
# kdskip.render binds the renderer (include/kdskip/render.hpp) when its
# sources are part of the library.
if(EXISTS ${PROJECT_SOURCE_DIR}/src/render/renderer.cpp)
  target_compile_definitions(_kdskip PRIVATE KDSKIP_HAVE_RENDER=1)
endif()
