cmake_minimum_required(VERSION 3.20)
project(kdskip VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(KDSKIP_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(KDSKIP_TESTS "Build the tests" ON)
option(KDSKIP_BENCH "Build the Google Benchmark micro-benchmarks" ON)
# x86-64-v3 = AVX2, BMI2, POPCNT, FMA: every x86 server of the last decade.
set(KDSKIP_ARCH "x86-64-v3" CACHE STRING "-march value (empty for the compiler default)")

find_package(OpenMP REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(hwy REQUIRED)  # Google Highway: SIMD with runtime dispatch (src/util/simd.hpp)

add_compile_options(-Wall -Wextra -Wpedantic)
if(KDSKIP_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_compile_options(-march=${KDSKIP_ARCH})
endif()
if(KDSKIP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

file(GLOB_RECURSE KDSKIP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(kdskip STATIC ${KDSKIP_SOURCES})
target_include_directories(kdskip PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(kdskip PUBLIC OpenMP::OpenMP_CXX PRIVATE hwy::hwy ZLIB::ZLIB PNG::PNG nlohmann_json::nlohmann_json)
# The SIMD targets the kernels are compiled for (Highway's foreach_target):
# scalar baseline, SSE4, AVX2, AVX-512. Not SSSE3: it would add a fifth copy
# of every kernel (compile time) for CPUs older than 2008.
target_compile_definitions(kdskip PRIVATE HWY_DISABLED_TARGETS=HWY_SSSE3)

add_executable(kdskip_cli apps/kdskip.cpp apps/commands.cpp apps/bench_command.cpp apps/render_command.cpp)
set_target_properties(kdskip_cli PROPERTIES OUTPUT_NAME kdskip)
target_include_directories(kdskip_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(kdskip_cli PRIVATE kdskip CLI11::CLI11 nlohmann_json::nlohmann_json)

if(KDSKIP_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SKBUILD)  # pip install . (pyproject.toml): the Python module
  add_subdirectory(python)
endif()
if(KDSKIP_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
