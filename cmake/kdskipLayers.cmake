# SPDX-License-Identifier: Apache-2.0
# The layers of kdskip and which files belong to each: the one table that
# both the build (which source goes into which library) and the include
# check (cmake/check_layers.cmake) read.
#
#   kdskip::core    src/util (but the tools), src/io, src/tf, src/tree,
#                   src/occupancy, src/builders; the public headers but
#                   render.hpp
#   kdskip::render  src/render; include/kdskip/render.hpp
#   kdskip::gl      src/gl; include/kdskip/gl.hpp: the OpenGL ray caster
#                   (without epoxy/EGL, only src/gl/unavailable.cpp)
#   kdskip::front   src/front; include/kdskip/front.hpp: one way to make a
#                   renderer of either device (not installed, as gl)
#   kdskip::tools   src/util/{report,chart,png}, src/tools: what the CLI,
#                   tests and benchmarks share (not installed)
#   apps/           the CLI: public headers, src/util and its own files
#
# A library may use only the ones above it in this list (core < render <
# gl < front < tools); a new top folder of src/ must be added here, or configuring stops.

# Folders of src/ per layer. Within core, a folder may include the headers
# of the folders before it on its line in KDSKIP_CORE_ORDER, and its own.
set(KDSKIP_CORE_DIRS util io tf tree occupancy builders)
set(KDSKIP_RENDER_DIRS render)
set(KDSKIP_GL_DIRS gl)
set(KDSKIP_FRONT_DIRS front)
set(KDSKIP_TOOLS_DIRS tools)
# Files of src/util that are tools, not core (by stem: .hpp and .cpp).
set(KDSKIP_TOOLS_UTIL_STEMS report chart png read_pass)
# Public headers that belong to one folder's layer; any other header of
# include/kdskip (error, volume, tree, procedural, ...) is "base": core's
# vocabulary, which every file may include.
set(KDSKIP_PUBLIC_HEADER_io io.hpp)
set(KDSKIP_PUBLIC_HEADER_tf transfer_function.hpp)
set(KDSKIP_PUBLIC_HEADER_builders builder.hpp reference.hpp)
set(KDSKIP_PUBLIC_HEADER_render render.hpp)
set(KDSKIP_PUBLIC_HEADER_gl gl.hpp)
set(KDSKIP_PUBLIC_HEADER_front front.hpp)

# What each folder of core may include besides itself and base (its public
# headers above and its private headers alike).
set(KDSKIP_CORE_ALLOWED_util "")
set(KDSKIP_CORE_ALLOWED_io util)
set(KDSKIP_CORE_ALLOWED_tf util)
set(KDSKIP_CORE_ALLOWED_tree util io tf)
set(KDSKIP_CORE_ALLOWED_occupancy util tf)
set(KDSKIP_CORE_ALLOWED_builders util io tf tree occupancy)

# kdskip_layer_sources(<core|render|gl|tools> <var>): the .cpp files of a layer.
function(kdskip_layer_sources layer out)
  set(src ${PROJECT_SOURCE_DIR}/src)
  set(files "")
  if(layer STREQUAL "core")
    foreach(dir IN LISTS KDSKIP_CORE_DIRS)
      file(GLOB_RECURSE found CONFIGURE_DEPENDS ${src}/${dir}/*.cpp)
      list(APPEND files ${found})
    endforeach()
    foreach(stem IN LISTS KDSKIP_TOOLS_UTIL_STEMS)
      list(REMOVE_ITEM files ${src}/util/${stem}.cpp)
    endforeach()
  elseif(layer STREQUAL "render")
    foreach(dir IN LISTS KDSKIP_RENDER_DIRS)
      file(GLOB_RECURSE found CONFIGURE_DEPENDS ${src}/${dir}/*.cpp)
      list(APPEND files ${found})
    endforeach()
  elseif(layer STREQUAL "gl")
    foreach(dir IN LISTS KDSKIP_GL_DIRS)
      file(GLOB_RECURSE found CONFIGURE_DEPENDS ${src}/${dir}/*.cpp)
      if(KDSKIP_GL_ENABLED)
        list(FILTER found EXCLUDE REGEX "/unavailable\\.cpp$")
      else()
        list(FILTER found INCLUDE REGEX "/unavailable\\.cpp$")
      endif()
      list(APPEND files ${found})
    endforeach()
  elseif(layer STREQUAL "front")
    foreach(dir IN LISTS KDSKIP_FRONT_DIRS)
      file(GLOB_RECURSE found CONFIGURE_DEPENDS ${src}/${dir}/*.cpp)
      list(APPEND files ${found})
    endforeach()
  elseif(layer STREQUAL "tools")
    foreach(stem IN LISTS KDSKIP_TOOLS_UTIL_STEMS)
      if(EXISTS ${src}/util/${stem}.cpp)
        list(APPEND files ${src}/util/${stem}.cpp)
      endif()
    endforeach()
    foreach(dir IN LISTS KDSKIP_TOOLS_DIRS)
      file(GLOB_RECURSE found CONFIGURE_DEPENDS ${src}/${dir}/*.cpp)
      list(APPEND files ${found})
    endforeach()
  else()
    message(FATAL_ERROR "kdskip_layer_sources: unknown layer ${layer}")
  endif()
  set(${out} ${files} PARENT_SCOPE)
endfunction()

# Stops configuring if src/ has a folder that no layer names: its sources
# would silently not be built.
function(kdskip_check_layer_dirs)
  file(GLOB entries LIST_DIRECTORIES true RELATIVE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/src/*)
  set(known ${KDSKIP_CORE_DIRS} ${KDSKIP_RENDER_DIRS} ${KDSKIP_GL_DIRS} ${KDSKIP_FRONT_DIRS} ${KDSKIP_TOOLS_DIRS})
  foreach(entry IN LISTS entries)
    if(IS_DIRECTORY ${PROJECT_SOURCE_DIR}/src/${entry} AND NOT entry IN_LIST known)
      message(FATAL_ERROR "src/${entry}/ belongs to no layer: add it to cmake/kdskipLayers.cmake")
    endif()
  endforeach()
endfunction()
