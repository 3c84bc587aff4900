# SPDX-License-Identifier: Apache-2.0
# The layers of kdskip and which files belong to each: the one table that
# both the build (which source goes into which library) and the include
# check (cmake/check_layers.cmake) read. Each top folder of src/ is one
# layer, or one part of core with its place in core's order:
#
#   kdskip::core    src/util, src/io, src/procedural, src/tf, src/tree,
#                   src/occupancy, src/builders; the public headers but
#                   render.hpp and gl.hpp
#   kdskip::render  src/render; include/kdskip/render.hpp
#   kdskip::gl      src/gl; include/kdskip/gl.hpp: the OpenGL ray caster
#                   (without epoxy/EGL, only src/gl/unavailable.cpp)
#   kdskip::front   src/front; include/kdskip/front.hpp: one way to make a
#                   renderer of either device (not installed, as gl)
#   kdskip::tools   src/tools: reports (JSON), charts, PNG and the read pass
#                   that the CLI, tests and benchmarks share (not installed)
#   apps/           the CLI: public headers, src/util, src/tools and its own files
#
# A library may use only the ones above it in this list (core < render <
# gl < front < tools); a new top folder of src/ must be added here, or configuring stops.

# Folders of src/ per layer; core's in its order (a folder may include only
# folders before it, as KDSKIP_CORE_ALLOWED_<folder> below says).
set(KDSKIP_CORE_DIRS util io procedural tf tree occupancy builders)
set(KDSKIP_RENDER_DIRS render)
set(KDSKIP_GL_DIRS gl)
set(KDSKIP_FRONT_DIRS front)
set(KDSKIP_TOOLS_DIRS tools)

# The public headers of include/kdskip by the folder that holds their code
# (or, for a header-only one, the folder whose vocabulary it is): including
# one counts as including that folder. A header's out-of-line code must live
# in that folder or one it may include (check_layers.cmake checks it).
set(KDSKIP_PUBLIC_HEADER_util threads.hpp)
set(KDSKIP_PUBLIC_HEADER_io volume.hpp io.hpp)
set(KDSKIP_PUBLIC_HEADER_procedural procedural.hpp)
set(KDSKIP_PUBLIC_HEADER_tf transfer_function.hpp labels.hpp)
set(KDSKIP_PUBLIC_HEADER_tree tree.hpp traversal.hpp)
set(KDSKIP_PUBLIC_HEADER_builders builder.hpp reference.hpp)
set(KDSKIP_PUBLIC_HEADER_render render.hpp)
set(KDSKIP_PUBLIC_HEADER_gl gl.hpp)
set(KDSKIP_PUBLIC_HEADER_front front.hpp)
# "Base": header-only vocabulary with no code in src/, which every file may
# include (and which includes only base headers).
set(KDSKIP_PUBLIC_HEADERS_BASE error.hpp diagnostics.hpp version.hpp)

# What each folder of core may include besides itself and base (its public
# headers above and its private headers alike).
set(KDSKIP_CORE_ALLOWED_util "")
set(KDSKIP_CORE_ALLOWED_io util)
set(KDSKIP_CORE_ALLOWED_procedural util io)
set(KDSKIP_CORE_ALLOWED_tf util io)  # io: label tables count a volume's values
set(KDSKIP_CORE_ALLOWED_tree util io)
set(KDSKIP_CORE_ALLOWED_occupancy util io tf tree)
set(KDSKIP_CORE_ALLOWED_builders util io tf tree occupancy)

# kdskip_layer_dirs(<core|render|gl|front|tools> <var>): the folders of src/ of a layer.
function(kdskip_layer_dirs layer out)
  if(NOT layer MATCHES "^(core|render|gl|front|tools)$")
    message(FATAL_ERROR "kdskip_layer_dirs: unknown layer ${layer}")
  endif()
  string(TOUPPER ${layer} upper)
  set(${out} ${KDSKIP_${upper}_DIRS} PARENT_SCOPE)
endfunction()

# kdskip_layer_sources(<core|render|gl|front|tools> <var>): the .cpp files of a layer.
function(kdskip_layer_sources layer out)
  kdskip_layer_dirs(${layer} dirs)
  set(files "")
  foreach(dir IN LISTS dirs)
    file(GLOB_RECURSE found CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${dir}/*.cpp)
    if(layer STREQUAL "gl")
      if(KDSKIP_GL_ENABLED)
        list(FILTER found EXCLUDE REGEX "/unavailable\\.cpp$")
      else()
        list(FILTER found INCLUDE REGEX "/unavailable\\.cpp$")
      endif()
    endif()
    list(APPEND files ${found})
  endforeach()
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
