# SPDX-License-Identifier: Apache-2.0
# The example as a project of its own, built against an installed kdskip:
#   cmake --install build --prefix /opt/kdskip
#   cmake -S examples -B build-example -DCMAKE_PREFIX_PATH=/opt/kdskip
#   cmake --build build-example && build-example/walk_ray
cmake_minimum_required(VERSION 3.20)
project(kdskip_examples LANGUAGES CXX)

find_package(kdskip 0.1 REQUIRED)

add_executable(walk_ray walk_ray.cpp)
target_link_libraries(walk_ray PRIVATE kdskip::core)
