# SPDX-License-Identifier: Apache-2.0
# Fails if a file includes a header of a layer above its own (the layers of
# cmake/kdskipLayers.cmake), so that upward dependencies cannot creep in
# through headers that the linker never sees (inline code, templates), and
# if a public header, the bindings or the example include a private one.
#   cmake -DKDSKIP_SOURCE_DIR=<repo> -P cmake/check_layers.cmake
# tests/ and bench/ are white-box and may include anything.
cmake_minimum_required(VERSION 3.20)
if(NOT KDSKIP_SOURCE_DIR)
  get_filename_component(KDSKIP_SOURCE_DIR ${CMAKE_CURRENT_LIST_DIR}/.. ABSOLUTE)
endif()
set(PROJECT_SOURCE_DIR ${KDSKIP_SOURCE_DIR})
include(${CMAKE_CURRENT_LIST_DIR}/kdskipLayers.cmake)

# Known exceptions, "file:included header", each with the change that ends it.
set(exceptions
  # --read-pass (a benchmark) reaches into the fast builder; it leaves the
  # library when fast.cpp is split by concern (issue 10, item 6).
  "apps/commands.cpp:builders/fast.hpp")

# The layer of a header as an #include names it ("kdskip/x.hpp",
# "builders/split.hpp"): base, core:<folder>, render, tools, or "" (a
# system header or one of the including folder). `public` says whether it is
# a header of include/kdskip.
function(layer_of_include path out_layer out_public)
  set(layer "")
  set(public FALSE)
  if(path MATCHES "^kdskip/(.+)$")
    set(public TRUE)
    set(name ${CMAKE_MATCH_1})
    set(layer base)
    foreach(dir IN LISTS KDSKIP_CORE_DIRS KDSKIP_RENDER_DIRS)
      if(name IN_LIST KDSKIP_PUBLIC_HEADER_${dir})
        set(layer core:${dir})
      endif()
    endforeach()
    if(name IN_LIST KDSKIP_PUBLIC_HEADER_render)
      set(layer render)
    endif()
  elseif(path MATCHES "^([a-z_]+)/([^/.]+)")
    set(dir ${CMAKE_MATCH_1})
    set(stem ${CMAKE_MATCH_2})
    if(dir STREQUAL "util" AND stem IN_LIST KDSKIP_TOOLS_UTIL_STEMS)
      set(layer tools)
    elseif(dir IN_LIST KDSKIP_CORE_DIRS)
      set(layer core:${dir})
    elseif(dir IN_LIST KDSKIP_RENDER_DIRS)
      set(layer render)
    elseif(dir IN_LIST KDSKIP_TOOLS_DIRS)
      set(layer tools)
    endif()
  endif()
  set(${out_layer} "${layer}" PARENT_SCOPE)
  set(${out_public} "${public}" PARENT_SCOPE)
endfunction()

# The layer of a file of the tree (path relative to the repository).
function(layer_of_file rel out_layer out_public)
  set(layer "")
  set(public FALSE)
  if(rel MATCHES "^include/(kdskip/.+)$")
    layer_of_include("${CMAKE_MATCH_1}" layer public)
  elseif(rel MATCHES "^src/(.+)$")
    layer_of_include("${CMAKE_MATCH_1}" layer public)
  elseif(rel MATCHES "^apps/")
    set(layer apps)
  elseif(rel MATCHES "^python/src/")
    set(layer bindings)
  elseif(rel MATCHES "^examples/")
    set(layer example)
  endif()
  set(${out_layer} "${layer}" PARENT_SCOPE)
  set(${out_public} "${public}" PARENT_SCOPE)
endfunction()

# Whether a file of layer `from` may include a header of layer `to`.
function(may_include from from_public to to_public out)
  set(ok FALSE)
  if(from_public AND NOT to_public)
    # a public header must compile where only include/ is installed
  elseif(to STREQUAL "base")
    set(ok TRUE)  # core's vocabulary, for everyone
  elseif(from MATCHES "^core:(.+)$")
    set(dir ${CMAKE_MATCH_1})
    if(to STREQUAL from)
      set(ok TRUE)
    elseif(to MATCHES "^core:(.+)$" AND CMAKE_MATCH_1 IN_LIST KDSKIP_CORE_ALLOWED_${dir})
      set(ok TRUE)
    endif()
  elseif(from STREQUAL "base")
    # base includes base only (handled above)
  elseif(from STREQUAL "render")
    if(to MATCHES "^core:" OR to STREQUAL "render")
      set(ok TRUE)
    endif()
  elseif(from STREQUAL "tools")
    set(ok TRUE)  # the top library: anything below
  elseif(from STREQUAL "apps")
    # public headers and src/util (core's helpers and the tools), not the
    # private headers of io, tf, occupancy, builders or render
    if(to_public OR to STREQUAL "core:util" OR to STREQUAL "tools")
      set(ok TRUE)
    endif()
  elseif(from STREQUAL "bindings")
    # public headers and the tools' serialisers (the dicts' field names)
    if(to_public OR to STREQUAL "tools")
      set(ok TRUE)
    endif()
  elseif(from STREQUAL "example")
    set(ok ${to_public})
  endif()
  set(${out} "${ok}" PARENT_SCOPE)
endfunction()

file(GLOB_RECURSE files RELATIVE ${KDSKIP_SOURCE_DIR}
     ${KDSKIP_SOURCE_DIR}/include/*.hpp ${KDSKIP_SOURCE_DIR}/include/*.h
     ${KDSKIP_SOURCE_DIR}/src/*.hpp ${KDSKIP_SOURCE_DIR}/src/*.h ${KDSKIP_SOURCE_DIR}/src/*.cpp
     ${KDSKIP_SOURCE_DIR}/apps/*.hpp ${KDSKIP_SOURCE_DIR}/apps/*.cpp
     ${KDSKIP_SOURCE_DIR}/python/src/*.hpp ${KDSKIP_SOURCE_DIR}/python/src/*.cpp
     ${KDSKIP_SOURCE_DIR}/examples/*.hpp ${KDSKIP_SOURCE_DIR}/examples/*.cpp)
set(violations 0)
set(checked 0)
foreach(rel IN LISTS files)
  layer_of_file(${rel} from from_public)
  if("${from}" STREQUAL "")
    message(SEND_ERROR "${rel}: in no layer (a new folder of src/? see cmake/kdskipLayers.cmake)")
    math(EXPR violations "${violations} + 1")
    continue()
  endif()
  math(EXPR checked "${checked} + 1")
  file(STRINGS ${KDSKIP_SOURCE_DIR}/${rel} lines REGEX "^[ \t]*#[ \t]*include[ \t]*[\"<]")
  foreach(line IN LISTS lines)
    if(NOT line MATCHES "#[ \t]*include[ \t]*[\"<]([^\">]+)[\">]")
      continue()
    endif()
    set(inc ${CMAKE_MATCH_1})
    layer_of_include(${inc} to to_public)
    if("${to}" STREQUAL "" OR "${rel}:${inc}" IN_LIST exceptions)
      continue()  # a system header, one of the same folder, or a known exception
    endif()
    may_include(${from} ${from_public} ${to} ${to_public} ok)
    if(NOT ok)
      set(what "${from}")
      if(from_public)
        set(what "public, ${from}")
      endif()
      set(whom "${to}")
      if(NOT to_public)
        set(whom "private, ${to}")
      endif()
      message(SEND_ERROR "${rel} (${what}) includes ${inc} (${whom}): an upward or private dependency")
      math(EXPR violations "${violations} + 1")
    endif()
  endforeach()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "kdskip: ${violations} include(s) break the layers of cmake/kdskipLayers.cmake")
endif()
message(STATUS "kdskip: the includes of ${checked} files respect the layers")
