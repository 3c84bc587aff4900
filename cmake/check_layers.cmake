# SPDX-License-Identifier: Apache-2.0
# Fails if a file includes a header of a layer above its own (the layers of
# cmake/kdskipLayers.cmake: each top folder of src/ is one), so that upward
# dependencies cannot creep in through headers that the linker never sees
# (inline code, templates), and if a public header, the bindings or the
# example include a private one.
#   cmake -DKDSKIP_SOURCE_DIR=<repo> -P cmake/check_layers.cmake
# tests/ and bench/ are white-box and may include anything.
cmake_minimum_required(VERSION 3.20)
if(NOT KDSKIP_SOURCE_DIR)
  get_filename_component(KDSKIP_SOURCE_DIR ${CMAKE_CURRENT_LIST_DIR}/.. ABSOLUTE)
endif()
set(PROJECT_SOURCE_DIR ${KDSKIP_SOURCE_DIR})
include(${CMAKE_CURRENT_LIST_DIR}/kdskipLayers.cmake)

# Known exceptions, "file:included header", each with the change that ends it.
set(exceptions)

set(violations 0)
macro(violation text)
  message(SEND_ERROR "${text}")
  math(EXPR violations "${violations} + 1")
endmacro()

# The layer of a folder of src/: core:<folder>, render, gl, tools, or "".
function(layer_of_dir dir out)
  set(layer "")
  if(dir IN_LIST KDSKIP_CORE_DIRS)
    set(layer core:${dir})
  else()
    foreach(l render gl tools)
      kdskip_layer_dirs(${l} dirs)
      if(dir IN_LIST dirs)
        set(layer ${l})
      endif()
    endforeach()
  endif()
  set(${out} "${layer}" PARENT_SCOPE)
endfunction()

# The folder of src/ that a public header belongs to (KDSKIP_PUBLIC_HEADER_<dir>),
# "base", or "" if the table does not name it.
set(all_dirs ${KDSKIP_CORE_DIRS} ${KDSKIP_RENDER_DIRS} ${KDSKIP_GL_DIRS} ${KDSKIP_TOOLS_DIRS})
function(home_of_public name out)
  set(home "")
  if(name IN_LIST KDSKIP_PUBLIC_HEADERS_BASE)
    set(home base)
  endif()
  foreach(dir IN LISTS all_dirs)
    if(name IN_LIST KDSKIP_PUBLIC_HEADER_${dir})
      set(home ${dir})
    endif()
  endforeach()
  set(${out} "${home}" PARENT_SCOPE)
endfunction()

# The layer of a header as an #include names it ("kdskip/x.hpp",
# "builders/split.hpp"): base, core:<folder>, render, gl, tools, or "" (a
# system header or one of the including folder). `public` says whether it is
# a header of include/kdskip.
function(layer_of_include path out_layer out_public)
  set(layer "")
  set(public FALSE)
  if(path MATCHES "^kdskip/(.+)$")
    set(public TRUE)
    home_of_public(${CMAKE_MATCH_1} home)
    if(home STREQUAL "base")
      set(layer base)
    elseif(NOT home STREQUAL "")
      layer_of_dir(${home} layer)
    endif()
  elseif(path MATCHES "^([a-z_]+)/")
    layer_of_dir(${CMAKE_MATCH_1} layer)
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
    set(ok TRUE)  # header-only vocabulary, for everyone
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
  elseif(from STREQUAL "gl")
    if(to MATCHES "^core:" OR to STREQUAL "render" OR to STREQUAL "gl")
      set(ok TRUE)
    endif()
  elseif(from STREQUAL "tools")
    set(ok TRUE)  # the top library: anything below
  elseif(from STREQUAL "apps")
    # public headers, core's helpers (src/util) and the tools, not the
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

file(GLOB public_headers RELATIVE ${KDSKIP_SOURCE_DIR}/include/kdskip
     ${KDSKIP_SOURCE_DIR}/include/kdskip/*.hpp ${KDSKIP_SOURCE_DIR}/include/kdskip/*.hpp.in)
foreach(name IN LISTS public_headers)
  string(REGEX REPLACE "\\.in$" "" name ${name})
  home_of_public(${name} home)
  if(home STREQUAL "")
    violation("include/kdskip/${name}: in no layer (add it to a KDSKIP_PUBLIC_HEADER_<folder> of cmake/kdskipLayers.cmake)")
  endif()
endforeach()

file(GLOB_RECURSE files RELATIVE ${KDSKIP_SOURCE_DIR}
     ${KDSKIP_SOURCE_DIR}/include/*.hpp ${KDSKIP_SOURCE_DIR}/include/*.h
     ${KDSKIP_SOURCE_DIR}/src/*.hpp ${KDSKIP_SOURCE_DIR}/src/*.h ${KDSKIP_SOURCE_DIR}/src/*.cpp
     ${KDSKIP_SOURCE_DIR}/apps/*.hpp ${KDSKIP_SOURCE_DIR}/apps/*.cpp
     ${KDSKIP_SOURCE_DIR}/python/src/*.hpp ${KDSKIP_SOURCE_DIR}/python/src/*.cpp
     ${KDSKIP_SOURCE_DIR}/examples/*.hpp ${KDSKIP_SOURCE_DIR}/examples/*.cpp)
set(checked 0)
foreach(rel IN LISTS files)
  layer_of_file(${rel} from from_public)
  if("${from}" STREQUAL "")
    violation("${rel}: in no layer (a new folder of src/? see cmake/kdskipLayers.cmake)")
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
    if(inc MATCHES "^kdskip/(.+)$" AND "${to}" STREQUAL "")
      violation("${rel} includes ${inc}, a header in no layer")
      continue()
    endif()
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
      violation("${rel} (${what}) includes ${inc} (${whom}): an upward or private dependency")
      continue()
    endif()
  endforeach()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "kdskip: ${violations} violation(s) of the layers of cmake/kdskipLayers.cmake")
endif()
message(STATUS "kdskip: the includes of ${checked} files respect the layers")
