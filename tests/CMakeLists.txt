find_package(GTest REQUIRED)
find_package(ZLIB REQUIRED)
file(GLOB KDSKIP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(kdskip_tests ${KDSKIP_TEST_SOURCES})
target_include_directories(kdskip_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(kdskip_tests PRIVATE kdskip GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json ZLIB::ZLIB)
# Where the tests find the CLI, the real volumes (../shared/data) and fixtures.
target_compile_definitions(kdskip_tests PRIVATE
  KDSKIP_CLI_PATH="$<TARGET_FILE:kdskip_cli>"
  KDSKIP_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
  KDSKIP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(kdskip_tests kdskip_cli)
include(GoogleTest)
# ctest runs tests side by side on few cores: sleeping, not spinning, OpenMP
# waits keep the par builder's thousands of small parallel regions from
# stalling behind a descheduled spinner. (Benchmarks keep the default.)
gtest_discover_tests(kdskip_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1200 ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE")
