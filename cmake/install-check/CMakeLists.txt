# SPDX-License-Identifier: Apache-2.0
# Built by cmake/test_install.cmake against an installed kdskip only: the
# example exactly as a user builds it, and every installed header compiled
# on its own (a public header that needs a private one fails here).
cmake_minimum_required(VERSION 3.20)
project(kdskip_install_check LANGUAGES CXX)

find_package(kdskip REQUIRED)
add_subdirectory(${KDSKIP_EXAMPLES_DIR} examples)

get_target_property(include_dirs kdskip::core INTERFACE_INCLUDE_DIRECTORIES)
list(GET include_dirs 0 include_dir)
file(GLOB headers RELATIVE ${include_dir} ${include_dir}/kdskip/*.hpp ${include_dir}/kdskip/*.h)
if(NOT headers)
  message(FATAL_ERROR "no headers installed in ${include_dir}/kdskip")
endif()
set(units "")
foreach(header IN LISTS headers)
  string(MAKE_C_IDENTIFIER ${header} name)
  file(WRITE ${CMAKE_BINARY_DIR}/headers/${name}.cpp "#include <${header}>\n")
  list(APPEND units ${CMAKE_BINARY_DIR}/headers/${name}.cpp)
endforeach()
add_library(installed_headers_compile_alone OBJECT ${units})
target_link_libraries(installed_headers_compile_alone PRIVATE kdskip::core)
