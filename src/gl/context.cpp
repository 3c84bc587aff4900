// SPDX-License-Identifier: Apache-2.0
// Headless OpenGL through EGL: device displays (EGL_EXT_device_enumeration),
// Mesa's surfaceless platform, the default display; epoxy resolves the EGL
// and GL entry points.
#include <dlfcn.h>
#include <epoxy/egl.h>
#include <epoxy/gl.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <mutex>
#include <set>

#include "kdskip/error.hpp"
#include "gl/programs.hpp"
#include "kdskip/gl.hpp"

namespace kdskip::gl {

namespace {

// The live HeadlessContexts' EGL contexts (EGL is loaded once there is one).
std::mutex live_mutex;
std::set<EGLContext> live_contexts;

std::string hex(unsigned v) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%04x", v);
    return buf;
}

// epoxy aborts the process when it cannot load libEGL / libGL: look first.
void require_libraries() {
    static const std::string missing = [] {
        std::string m;
        for (const char* group : {"libEGL.so.1", "libGL.so.1|libOpenGL.so.0"}) {
            bool found = false;
            std::string names = group;
            for (std::size_t start = 0; start <= names.size();) {
                const std::size_t bar = std::min(names.find('|', start), names.size());
                const std::string name = names.substr(start, bar - start);
                if (void* h = dlopen(name.c_str(), RTLD_LAZY | RTLD_LOCAL)) {
                    found = true;
                    dlclose(h);
                    break;
                }
                start = bar + 1;
            }
            if (!found) m += (m.empty() ? "" : ", ") + names;
        }
        return m;
    }();
    if (!missing.empty())
        throw Error(ErrorCode::Unsupported, "no OpenGL through EGL: cannot load " + missing +
                    " (install an EGL driver: libegl1 and libegl-mesa0 / libgl1-mesa-dri, or your GPU's)");
    // Mesa's EGL explains each display it cannot open on stderr; kdskip says
    // in its error what was tried.
    setenv("EGL_LOG_LEVEL", "fatal", 0);
}

bool client_extension(const char* name) {
    const char* ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!ext) return false;
    const std::string all = std::string(" ") + ext + " ";
    return all.find(std::string(" ") + name + " ") != std::string::npos;
}

bool has_word(const char* list, const char* word) {
    if (!list) return false;
    const std::string all = std::string(" ") + list + " ";
    return all.find(std::string(" ") + word + " ") != std::string::npos;
}

std::vector<EGLDeviceEXT> egl_devices() {
    std::vector<EGLDeviceEXT> out;
    if (!client_extension("EGL_EXT_device_enumeration") && !client_extension("EGL_EXT_device_base")) return out;
    EGLint n = 0;
    if (!eglQueryDevicesEXT(0, nullptr, &n) || n <= 0) return out;
    out.resize(std::size_t(n));
    if (!eglQueryDevicesEXT(n, out.data(), &n)) return {};
    out.resize(std::size_t(n));
    return out;
}

bool software_device(EGLDeviceEXT d) { return has_word(eglQueryDeviceStringEXT(d, EGL_EXTENSIONS), "EGL_MESA_device_software"); }

struct Candidate {
    std::string platform;
    std::function<EGLDisplay()> open;
};

// Display kinds in the order they are tried: GPU devices, software devices,
// surfaceless, default. KDSKIP_EGL_PLATFORM keeps one kind.
std::vector<Candidate> candidates() {
    std::vector<Candidate> out;
    const char* only_env = std::getenv("KDSKIP_EGL_PLATFORM");
    const std::string only = only_env ? only_env : "";
    if (!only.empty() && only != "device" && only != "surfaceless" && only != "default")
        throw Error("KDSKIP_EGL_PLATFORM must be device, surfaceless or default, got \"" + only + "\"");
    if ((only.empty() || only == "device") && client_extension("EGL_EXT_platform_device")) {
        const auto devices = egl_devices();
        for (int pass = 0; pass < 2; ++pass)
            for (std::size_t i = 0; i < devices.size(); ++i) {
                if (software_device(devices[i]) != (pass == 1)) continue;
                EGLDeviceEXT d = devices[i];
                out.push_back({"device " + std::to_string(i),
                               [d] { return eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, d, nullptr); }});
            }
    }
    if ((only.empty() || only == "surfaceless") && client_extension("EGL_MESA_platform_surfaceless"))
        out.push_back({"surfaceless", [] {
                           return eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
                       }});
    if (only.empty() || only == "default") out.push_back({"default", [] { return eglGetDisplay(EGL_DEFAULT_DISPLAY); }});
    return out;
}

struct Opened {
    EGLDisplay display = EGL_NO_DISPLAY;
    EGLContext context = EGL_NO_CONTEXT;
    EGLSurface surface = EGL_NO_SURFACE;
};

void close(Opened& o) {
    if (o.display == EGL_NO_DISPLAY) return;
    eglMakeCurrent(o.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (o.surface != EGL_NO_SURFACE) eglDestroySurface(o.display, o.surface);
    if (o.context != EGL_NO_CONTEXT) eglDestroyContext(o.display, o.context);
    o = {};
}

// An OpenGL 4.3 core context on `display`, current; or why not.
bool open_context(EGLDisplay display, Opened& out, std::string& why) {
    if (display == EGL_NO_DISPLAY) {
        why = "no display";
        return false;
    }
    EGLint major = 0, minor = 0;
    if (!eglInitialize(display, &major, &minor)) {
        why = "eglInitialize failed (" + hex(unsigned(eglGetError())) + ")";
        return false;
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
        why = "no desktop OpenGL (eglBindAPI)";
        return false;
    }
    const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, 0, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint count = 0;
    const char* exts = eglQueryString(display, EGL_EXTENSIONS);
    const bool no_config = has_word(exts, "EGL_KHR_no_config_context") || has_word(exts, "EGL_MESA_configless_context");
    const bool surfaceless = has_word(exts, "EGL_KHR_surfaceless_context");
    if (!surfaceless || !no_config) {
        const EGLint pbuffer_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_NONE};
        if (!eglChooseConfig(display, surfaceless ? config_attribs : pbuffer_attribs, &config, 1, &count) ||
            count < 1) {
            why = "no EGL config for OpenGL";
            return false;
        }
    }
    const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 3,
                                      EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    out.display = display;
    out.context = eglCreateContext(display, config ? config : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, context_attribs);
    if (out.context == EGL_NO_CONTEXT) {
        why = "no OpenGL 4.3 core context (" + hex(unsigned(eglGetError())) + ")";
        out = {};
        return false;
    }
    if (!surfaceless) {
        const EGLint pb[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
        out.surface = eglCreatePbufferSurface(display, config, pb);
    }
    if (!eglMakeCurrent(display, out.surface, out.surface, out.context)) {
        why = "eglMakeCurrent failed (" + hex(unsigned(eglGetError())) + ")";
        close(out);
        return false;
    }
    GLint gl_major = 0, gl_minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &gl_major);
    glGetIntegerv(GL_MINOR_VERSION, &gl_minor);
    if (gl_major * 10 + gl_minor < 43) {
        why = "OpenGL " + std::to_string(gl_major) + "." + std::to_string(gl_minor) + ", not 4.3";
        close(out);
        return false;
    }
    return true;
}

std::string gl_string(GLenum name) {
    const auto* s = reinterpret_cast<const char*>(glGetString(name));
    return s ? s : "";
}

}  // namespace

bool available() { return true; }

const void* detail::current_headless_context() {
    const std::lock_guard<std::mutex> lock(live_mutex);
    if (live_contexts.empty()) return nullptr;  // EGL may not even be loaded
    const EGLContext c = eglGetCurrentContext();
    return live_contexts.count(c) ? c : nullptr;
}

std::string current_renderer() { return gl_string(GL_RENDERER); }

struct HeadlessContext::State {
    Opened opened;
};

HeadlessContext::HeadlessContext() : state_(std::make_unique<State>()) {
    require_libraries();
    std::string tried;
    for (const Candidate& c : candidates()) {
        std::string why;
        if (open_context(c.open(), state_->opened, why)) {
            platform_ = c.platform;
            {
                const std::lock_guard<std::mutex> lock(live_mutex);
                live_contexts.insert(state_->opened.context);
            }
            renderer_ = gl_string(GL_RENDERER);
            version_ = gl_string(GL_VERSION);
            return;
        }
        tried += (tried.empty() ? "" : "; ") + c.platform + ": " + why;
    }
    throw Error(ErrorCode::Unsupported, "no OpenGL 4.3 context through EGL (" + (tried.empty() ? std::string("no EGL display") : tried) + ")");
}

HeadlessContext::~HeadlessContext() {
    detail::forget_programs(state_->opened.context);
    {
        const std::lock_guard<std::mutex> lock(live_mutex);
        live_contexts.erase(state_->opened.context);
    }
    close(state_->opened);
}

void HeadlessContext::make_current() const {
    const Opened& o = state_->opened;
    if (!eglMakeCurrent(o.display, o.surface, o.surface, o.context))
        throw Error("eglMakeCurrent failed (" + hex(unsigned(eglGetError())) + ")");
}

CurrentScope::CurrentScope(const HeadlessContext& context)
    : display_(eglGetCurrentDisplay()),
      draw_(eglGetCurrentSurface(EGL_DRAW)),
      read_(eglGetCurrentSurface(EGL_READ)),
      context_(eglGetCurrentContext()) {
    context.make_current();
}

CurrentScope::~CurrentScope() {
    // (No display current before: release the context from this thread, so
    // that another thread may make it current.)
    if (context_ != EGL_NO_CONTEXT)
        eglMakeCurrent(EGLDisplay(display_), EGLSurface(draw_), EGLSurface(read_), EGLContext(context_));
    else if (EGLDisplay d = eglGetCurrentDisplay(); d != EGL_NO_DISPLAY)
        eglMakeCurrent(d, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

std::vector<DeviceInfo> list_devices() {
    require_libraries();
    std::vector<DeviceInfo> out;
    const auto devices = egl_devices();
    for (std::size_t i = 0; i < devices.size(); ++i) {
        DeviceInfo d;
        d.index = int(i);
        const char* ext = eglQueryDeviceStringEXT(devices[i], EGL_EXTENSIONS);
        d.extensions = ext ? ext : "";
        const char* file = has_word(ext, "EGL_EXT_device_drm") ? eglQueryDeviceStringEXT(devices[i], EGL_DRM_DEVICE_FILE_EXT)
                                                                : nullptr;
        d.name = file ? file : software_device(devices[i]) ? "software" : "device " + std::to_string(i);
        out.push_back(std::move(d));
    }
    return out;
}

std::vector<DisplayInfo> probe_displays() {
    require_libraries();
    std::vector<DisplayInfo> out;
    for (const Candidate& c : candidates()) {
        DisplayInfo info;
        info.platform = c.platform;
        Opened o;
        if (open_context(c.open(), o, info.error)) {
            info.renderer = gl_string(GL_RENDERER);
            info.version = gl_string(GL_VERSION);
            close(o);
        }
        out.push_back(std::move(info));
    }
    return out;
}

}  // namespace kdskip::gl
