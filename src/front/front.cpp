// SPDX-License-Identifier: Apache-2.0
#include "kdskip/front.hpp"

#include <mutex>
#include <optional>
#include <utility>

#include "kdskip/builder.hpp"
#include "kdskip/error.hpp"

namespace kdskip {

std::string_view device_name(Device device) { return device == Device::Gl ? "gl" : "cpu"; }

Device parse_device(std::string_view name, std::string_view option) {
    for (Device d : {Device::Cpu, Device::Gl})
        if (device_name(d) == name) return d;
    throw Error(ErrorCode::Argument, std::string(option) + ": expected cpu or gl, got \"" + std::string(name) + "\"");
}

Skip parse_skip_mode(std::string_view name, std::string_view option) {
    if (const auto s = parse_skip(name)) return *s;
    throw Error(ErrorCode::Argument,
                std::string(option) + ": unknown mode \"" + std::string(name) + "\" (none, kdtree, grid or hybrid)");
}

void check_config(const RendererConfig& config) {
    check_threads(config.threads);
    check_params(config.tree);
    if (config.device == Device::Gl && config.builder != kDefaultBuilder)
        throw Error(ErrorCode::Argument, "the builder is for device cpu (the GL renderer's structures come from the " +
                                             std::string(kDefaultBuilder) + " builder), got \"" + config.builder + "\"");
    make_builder(config.builder, 1);  // an unknown name throws here, before any work
}

namespace {

class CpuRenderer final : public VolumeRenderer {
public:
    CpuRenderer(const Volume& volume, const RendererConfig& config)
        : VolumeRenderer(config), r_(volume, config.skip, config.threads, config.builder, config.sampling) {}
    CpuRenderer(std::vector<Volume> channels, const RendererConfig& config)
        : VolumeRenderer(config), r_(std::move(channels), config.skip, config.threads, config.builder) {}

    void set_transfer_function(const TransferFunction& tf, const TreeParams& params) override {
        r_.set_transfer_function(tf, params);
    }
    void set_transfer_function(int channel, const TransferFunction& tf, const TreeParams& params) override {
        r_.set_transfer_function(channel, tf, params);
    }
    int channels() const override { return r_.channels(); }
    Image render(const Camera& camera, const RenderOptions& options, FrameStats* stats) const override {
        return r_.render(camera, options, stats);
    }
    void draw_boxes(Image& image, const Camera& camera) const override { r_.draw_boxes(image, camera); }
    PartialImage render_brick(const Camera& camera, const RenderOptions& options, const Brick& brick,
                              const float* alpha_in, RenderStats* stats) const override {
        return r_.render_brick(camera, options, brick, alpha_in, stats);
    }
    std::array<double, 2> value_range(int channel) const override { return r_.value_range(channel); }
    void set_value_range(double lo, double hi, int channel) override { r_.set_value_range(lo, hi, channel); }
    int threads() const override { return r_.threads(); }
    double prepare_ms() const override { return r_.prepare_ms(); }
    double build_ms() const override { return r_.build_ms(); }
    const Tree& tree() const override { return r_.tree(); }
    std::int64_t boxes() const override { return r_.boxes(); }
    GlDetails gl_details() const override { return {}; }

private:
    Renderer r_;
};

// GlContext::Headless: one context for the process, made current on the
// calling thread for every GL call, one call at a time.
std::mutex& headless_mutex() {
    static std::mutex m;
    return m;
}
gl::HeadlessContext& headless_context() {
    static gl::HeadlessContext context;  // (a throw leaves it to be tried again)
    return context;
}

// The GL renderer, and the context it works in around every call.
class GpuRenderer final : public VolumeRenderer {
public:
    GpuRenderer(const Volume& volume, const RendererConfig& config) : VolumeRenderer(config) {
        const Guard guard(*this);
        r_ = std::make_unique<GlRenderer>(volume, config.skip, config.threads, config.sampling);
        describe_context();
    }
    GpuRenderer(std::vector<Volume> channels, const RendererConfig& config) : VolumeRenderer(config) {
        const Guard guard(*this);
        r_ = std::make_unique<GlRenderer>(std::move(channels), config.skip, config.threads);
        describe_context();
    }
    ~GpuRenderer() override {
        const Guard guard(*this);
        r_.reset();
    }
    GpuRenderer(const GpuRenderer&) = delete;
    GpuRenderer& operator=(const GpuRenderer&) = delete;

    void set_transfer_function(const TransferFunction& tf, const TreeParams& params) override {
        const Guard guard(*this);
        r_->set_transfer_function(tf, params);
    }
    Image render(const Camera& camera, const RenderOptions& options, FrameStats* stats) const override {
        const Guard guard(*this);
        return r_->render(camera, options, stats);
    }
    void draw_boxes(Image& image, const Camera& camera) const override { r_->draw_boxes(image, camera); }
    PartialImage render_brick(const Camera&, const RenderOptions&, const Brick&, const float*,
                              RenderStats*) const override {
        throw Error(ErrorCode::Unsupported, "distributed (brick) rendering runs on device cpu, not gl");
    }
    void set_transfer_function(int channel, const TransferFunction& tf, const TreeParams& params) override {
        const Guard guard(*this);
        r_->set_transfer_function(channel, tf, params);
    }
    int channels() const override { return r_->channels(); }
    std::array<double, 2> value_range(int channel) const override { return r_->value_range(channel); }
    void set_value_range(double lo, double hi, int channel) override {
        const Guard guard(*this);
        r_->set_value_range(lo, hi, channel);
    }
    int threads() const override { return r_->threads(); }
    double prepare_ms() const override { return r_->prepare_ms(); }
    double build_ms() const override { return r_->build_ms(); }
    const Tree& tree() const override { return r_->tree(); }
    std::int64_t boxes() const override { return r_->boxes(); }
    GlDetails gl_details() const override {
        return {renderer_, platform_, r_->volume_upload_ms(), r_->tf_upload_ms()};
    }

private:
    bool headless() const { return config().gl_context == GlContext::Headless; }
    // (With the context current.)
    void describe_context() {
        renderer_ = gl::current_renderer();
        if (headless()) platform_ = headless_context().platform();
    }
    // Headless: the process's context, current on this thread for the call
    // (then what was current before), one call at a time; Current: nothing
    // to do (the caller's context is current).
    class Guard {
    public:
        explicit Guard(const GpuRenderer& r) {
            if (!r.headless()) return;
            lock_ = std::unique_lock(headless_mutex());
            current_.emplace(headless_context());
        }

    private:
        std::unique_lock<std::mutex> lock_;
        std::optional<gl::CurrentScope> current_;  // after lock_: released before it
    };

    std::unique_ptr<GlRenderer> r_;
    std::string renderer_, platform_;
};

}  // namespace

std::unique_ptr<VolumeRenderer> make_renderer(const Volume& volume, const RendererConfig& config) {
    check_config(config);
    if (config.device == Device::Gl) return std::make_unique<GpuRenderer>(volume, config);
    return std::make_unique<CpuRenderer>(volume, config);
}

std::unique_ptr<VolumeRenderer> make_renderer(std::vector<Volume> channels, const RendererConfig& config) {
    check_config(config);
    if (config.sampling != Sampling::Trilinear)
        throw Error(ErrorCode::Unsupported, "multi-channel volumes are sampled trilinearly (label volumes have one channel)");
    if (config.device == Device::Gl) return std::make_unique<GpuRenderer>(std::move(channels), config);
    return std::make_unique<CpuRenderer>(std::move(channels), config);
}

}  // namespace kdskip
