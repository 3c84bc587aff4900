# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets (KDSKIP_FUZZ=ON, clang only; `make fuzz`). The whole
# build is instrumented for coverage and AddressSanitizer + UBSan by the top
# CMakeLists; here the targets link libFuzzer's main.
set(KDSKIP_FUZZ_TARGETS fuzz_raw_name fuzz_nrrd fuzz_nifti fuzz_gzip fuzz_tiff fuzz_vti fuzz_metaimage fuzz_hdf5 fuzz_dicom fuzz_tf_json
    fuzz_tree_file fuzz_cli fuzz_zarr)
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

# The viewer's script parser (apps/view/script.cpp: JSON to actions, no
# window, GLFW or Dear ImGui), through parse_script. Appended to the list
# after the loop above, which links every listed target by name alone.
list(APPEND KDSKIP_FUZZ_TARGETS fuzz_view_script)
add_executable(fuzz_view_script fuzz_view_script.cpp ${PROJECT_SOURCE_DIR}/apps/view/script.cpp)
target_include_directories(fuzz_view_script PRIVATE ${PROJECT_SOURCE_DIR}/apps ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(fuzz_view_script PRIVATE kdskip_core nlohmann_json::nlohmann_json)
target_link_options(fuzz_view_script PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE kdskip_core ZLIB::ZLIB TIFF::TIFF PkgConfig::HDF5 gdcmMSFF zstd::libzstd_shared
                      PkgConfig::BLOSC)

add_custom_target(fuzz_all DEPENDS ${KDSKIP_FUZZ_TARGETS} fuzz_make_seeds)
