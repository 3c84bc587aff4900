# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.20)
project(kdskip VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Every float operation rounds as written: no fused multiply-adds formed by
# the compiler (GCC fuses across statements by default where the target has
# FMA, Clang within expressions). The renderer's lossless skipping needs it:
# a sample's cell is computed both in SIMD and in scalar code (leaps, counts)
# and the two must agree, bit for bit (src/render/march.hpp).
add_compile_options($<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-ffp-contract=off>)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(KDSKIP_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(KDSKIP_FUZZ "Build the libFuzzer targets of fuzz/ (clang only; make fuzz)" OFF)
option(KDSKIP_TESTS "Build the tests" ON)
option(KDSKIP_BENCH "Build the Google Benchmark micro-benchmarks" ON)
# The default build runs on any x86-64: Highway picks AVX2 / AVX-512 at run
# time (src/util/simd.hpp). A -march value here tunes everything to one CPU
# and the binary may then die with SIGILL elsewhere.
set(KDSKIP_GL AUTO CACHE STRING "The OpenGL ray caster (--device gl): AUTO (when epoxy and EGL are found), ON, OFF")
set_property(CACHE KDSKIP_GL PROPERTY STRINGS AUTO ON OFF)
set(KDSKIP_ARCH "" CACHE STRING "-march value for a build tuned to one CPU (empty: any x86-64)")
# Real volumes for the data-dependent tests (env KDSKIP_DATA_DIR overrides it
# when the tests run).
get_filename_component(kdskip_default_data_dir "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
set(KDSKIP_DATA_DIR "${kdskip_default_data_dir}" CACHE PATH "Folder of the real volumes the tests use")
# pip install . builds only the Python module; everything else installs the
# C++ package (libraries, headers, CMake and pkg-config files, the CLI).
if(SKBUILD)
  set(kdskip_install_default OFF)
else()
  set(kdskip_install_default ON)
endif()
option(KDSKIP_INSTALL "Install rules for the C++ package" ${kdskip_install_default})

find_package(Threads REQUIRED)  # the thread pool of src/util/thread_pool.cpp
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(hwy REQUIRED)  # Google Highway: SIMD with runtime dispatch (src/util/simd.hpp)
find_package(TIFF REQUIRED)   # TIFF stacks (src/io/tiff.cpp)
find_package(EXPAT REQUIRED)  # the XML of .vti files (src/io/vti.cpp)
# HDF5 (src/io/hdf5.cpp) through pkg-config: CMake's FindHDF5 needs the C
# language enabled, here and in every project that finds the installed
# package (kdskipConfig.cmake), and pkg-config does not.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
# DICOM series (src/io/dicom.cpp). GDCM's config would look for VTK unless
# told not to; its exports also name GDCM's command-line tools, which
# Debian ships in another package, and it says so in a dozen STATUS lines:
# silenced, since only its libraries are used.
set(GDCM_SKIP_USE_VTK ON)
set(kdskip_log_level "${CMAKE_MESSAGE_LOG_LEVEL}")
set(CMAKE_MESSAGE_LOG_LEVEL NOTICE)
find_package(GDCM REQUIRED)
set(CMAKE_MESSAGE_LOG_LEVEL "${kdskip_log_level}")
# Zarr's chunk codecs (src/io/zarr_codecs.cpp): libzstd's CMake config;
# libblosc has only a pkg-config file (Debian: libzstd-dev, libblosc-dev).
find_package(zstd CONFIG REQUIRED)
pkg_check_modules(BLOSC REQUIRED IMPORTED_TARGET blosc)
# The GL path (src/gl): epoxy loads EGL and GL at run time; EGL's headers.
set(KDSKIP_GL_ENABLED OFF)
if(NOT KDSKIP_GL STREQUAL "OFF")
  find_package(PkgConfig)
  if(PkgConfig_FOUND)
    pkg_check_modules(EPOXY IMPORTED_TARGET epoxy)
    pkg_check_modules(EGL IMPORTED_TARGET egl)
  endif()
  if(EPOXY_FOUND AND EGL_FOUND)
    set(KDSKIP_GL_ENABLED ON)
  elseif(KDSKIP_GL STREQUAL "ON")
    message(FATAL_ERROR "KDSKIP_GL=ON needs libepoxy-dev and libegl-dev (pkg-config epoxy, egl)")
  else()
    message(STATUS "kdskip: no epoxy/EGL found, building without the GL ray caster (--device gl)")
  endif()
endif()

add_compile_options(-Wall -Wextra -Wpedantic)
if(KDSKIP_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_compile_options(-march=${KDSKIP_ARCH})
endif()
if(KDSKIP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(KDSKIP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "KDSKIP_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++)")
  endif()
  # Everything instrumented for libFuzzer's coverage and checked by the
  # sanitizers; fuzz/ links libFuzzer itself into its targets.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
include(cmake/kdskipLayers.cmake)
kdskip_check_layer_dirs()

# --- the libraries, one per layer (cmake/kdskipLayers.cmake says which file
# is in which). Each links only the ones below it, so that an upward call
# does not link (see kdskip_layer_links_alone below) and check_layers.cmake
# rejects an upward #include.
function(kdskip_add_layer target layer export_name)
  kdskip_layer_sources(${layer} sources)
  add_library(${target} STATIC ${sources})
  add_library(kdskip::${export_name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src)
endfunction()

# kdskip::core: volumes, procedural volumes, TFs, trees, occupancy, the
# builders, and the helpers of src/util they use (parallel, timer, simd).
kdskip_add_layer(kdskip_core core core)
target_compile_features(kdskip_core PUBLIC cxx_std_20)  # the public headers need it
target_include_directories(kdskip_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(kdskip_core PUBLIC Threads::Threads PRIVATE hwy::hwy ZLIB::ZLIB TIFF::TIFF EXPAT::EXPAT PkgConfig::HDF5 gdcmMSFF
                                             zstd::libzstd_shared PkgConfig::BLOSC)
# The SIMD targets the kernels are compiled for (Highway's foreach_target):
# scalar baseline, SSE4, AVX2, AVX-512. Not SSSE3: it would add a fifth copy
# of every kernel (compile time) for CPUs older than 2008. Every target that
# compiles foreach_target files must agree (kdskip_render, kdskip_tools too).
set(KDSKIP_HWY_DEFINITIONS HWY_DISABLED_TARGETS=HWY_SSSE3)
target_compile_definitions(kdskip_core PRIVATE ${KDSKIP_HWY_DEFINITIONS})
# nlohmann_json is header-only and used inside only: its headers, not a link
# dependency of the installed package.
target_include_directories(kdskip_core SYSTEM PRIVATE
                           $<TARGET_PROPERTY:nlohmann_json::nlohmann_json,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(kdskip_core PRIVATE
                           $<TARGET_PROPERTY:nlohmann_json::nlohmann_json,INTERFACE_COMPILE_DEFINITIONS>)
# kdskip/version.hpp, generated from project(VERSION): the one place the version is set.
configure_file(include/kdskip/version.hpp.in ${PROJECT_BINARY_DIR}/include/kdskip/version.hpp @ONLY)
target_include_directories(kdskip_core PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)

# kdskip::render: the CPU ray caster (include/kdskip/render.hpp).
kdskip_add_layer(kdskip_render render render)
target_link_libraries(kdskip_render PUBLIC kdskip_core PRIVATE hwy::hwy)
target_compile_definitions(kdskip_render PRIVATE ${KDSKIP_HWY_DEFINITIONS})

# kdskip::gl: the OpenGL ray caster (include/kdskip/gl.hpp).
kdskip_add_layer(kdskip_gl gl gl)
target_link_libraries(kdskip_gl PUBLIC kdskip_render kdskip_core)
if(KDSKIP_GL_ENABLED)
  target_link_libraries(kdskip_gl PRIVATE PkgConfig::EPOXY ${CMAKE_DL_LIBS})
  target_include_directories(kdskip_gl PRIVATE $<TARGET_PROPERTY:PkgConfig::EGL,INTERFACE_INCLUDE_DIRECTORIES>)
endif()

# kdskip::front: make_renderer, the one way every frontend makes a renderer
# of either device (include/kdskip/front.hpp).
kdskip_add_layer(kdskip_front front front)
target_link_libraries(kdskip_front PUBLIC kdskip_gl kdskip_render kdskip_core)

# kdskip::tools: reports (JSON), charts, PNG and the read pass, shared by the
# CLI, the tests and the benchmarks; headers in src/tools, not installed.
kdskip_add_layer(kdskip_tools tools tools)
target_include_directories(kdskip_tools PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(kdskip_tools PUBLIC kdskip_core kdskip_render kdskip_gl kdskip_front nlohmann_json::nlohmann_json PRIVATE PNG::PNG hwy::hwy)
target_compile_definitions(kdskip_tools PRIVATE ${KDSKIP_HWY_DEFINITIONS})

# The linker's half of the layering: each library, all of its objects, links
# with only the layers below it. An undefined reference here is a call to a
# layer above.
file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/layer_links_alone.cpp CONTENT "int main() { return 0; }\n")
foreach(layer core render gl front)
  add_executable(kdskip_${layer}_links_alone ${PROJECT_BINARY_DIR}/layer_links_alone.cpp)
  if(CMAKE_VERSION VERSION_GREATER_EQUAL 3.24)
    target_link_libraries(kdskip_${layer}_links_alone PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,kdskip_${layer}>")
  else()
    target_link_libraries(kdskip_${layer}_links_alone PRIVATE -Wl,--whole-archive kdskip_${layer} -Wl,--no-whole-archive)
  endif()
endforeach()

# --- the CLI: public headers and the tools only (cmake/check_layers.cmake).
# The option helpers and commands that kdskip-mpi shares are one object library.
set(KDSKIP_CLI_SHARED ${PROJECT_SOURCE_DIR}/apps/commands.cpp ${PROJECT_SOURCE_DIR}/apps/input.cpp
                      ${PROJECT_SOURCE_DIR}/apps/build_command.cpp ${PROJECT_SOURCE_DIR}/apps/render_command.cpp
                      ${PROJECT_SOURCE_DIR}/apps/gl_command.cpp)
add_library(kdskip_cli_shared OBJECT ${KDSKIP_CLI_SHARED})
target_link_libraries(kdskip_cli_shared PUBLIC kdskip_core kdskip_render kdskip_tools CLI11::CLI11 nlohmann_json::nlohmann_json)
file(GLOB KDSKIP_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/*.cpp)
list(REMOVE_ITEM KDSKIP_CLI_SOURCES ${KDSKIP_CLI_SHARED})
add_executable(kdskip_cli ${KDSKIP_CLI_SOURCES} $<TARGET_OBJECTS:kdskip_cli_shared>)
set_target_properties(kdskip_cli PROPERTIES OUTPUT_NAME kdskip)
target_link_libraries(kdskip_cli PRIVATE kdskip_cli_shared)
# The commands' files compiled together (a unity build): each one parses
# CLI11 and nlohmann-json, most of its compile time, so that `make demo`
# compiles those headers a few times instead of once per command.
set_target_properties(kdskip_cli_shared kdskip_cli PROPERTIES UNITY_BUILD ON)
include(cmake/kdskipViewer.cmake)  # `kdskip view`, where GLFW and Dear ImGui are found
kdskip_add_viewer(kdskip_cli)

# --- kdskip-mpi (apps/mpi/, docs/distributed.md): build and render over MPI,
# built when CMake finds MPI (Debian: libopenmpi-dev openmpi-bin). The
# libraries never depend on MPI.
if(NOT SKBUILD)  # (pip install . builds the Python module only)
  find_package(MPI COMPONENTS CXX QUIET)
endif()
if(MPI_CXX_FOUND AND NOT SKBUILD)
  file(GLOB KDSKIP_MPI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/mpi/*.cpp)
  add_executable(kdskip_mpi ${KDSKIP_MPI_SOURCES} $<TARGET_OBJECTS:kdskip_cli_shared>)
  set_target_properties(kdskip_mpi PROPERTIES OUTPUT_NAME kdskip-mpi)
  target_include_directories(kdskip_mpi PRIVATE ${PROJECT_SOURCE_DIR}/apps)
  target_link_libraries(kdskip_mpi PRIVATE kdskip_cli_shared MPI::MPI_CXX)
  if(KDSKIP_INSTALL)
    install(TARGETS kdskip_mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
  message(STATUS "kdskip-mpi: built (MPI ${MPI_CXX_VERSION})")
else()
  message(STATUS "kdskip-mpi: MPI not found, not built")
endif()

if(KDSKIP_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(KDSKIP_FUZZ)
  add_subdirectory(fuzz)
endif()
if(SKBUILD)  # pip install . (pyproject.toml): the Python module
  add_subdirectory(python)
endif()
if(KDSKIP_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

# --- cmake --install: find_package(kdskip) gives kdskip::core and
# kdskip::render; pkg-config --cflags --libs kdskip gives both.
if(KDSKIP_INSTALL)
  include(CMakePackageConfigHelpers)
  set(KDSKIP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/kdskip)
  install(TARGETS kdskip_core kdskip_render EXPORT kdskipTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(TARGETS kdskip_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/kdskip DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp" PATTERN "*.h"
          PATTERN "gl.hpp" EXCLUDE PATTERN "front.hpp" EXCLUDE)  # kdskip_gl and kdskip_front are not installed (yet): built with the CLI and Python module
  install(FILES ${PROJECT_BINARY_DIR}/include/kdskip/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/kdskip)
  install(EXPORT kdskipTargets NAMESPACE kdskip:: DESTINATION ${KDSKIP_CMAKE_DIR})
  configure_package_config_file(cmake/kdskipConfig.cmake.in ${PROJECT_BINARY_DIR}/kdskipConfig.cmake
                                INSTALL_DESTINATION ${KDSKIP_CMAKE_DIR})
  # 0.x: a new minor version may change the API.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/kdskipConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/kdskipConfig.cmake ${PROJECT_BINARY_DIR}/kdskipConfigVersion.cmake
          DESTINATION ${KDSKIP_CMAKE_DIR})
  # kdskip.pc finds its prefix from where it lies, so the package stays
  # valid wherever cmake --install --prefix puts it.
  file(RELATIVE_PATH KDSKIP_PC_TO_PREFIX ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
  string(REGEX REPLACE "/$" "" KDSKIP_PC_TO_PREFIX "${KDSKIP_PC_TO_PREFIX}")
  configure_file(cmake/kdskip.pc.in ${PROJECT_BINARY_DIR}/kdskip.pc @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/kdskip.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
  install(FILES LICENSE README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
endif()
