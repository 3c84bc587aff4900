# SPDX-License-Identifier: Apache-2.0
# Google Benchmark micro-benchmarks of the inner kernels (build/bench/kdskip_micro).
find_package(benchmark REQUIRED)
add_executable(kdskip_micro micro.cpp)
# White-box: the kernels are private headers of src/.
target_include_directories(kdskip_micro PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(kdskip_micro PRIVATE kdskip_core kdskip_render benchmark::benchmark)

# A TF edit of one channel of a 3-channel volume: the union's update against
# one channel's classify and all three's (build/bench/kdskip_channels).
add_executable(kdskip_channels channels.cpp)
target_include_directories(kdskip_channels PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(kdskip_channels PRIVATE kdskip_core kdskip_tools)
target_compile_definitions(kdskip_channels PRIVATE KDSKIP_DATA_DIR_DEFAULT="${KDSKIP_DATA_DIR}")

# The fast builder's label mode after one label toggle (bench/label_toggle.cpp).
add_executable(kdskip_label_toggle label_toggle.cpp)
target_include_directories(kdskip_label_toggle PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(kdskip_label_toggle PRIVATE kdskip_core)
