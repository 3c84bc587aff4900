# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets (KDSKIP_FUZZ=ON, clang only; `make fuzz`). The whole
# build is instrumented for coverage and AddressSanitizer + UBSan by the top
# CMakeLists; here the targets link libFuzzer's main.
set(KDSKIP_FUZZ_TARGETS fuzz_raw_name fuzz_nrrd fuzz_nifti fuzz_gzip fuzz_tf_json fuzz_tree_file fuzz_cli)
foreach(target IN LISTS KDSKIP_FUZZ_TARGETS)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE kdskip_core)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
# The CLI target: the real main of apps/, renamed, returning after parsing.
file(GLOB kdskip_fuzz_cli_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/*.cpp)
target_sources(fuzz_cli PRIVATE ${kdskip_fuzz_cli_sources})
target_compile_definitions(fuzz_cli PRIVATE main=kdskip_cli_main KDSKIP_CLI_PARSE_ONLY)
target_link_libraries(fuzz_cli PRIVATE kdskip_render kdskip_tools CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE kdskip_core ZLIB::ZLIB)

add_custom_target(fuzz_all DEPENDS ${KDSKIP_FUZZ_TARGETS} fuzz_make_seeds)
