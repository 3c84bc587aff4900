# SPDX-License-Identifier: Apache-2.0
# Google Benchmark micro-benchmarks of the inner kernels (build/bench/kdskip_micro).
find_package(benchmark REQUIRED)
add_executable(kdskip_micro micro.cpp)
# White-box: the kernels are private headers of src/.
target_include_directories(kdskip_micro PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(kdskip_micro PRIVATE kdskip_core kdskip_render benchmark::benchmark)
