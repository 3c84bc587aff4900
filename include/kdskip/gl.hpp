// SPDX-License-Identifier: Apache-2.0
#pragma once
// The GPU ray caster: OpenGL 4.3 compute shaders that render the same model
// as kdskip::Renderer (render.hpp), on any GPU driver, or on the CPU through
// Mesa's llvmpipe.
//
//   kdskip::gl::HeadlessContext ctx;             // EGL, no window or X server
//   kdskip::GlRenderer r(volume, kdskip::Skip::Hybrid);  // uploads the volume
//   r.set_transfer_function(tf);                 // uploads TF table, tree, bits
//   kdskip::Image img = r.render(camera, options, &stats);
//
// GlRenderer needs a current OpenGL 4.3+ context on the calling thread (a
// HeadlessContext, or a window's), and it must be current whenever the
// renderer is used or destroyed; it never creates one itself.
//
// Same model as the CPU: each ray's lattice t_k = t0 + k * step, positions
// float(k) * step_vec + p0, the same trilinear lerps (clamped to the corners) and TF tables
// (the CPU's Classification), opacity correction, front-to-back compositing,
// termination at 0.99. The skip modes walk the CPU's structures, uploaded as
// buffers: the cell-mode tree's nodes (kdtree), the macrocell flags (grid),
// the per-cell occupancy bits and block distances (hybrid), and, like the
// CPU, leave out only samples of opacity exactly 0: every GL mode gives the
// GL `none` image byte for byte. GL and CPU images differ by floating-point
// rounding only (ray setup, the shading's float gradients, fused
// multiply-adds the CPU compiler may form): docs/rendering.md, "GPU".
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kdskip/render.hpp"
#include "kdskip/threads.hpp"

namespace kdskip {

namespace gl {

// Is the GL path compiled in (epoxy and EGL found when kdskip was built)?
bool available();

// One EGL device as eglQueryDevicesEXT reports it.
struct DeviceInfo {
    int index = 0;
    std::string name;        // DRM device file, or "software" / the EGL vendor
    std::string extensions;  // the device's EGL extensions
};

// What EGL offers: its devices (EGL_EXT_device_enumeration), and per display
// kind that initialises, the GL renderer a 4.3 core context gets there
// (or why not).
struct DisplayInfo {
    std::string platform;  // "device 0", "surfaceless", "default"
    std::string renderer;  // GL_RENDERER, empty when it failed
    std::string version;   // GL_VERSION
    std::string error;     // why not, when it failed
};
std::vector<DeviceInfo> list_devices();
std::vector<DisplayInfo> probe_displays();

// An OpenGL 4.3+ core context without a window: EGL on a device display
// (a GPU's, then Mesa's software device), else Mesa's surfaceless platform,
// else the default display; made current on the constructing thread.
// KDSKIP_EGL_PLATFORM=device|surfaceless|default restricts it to one kind.
// Throws kdskip::Error (one line: what was tried and why it failed).
class HeadlessContext {
public:
    HeadlessContext();
    ~HeadlessContext();
    HeadlessContext(const HeadlessContext&) = delete;
    HeadlessContext& operator=(const HeadlessContext&) = delete;

    void make_current() const;
    const std::string& renderer() const { return renderer_; }  // GL_RENDERER
    const std::string& version() const { return version_; }    // GL_VERSION
    const std::string& platform() const { return platform_; }  // which display

private:
    struct State;
    std::unique_ptr<State> state_;
    std::string renderer_, version_, platform_;
};

// Makes a headless context current on this thread for a scope, then makes
// current again what was current before (another context, a window's, or
// none): a renderer in the process's context never leaves it behind.
class CurrentScope {
public:
    explicit CurrentScope(const HeadlessContext& context);
    ~CurrentScope();
    CurrentScope(const CurrentScope&) = delete;
    CurrentScope& operator=(const CurrentScope&) = delete;

private:
    void* display_ = nullptr;  // EGL's (opaque pointers): what was current
    void* draw_ = nullptr;
    void* read_ = nullptr;
    void* context_ = nullptr;
};

// GL_RENDERER of the current context.
std::string current_renderer();

}  // namespace gl

struct GlRenderStats : RenderStats {
    std::string renderer;    // GL_RENDERER
    double upload_ms = 0;    // GPU time of the last uploads (volume, or TF and structures)
    double frame_ms = 0;     // GPU time of the frame's dispatch (GL_TIME_ELAPSED)
    // Wall-clock time from the dispatch to glFinish: the frame's time where
    // the driver's timer queries do not see compute work (Mesa's llvmpipe
    // reports ~0 for them).
    double dispatch_ms = 0;
};

class GlRenderer {
public:
    // Once per volume: the CPU structures' preparation (on `threads`
    // threads, as their rebuild at each TF) and the volume as a 3-D texture
    // (integer types as integer textures, float64 as float32). Throws when
    // the volume exceeds GL_MAX_3D_TEXTURE_SIZE or device memory.
    explicit GlRenderer(const Volume& volume, Skip skip = kDefaultSkip, int threads = default_threads(),
                        Sampling sampling = Sampling::Trilinear);
    // A multi-channel volume, as Renderer's (render.hpp): 1 to kMaxChannels
    // channels of the same dims, type and spacing, each with its own TF,
    // sampled trilinearly; one 3-D texture per channel.
    explicit GlRenderer(std::vector<Volume> channels, Skip skip = kDefaultSkip, int threads = default_threads());
    ~GlRenderer();
    GlRenderer(const GlRenderer&) = delete;
    GlRenderer& operator=(const GlRenderer&) = delete;

    // Per TF: the CPU renderer's tables and structures, then their upload.
    void set_transfer_function(const TransferFunction& tf, const TreeParams& params = kRenderTreeParams);
    // One channel's TF (the others keep theirs): that channel's table and the
    // union's structures are made and uploaded again. Every channel needs
    // one before render() (the form above sets them all).
    void set_transfer_function(int channel, const TransferFunction& tf,
                               const TreeParams& params = kRenderTreeParams);
    int channels() const;

    Image render(const Camera& camera, const RenderOptions& options, GlRenderStats* stats = nullptr) const;

    // The CPU overlay (Renderer::draw_boxes) over a read-back image.
    void draw_boxes(Image& image, const Camera& camera, std::array<std::uint8_t, 4> rgba = {90, 220, 255, 150}) const;

    Skip skip() const;
    int threads() const;        // of the CPU part
    // As Renderer's: the value range a channel's TF tables span.
    std::array<double, 2> value_range(int channel = 0) const;
    void set_value_range(double lo, double hi, int channel = 0);
    double prepare_ms() const;  // CPU preparation and volume upload (wall clock)
    double build_ms() const;    // of the last set_transfer_function (CPU build + upload)
    double volume_upload_ms() const;  // GPU time of the volume upload
    double tf_upload_ms() const;      // GPU time of the last TF upload
    const Tree& tree() const;
    std::int64_t boxes() const;

private:
    struct State;
    std::unique_ptr<State> s_;
};

}  // namespace kdskip
