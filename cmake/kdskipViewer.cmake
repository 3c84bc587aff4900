# SPDX-License-Identifier: Apache-2.0
# `kdskip view` (apps/view/): built into the CLI where GLFW >= 3.3, Dear ImGui
# (Debian's libimgui-dev: pkg-config imgui, the glfw and opengl3 backends as
# sources) and OpenGL are found; otherwise the command says what is missing.
# The viewer's code stays in apps/: no library layer sees GLFW or ImGui.
option(KDSKIP_VIEWER "Build `kdskip view` when GLFW and Dear ImGui are found" ON)
# Debian's libimgui.a has the glfw and opengl3 backends compiled in; where a
# libimgui lacks them, their sources from this folder are compiled instead.
set(KDSKIP_IMGUI_BACKENDS /usr/share/doc/libimgui-dev/examples/backends CACHE PATH
    "Folder of Dear ImGui's imgui_impl_glfw.cpp and imgui_impl_opengl3.cpp (used when libimgui lacks them)")

function(kdskip_add_viewer target)
  set(missing "")
  set(reason "")
  if(NOT KDSKIP_VIEWER)
    set(reason "configured with KDSKIP_VIEWER=OFF")
  else()
    find_package(PkgConfig QUIET)
    find_package(OpenGL QUIET)
    if(PkgConfig_FOUND)
      pkg_check_modules(KDSKIP_IMGUI QUIET IMPORTED_TARGET imgui)
      pkg_check_modules(KDSKIP_GLFW QUIET IMPORTED_TARGET glfw3>=3.3)
    endif()
    if(NOT KDSKIP_GLFW_FOUND)
      list(APPEND missing "GLFW 3.3 (libglfw3-dev)")
    endif()
    set(backend_sources "")
    if(KDSKIP_IMGUI_FOUND AND KDSKIP_GLFW_FOUND)
      include(CheckCXXSourceCompiles)
      include(CMakePushCheckState)
      cmake_push_check_state(RESET)
      set(CMAKE_REQUIRED_LIBRARIES PkgConfig::KDSKIP_IMGUI PkgConfig::KDSKIP_GLFW ${CMAKE_DL_LIBS})
      set(CMAKE_REQUIRED_QUIET ON)
      check_cxx_source_compiles([=[
        struct GLFWwindow;
        bool ImGui_ImplGlfw_InitForOpenGL(GLFWwindow*, bool);
        bool ImGui_ImplOpenGL3_Init(const char*);
        int main(int argc, char**) { return argc > 5 ? int(ImGui_ImplGlfw_InitForOpenGL(nullptr, true)) + int(ImGui_ImplOpenGL3_Init(nullptr)) : 0; }
      ]=] KDSKIP_IMGUI_HAS_BACKENDS)
      cmake_pop_check_state()
      if(NOT KDSKIP_IMGUI_HAS_BACKENDS)
        set(backend_sources ${KDSKIP_IMGUI_BACKENDS}/imgui_impl_glfw.cpp ${KDSKIP_IMGUI_BACKENDS}/imgui_impl_opengl3.cpp)
      endif()
    endif()
    if(NOT KDSKIP_IMGUI_FOUND OR (backend_sources AND (NOT EXISTS ${KDSKIP_IMGUI_BACKENDS}/imgui_impl_glfw.cpp
                                   OR NOT EXISTS ${KDSKIP_IMGUI_BACKENDS}/imgui_impl_opengl3.cpp)))
      list(APPEND missing "Dear ImGui with its glfw and opengl3 backends (libimgui-dev)")
    endif()
    if(NOT OpenGL_OpenGL_FOUND AND NOT OPENGL_FOUND)
      list(APPEND missing "OpenGL (libgl-dev)")
    endif()
  endif()
  if(missing)
    list(JOIN missing ", " missing)
    set(reason "not found: ${missing}")
  endif()
  if(reason)
    message(STATUS "kdskip view: not built (${reason})")
    target_compile_definitions(${target} PRIVATE "KDSKIP_VIEWER_MISSING=\"${reason}\"")
    set(KDSKIP_HAVE_VIEWER OFF PARENT_SCOPE)
    return()
  endif()
  message(STATUS "kdskip view: built (GLFW ${KDSKIP_GLFW_VERSION}, Dear ImGui ${KDSKIP_IMGUI_VERSION})")
  file(GLOB view_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/view/*.cpp)
  if(backend_sources)
    set_source_files_properties(${backend_sources} PROPERTIES COMPILE_OPTIONS "-w")  # third-party code
  endif()
  target_sources(${target} PRIVATE ${view_sources} ${backend_sources})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/apps)
  target_include_directories(${target} SYSTEM PRIVATE /usr/include/imgui/backends)
  if(TARGET OpenGL::GL)
    set(gl OpenGL::GL)
  else()
    set(gl OpenGL::OpenGL)
  endif()
  target_link_libraries(${target} PRIVATE PkgConfig::KDSKIP_IMGUI PkgConfig::KDSKIP_GLFW ${gl} ZLIB::ZLIB ${CMAKE_DL_LIBS})
  target_compile_definitions(${target} PRIVATE KDSKIP_HAVE_VIEWER=1)
  set(KDSKIP_HAVE_VIEWER ON PARENT_SCOPE)
endfunction()
