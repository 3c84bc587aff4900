// SPDX-License-Identifier: Apache-2.0
#pragma once
// One way to make a renderer for a volume, whichever device runs it: what
// `kdskip render`, `kdskip view`, kdskip-mpi and Python's kdskip.Renderer
// all use.
//
//   kdskip::RendererConfig config;               // cpu, hybrid, all cores
//   config.device = kdskip::Device::Gl;          // or from parse_device("gl", "--device")
//   auto r = kdskip::make_renderer(volume, config);  // once per volume
//   r->set_transfer_function(tf);                // after every TF edit
//   kdskip::Image img = r->render(camera, options, &stats);
//
// Device cpu is kdskip::Renderer (render.hpp), device gl kdskip::GlRenderer
// (gl.hpp): the same model, the same skipping structures, built on the CPU
// with `threads` threads on both devices.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kdskip/gl.hpp"
#include "kdskip/render.hpp"
#include "kdskip/threads.hpp"

namespace kdskip {

enum class Device : std::uint8_t { Cpu, Gl };
std::string_view device_name(Device device);  // "cpu", "gl"
// The device of a name; throws kdskip::Error ("<option>: expected cpu or
// gl, got ...") for another.
Device parse_device(std::string_view name, std::string_view option);
// The skip mode of a name; throws kdskip::Error ("<option>: unknown mode
// ...") for another.
Skip parse_skip_mode(std::string_view name, std::string_view option);

// Where device gl finds its OpenGL 4.3 context.
enum class GlContext : std::uint8_t {
    // The process's headless EGL context (gl::HeadlessContext, made on first
    // use and shared by every renderer), made current around each call: any
    // thread may call, one call at a time.
    Headless,
    // The context current on the calling thread (a window's): every call,
    // the destructor included, from that thread.
    Current,
};

struct RendererConfig {
    Device device = Device::Cpu;
    Skip skip = kDefaultSkip;
    // The CPU's threads: the whole frame on cpu; the skipping structures
    // (once per volume and at every TF) on both devices.
    int threads = default_threads();
    std::string builder{kDefaultBuilder};  // the tree builder (cpu; gl's structures are the fast builder's)
    TreeParams tree = kRenderTreeParams;   // the tree of every set_transfer_function
    GlContext gl_context = GlContext::Headless;
    // Nearest for label volumes (render.hpp: Sampling), trilinear otherwise.
    Sampling sampling = Sampling::Trilinear;
};
// Throws kdskip::Error unless the config can be made (threads in range, a
// known builder, tree parameters >= 1, device gl with the fast builder).
void check_config(const RendererConfig& config);

// A frame's statistics: RenderStats, and on device gl the GPU's times.
using FrameStats = GlRenderStats;

// What device gl ran on; empty on cpu.
struct GlDetails {
    std::string renderer;  // GL_RENDERER
    std::string platform;  // the EGL display kind of the headless context; empty for GlContext::Current
    double volume_upload_ms = 0;  // GPU time of the volume's upload
    double tf_upload_ms = 0;      // GPU time of the last TF's upload
};

class VolumeRenderer {
public:
    virtual ~VolumeRenderer() = default;
    VolumeRenderer(const VolumeRenderer&) = delete;
    VolumeRenderer& operator=(const VolumeRenderer&) = delete;

    // What runs, as made: device, skip, threads, builder, tree parameters.
    const RendererConfig& config() const { return config_; }
    // Whether every call must come from the thread whose GL context is
    // current (device gl with GlContext::Current).
    bool needs_calling_thread() const { return config_.device == Device::Gl && config_.gl_context == GlContext::Current; }

    // Per TF: the tables and skipping structures (the tree with
    // config().tree, or `params`), and on gl their upload. Required before
    // render().
    void set_transfer_function(const TransferFunction& tf) { set_transfer_function(tf, config_.tree); }
    virtual void set_transfer_function(const TransferFunction& tf, const TreeParams& params) = 0;
    // Multi-channel volumes: one channel's TF (the others keep theirs; only
    // it is classified again). The form above sets every channel's.
    void set_transfer_function(int channel, const TransferFunction& tf) {
        set_transfer_function(channel, tf, config_.tree);
    }
    virtual void set_transfer_function(int channel, const TransferFunction& tf, const TreeParams& params) = 0;
    // The volume's channels (1 unless made from several).
    virtual int channels() const = 0;
    virtual Image render(const Camera& camera, const RenderOptions& options, FrameStats* stats = nullptr) const = 0;
    // The edges of the boxes the rays visit over an image of the same camera.
    virtual void draw_boxes(Image& image, const Camera& camera) const = 0;
    // Distributed rendering (Renderer::render_brick): device cpu only.
    virtual PartialImage render_brick(const Camera& camera, const RenderOptions& options, const Brick& brick,
                                      const float* alpha_in = nullptr, RenderStats* stats = nullptr) const = 0;

    // The value range the TF tables span (Renderer::value_range; of each
    // channel of a multi-channel volume).
    virtual std::array<double, 2> value_range(int channel = 0) const = 0;
    virtual void set_value_range(double lo, double hi, int channel = 0) = 0;
    // The CPU threads the renderer runs with (its frames on cpu, its
    // structures on both devices), as the renderer reports it.
    virtual int threads() const = 0;
    virtual double prepare_ms() const = 0;  // once per volume (on gl with the volume's upload)
    virtual double build_ms() const = 0;    // of the last set_transfer_function
    virtual const Tree& tree() const = 0;
    virtual std::int64_t boxes() const = 0;
    virtual GlDetails gl_details() const = 0;

protected:
    explicit VolumeRenderer(RendererConfig config) : config_(std::move(config)) {}

private:
    RendererConfig config_;
};

// Once per volume (which must outlive the renderer): check_config, then
// the renderer of the config's device. Device gl with GlContext::Current
// needs a current OpenGL 4.3 context on the calling thread.
std::unique_ptr<VolumeRenderer> make_renderer(const Volume& volume, const RendererConfig& config);
// A multi-channel volume (Renderer's multi-channel constructor: 1 to
// kMaxChannels channels of the same dims, type and spacing; trilinear
// sampling). Copies of Volume share their voxels, which must outlive the
// renderer.
std::unique_ptr<VolumeRenderer> make_renderer(std::vector<Volume> channels, const RendererConfig& config);

}  // namespace kdskip
