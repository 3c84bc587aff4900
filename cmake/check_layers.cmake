# SPDX-License-Identifier: Apache-2.0
# Fails if a file includes a header of a layer above its own (the layers of
# cmake/kdskipLayers.cmake: each top folder of src/ is one), so that upward
# dependencies cannot creep in through headers that the linker never sees
# (inline code, templates), if a public header, the bindings or the example
# include a private one, and if a public header's out-of-line code lives in a
# folder above the one the table gives it: then a file allowed to include the
# header would call code above its layer (a call the linker does not catch
# inside kdskip::core, which is one library).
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

# The layer of a folder of src/: core:<folder>, render, gl, front, tools, or "".
function(layer_of_dir dir out)
  set(layer "")
  if(dir IN_LIST KDSKIP_CORE_DIRS)
    set(layer core:${dir})
  else()
    foreach(l render gl front tools)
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
set(all_dirs ${KDSKIP_CORE_DIRS} ${KDSKIP_RENDER_DIRS} ${KDSKIP_GL_DIRS} ${KDSKIP_FRONT_DIRS} ${KDSKIP_TOOLS_DIRS})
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
  elseif(from STREQUAL "front")
    if(to MATCHES "^core:" OR to STREQUAL "render" OR to STREQUAL "gl" OR to STREQUAL "front")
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

# --- where the code of each public header lives. A header "names" the
# classes it defines and the functions it declares at namespace scope (the
# style of include/kdskip: namespace contents at column 0); a .cpp of src/
# holds code of the header if it defines, at column 0, a member of one of
# those classes (`Tree::load(`) or one of those functions
# (`Box box_intersection(`).
set(not_names if for while switch return sizeof decltype alignof static_assert operator)
# The names that the lines of `file` starting at column 0 give: of those not
# matching `skip`, the group `group` of `pattern`, unless it is a keyword.
function(column0_names file skip pattern group out)
  file(STRINGS ${file} lines REGEX "^[A-Za-z_~]")
  set(names "")
  foreach(line IN LISTS lines)
    if(NOT line MATCHES "${skip}" AND line MATCHES "${pattern}")
      if(NOT CMAKE_MATCH_${group} IN_LIST not_names)
        list(APPEND names ${CMAKE_MATCH_${group}})
      endif()
    endif()
  endforeach()
  list(REMOVE_DUPLICATES names)
  set(${out} "${names}" PARENT_SCOPE)
endfunction()

# A header's names: the classes it defines (not those it only declares) and
# the functions it declares out of line.
function(names_of_header file out)
  column0_names(${file} "^$" "^(struct|class) +([A-Za-z_][A-Za-z0-9_]*)[^;]*$" 2 classes)
  column0_names(${file} "^(template|inline|static_assert|using|namespace|typedef|friend|enum|struct|class|extern)"
                "^[^(;={]*[^A-Za-z0-9_:]([A-Za-z_][A-Za-z0-9_]*)\\(" 1 functions)
  set(${out} ${classes} ${functions} PARENT_SCOPE)
endfunction()

# What a .cpp defines at column 0: for `Tree::load(` "Tree", for
# `Box box_intersection(` "box_intersection".
function(definitions_of_source file out)
  column0_names(${file} ";[ \t]*$|^(namespace|using|static_assert|template|typedef|extern|struct|class|enum|union|HWY_|#)"
                "^([^(;={]*[^A-Za-z0-9_:~])?([A-Za-z_][A-Za-z0-9_]*)((::[~A-Za-z_][A-Za-z0-9_]*)*)\\(" 2 defined)
  set(${out} ${defined} PARENT_SCOPE)
endfunction()

file(GLOB public_headers RELATIVE ${KDSKIP_SOURCE_DIR}/include/kdskip
     ${KDSKIP_SOURCE_DIR}/include/kdskip/*.hpp ${KDSKIP_SOURCE_DIR}/include/kdskip/*.hpp.in)
list(TRANSFORM public_headers REPLACE "\\.in$" "")
foreach(name IN LISTS public_headers)
  home_of_public(${name} home)
  if(home STREQUAL "")
    violation("include/kdskip/${name}: in no layer (add it to a KDSKIP_PUBLIC_HEADER_<folder> of cmake/kdskipLayers.cmake)")
  elseif(EXISTS ${KDSKIP_SOURCE_DIR}/include/kdskip/${name})
    names_of_header(${KDSKIP_SOURCE_DIR}/include/kdskip/${name} names_${name})
  endif()
endforeach()

file(GLOB_RECURSE files RELATIVE ${KDSKIP_SOURCE_DIR}
     ${KDSKIP_SOURCE_DIR}/include/*.hpp ${KDSKIP_SOURCE_DIR}/include/*.h
     ${KDSKIP_SOURCE_DIR}/src/*.hpp ${KDSKIP_SOURCE_DIR}/src/*.h ${KDSKIP_SOURCE_DIR}/src/*.cpp
     ${KDSKIP_SOURCE_DIR}/apps/*.hpp ${KDSKIP_SOURCE_DIR}/apps/*.cpp
     ${KDSKIP_SOURCE_DIR}/python/src/*.hpp ${KDSKIP_SOURCE_DIR}/python/src/*.cpp
     ${KDSKIP_SOURCE_DIR}/examples/*.hpp ${KDSKIP_SOURCE_DIR}/examples/*.cpp)
set(checked 0)
set(implemented 0)
foreach(rel IN LISTS files)
  layer_of_file(${rel} from from_public)
  if("${from}" STREQUAL "")
    violation("${rel}: in no layer (a new folder of src/? see cmake/kdskipLayers.cmake)")
    continue()
  endif()
  math(EXPR checked "${checked} + 1")
  set(defined "")
  if(rel MATCHES "^src/.*\\.cpp$")
    definitions_of_source(${KDSKIP_SOURCE_DIR}/${rel} defined)
  endif()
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
  # The code of a public header, found here (whether the file includes the
  # header itself or through another): this folder must be one that the
  # header's own layer may include (for base: none, base is header-only).
  foreach(name IN LISTS public_headers)
    if(NOT defined OR NOT names_${name})
      continue()
    endif()
    list(JOIN names_${name} "|" names)
    set(hits ${defined})
    list(FILTER hits INCLUDE REGEX "^(${names})$")
    if(hits)
      math(EXPR implemented "${implemented} + 1")
      layer_of_include(kdskip/${name} to to_public)
      if(KDSKIP_LAYERS_VERBOSE)
        message(STATUS "${rel} holds code of kdskip/${name} (${to}): ${hits}")
      endif()
      may_include(${to} FALSE ${from} FALSE below)
      if(NOT below)
        list(JOIN hits ", " hits)
        violation("${rel} (${from}) holds code of kdskip/${name} (${hits}), whose layer is ${to}: a header's code must live in its own folder or below")
      endif()
    endif()
  endforeach()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "kdskip: ${violations} violation(s) of the layers of cmake/kdskipLayers.cmake")
endif()
message(STATUS "kdskip: the includes of ${checked} files respect the layers, and so do the ${implemented} places where public headers have their code")
