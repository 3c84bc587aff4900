find_package(GTest REQUIRED)
find_package(ZLIB REQUIRED)
file(GLOB KDSKIP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(kdskip_tests ${KDSKIP_TEST_SOURCES})
# White-box: the tests may include any header of src/.
target_include_directories(kdskip_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(kdskip_tests PRIVATE kdskip_core kdskip_render kdskip_tools
                      GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json ZLIB::ZLIB)
# Where the tests find the CLI, the real volumes (KDSKIP_DATA_DIR; the
# environment variable of that name overrides it, tests/real_data.hpp) and
# fixtures.
target_compile_definitions(kdskip_tests PRIVATE
  KDSKIP_CLI_PATH="$<TARGET_FILE:kdskip_cli>"
  KDSKIP_DATA_DIR_DEFAULT="${KDSKIP_DATA_DIR}"
  KDSKIP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(kdskip_tests kdskip_cli)
include(GoogleTest)
# ctest runs tests side by side on few cores: sleeping, not spinning, OpenMP
# waits keep the par builder's thousands of small parallel regions from
# stalling behind a descheduled spinner. (Benchmarks keep the default.)
gtest_discover_tests(kdskip_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1200 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")

# Checks of the package rather than of the code (label "package"; the
# baseline-SIMD rerun of the suite leaves them out): the includes respect the
# layers, and the installed package builds and runs the example.
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DKDSKIP_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                                -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(layering PROPERTIES LABELS package)
# Not under the sanitizers: the installed libraries would need their runtime.
if(KDSKIP_INSTALL AND NOT KDSKIP_SANITIZE)
  add_test(NAME install_example
           COMMAND ${CMAKE_COMMAND} -DKDSKIP_BINARY_DIR=${PROJECT_BINARY_DIR} -DKDSKIP_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-test -DCXX=${CMAKE_CXX_COMPILER}
                   -P ${PROJECT_SOURCE_DIR}/cmake/test_install.cmake)
  set_tests_properties(install_example PROPERTIES LABELS package TIMEOUT 900)
endif()
