# SPDX-License-Identifier: Apache-2.0
# The install test (ctest: install_example): installs the build into a fresh
# prefix, then builds and runs examples/ against that prefix only, once with
# find_package(kdskip) (cmake/install-check) and once with pkg-config.
#   cmake -DKDSKIP_BINARY_DIR=<build> -DKDSKIP_SOURCE_DIR=<repo> -DWORK_DIR=<scratch>
#         -DCXX=<compiler> -P cmake/test_install.cmake
cmake_minimum_required(VERSION 3.20)
foreach(var KDSKIP_BINARY_DIR KDSKIP_SOURCE_DIR WORK_DIR CXX)
  if(NOT ${var})
    message(FATAL_ERROR "test_install.cmake needs -D${var}=...")
  endif()
endforeach()

# Runs a command; stops with its output if it fails. OUTPUT_VARIABLE out.
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " what "${ARGN}")
    message(FATAL_ERROR "failed (${rc}): ${what}\n${out}\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
run(${CMAKE_COMMAND} --install ${KDSKIP_BINARY_DIR} --prefix ${prefix})

# Nothing installed may point back into the source or build tree.
file(GLOB_RECURSE package_files ${prefix}/*.cmake ${prefix}/*.pc)
foreach(f IN LISTS package_files)
  file(READ ${f} text)
  foreach(tree ${KDSKIP_SOURCE_DIR} ${KDSKIP_BINARY_DIR})
    string(FIND "${text}" "${tree}" at)
    if(at GREATER -1)
      message(FATAL_ERROR "${f} refers to ${tree}")
    endif()
  endforeach()
endforeach()

# find_package(kdskip): the example and every installed header alone.
set(build ${WORK_DIR}/build)
run(${CMAKE_COMMAND} -S ${KDSKIP_SOURCE_DIR}/cmake/install-check -B ${build}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DKDSKIP_EXAMPLES_DIR=${KDSKIP_SOURCE_DIR}/examples)
file(STRINGS ${build}/CMakeCache.txt found REGEX "^kdskip_DIR:")
if(NOT found MATCHES "=${prefix}/")
  message(FATAL_ERROR "find_package(kdskip) did not find the installed package: ${found}")
endif()
run(${CMAKE_COMMAND} --build ${build} --parallel 2)
run(${build}/examples/walk_ray)
if(NOT out MATCHES "meets [0-9]+ leaves")
  message(FATAL_ERROR "walk_ray printed no walk:\n${out}")
endif()
message(STATUS "find_package(kdskip) in ${prefix}: walk_ray says\n${out}")

# pkg-config: the same example, one compiler call.
find_program(PKG_CONFIG_EXECUTABLE pkg-config)
if(PKG_CONFIG_EXECUTABLE)
  file(GLOB_RECURSE pc_file ${prefix}/kdskip.pc)
  get_filename_component(pc_dir "${pc_file}" DIRECTORY)
  set(ENV{PKG_CONFIG_PATH} ${pc_dir})
  run(${PKG_CONFIG_EXECUTABLE} --cflags --libs kdskip)
  separate_arguments(flags UNIX_COMMAND "${out}")
  run(${CXX} -std=c++20 -O1 ${KDSKIP_SOURCE_DIR}/examples/walk_ray.cpp ${flags} -o ${WORK_DIR}/walk_ray_pkg_config)
  run(${WORK_DIR}/walk_ray_pkg_config)
  message(STATUS "pkg-config --cflags --libs kdskip builds walk_ray too")
else()
  message(STATUS "pkg-config not found: its build of walk_ray not tried")
endif()
file(REMOVE_RECURSE ${WORK_DIR})
