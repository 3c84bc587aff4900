// SPDX-License-Identifier: Apache-2.0
// `kdskip render`: a ray-cast PNG of a volume under a TF, with none / kdtree
// / grid / hybrid empty-space skipping (identical images, different speeds).
#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "kdskip/front.hpp"
#include "tools/png.hpp"
#include "tools/report.hpp"
#include "util/interrupt.hpp"
#include "util/simd.hpp"

namespace kdskip::cli {

std::string RenderOptions::default_size() {
    const kdskip::RenderOptions o;
    return std::to_string(o.width) + "x" + std::to_string(o.height);
}

std::string RenderOptions::default_camera() {
    const Camera c;
    return CLI::detail::to_string(c.azimuth) + "," + CLI::detail::to_string(c.elevation);
}

// [defaults] in --help are the options' initial values, from the library's
// constants (commands.hpp).
void add_render_options(CLI::App* r, RenderOptions& o) {
    r->add_option("--out", o.out, "PNG file to write (RGBA; its folder must exist)")->type_name("FILE.png")->required();
    r->add_option("--size", o.size, "image size")->type_name("WxH")->capture_default_str();
    r->add_option("--camera", o.camera,
                  "orbit camera: azimuth and elevation in degrees, distance in bounding-sphere radii"
                  " (default: a distance that frames the volume)")
        ->type_name("AZ,EL[,DIST]")
        ->default_str(RenderOptions::default_camera());
    auto* fov = r->add_option("--fov", o.fov, "perspective field of view in degrees")
                    ->default_str(CLI::detail::to_string(Camera{}.fov));
    auto* ortho = r->add_flag("--ortho", o.ortho, "orthographic projection");
    fov->excludes(ortho);
    ortho->excludes(fov);
    r->add_option("--step", o.step, "sample spacing in voxels")->capture_default_str();
    r->add_flag("--shading", o.shading, "Blinn-Phong shading with central-difference gradients");
    one_of(r->add_option("--skip", o.skip,
                         "empty-space skipping (the same image with each): none, kdtree, grid (macrocells), hybrid "
                         "(screen-space ray bounds from the occupied blocks, per-cell bits and 4^3- and 16^3-block distance maps)"),
           "skip mode", skip_names())
        ->capture_default_str();
    one_of(r->add_option("--device", o.device,
                         "cpu, or gl: the OpenGL 4.3 compute-shader ray caster, headless through EGL (a GPU, or "
                         "Mesa's llvmpipe); the same image up to rounding"),
           "device", {"cpu", "gl"})
        ->capture_default_str();
    one_of(r->add_option("--builder", o.builder, "k-d tree builder for --skip kdtree (hybrid needs fast)"), "builder",
           builder_names())
        ->capture_default_str();
    r->add_option("--dl", o.tree.dl, "tree (cell mode): candidate plane spacing")->capture_default_str();
    r->add_option("--leaf-div", o.tree.leaf_div,
                  "tree (cell mode): leaf divisor Dleaf (finer than build's " +
                      std::to_string(TreeParams{}.leaf_div) + ": skips more)")
        ->capture_default_str();
    r->add_option("--gain-div", o.tree.gain_div, "tree (cell mode): gain divisor Dgain")->capture_default_str();
    add_threads_option(r, o.threads);
    r->add_option("--repeat", o.repeat, "render N frames, report the median frame time")->capture_default_str();
    r->add_flag("--draw-boxes", o.draw_boxes, "draw the leaf boxes (kdtree) or visible macrocells (grid) over the image");
    r->add_flag("--transparent", o.transparent, "transparent background (default: black)");
    r->add_flag("--force", o.force, "overwrite --out if it exists");
    r->add_flag("--json", o.json,
                "print one JSON object (cpu: with samples_occupied, which one more, untimed frame counts; gl: with "
                "the GL renderer and GPU times)");
}

namespace {

// Parses the whole of `text` as a number, or nothing.
template <class T>
std::optional<T> parse_number(std::string_view text) {
    T v{};
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
    return v;
}

}  // namespace

std::array<int, 2> parse_size(const std::string& text, const std::string& option) {
    const auto x = text.find('x');
    const auto w = parse_number<int>(std::string_view(text).substr(0, x));
    const auto h = x == std::string::npos ? std::nullopt : parse_number<int>(std::string_view(text).substr(x + 1));
    if (!w || !h) throw Error(option + ": expected WxH (e.g. 512x512), got \"" + text + "\"");
    return {*w, *h};
}

Camera parse_camera(const std::string& text, Camera base) {
    Camera c = base;
    if (text.empty()) return c;
    std::vector<double> v;
    std::string_view rest(text);
    while (true) {
        const auto comma = rest.find(',');
        const auto num = parse_number<double>(rest.substr(0, comma));
        if (!num) throw Error("--camera: expected AZ,EL or AZ,EL,DIST (numbers), got \"" + text + "\"");
        v.push_back(*num);
        if (comma == std::string_view::npos) break;
        rest.remove_prefix(comma + 1);
    }
    if (v.size() != 2 && v.size() != 3)
        throw Error("--camera: expected AZ,EL or AZ,EL,DIST, got " + std::to_string(v.size()) + " numbers");
    c.azimuth = v[0];
    c.elevation = v[1];
    if (v.size() == 3) c.distance = v[2];
    return c;
}

std::string camera_text(const Camera& camera) {
    // The distance src/render/view.cpp frames the volume at (margin 1.04
    // over the bounding sphere) for a camera that has none.
    const double tan_half = std::tan(0.5 * camera.fov * std::numbers::pi / 180.0);
    const double framing = 1.04 / std::sin(std::atan(tan_half));
    char text[96];
    std::snprintf(text, sizeof text, "%.9g,%.9g,%.9g", camera.azimuth, camera.elevation, camera.distance.value_or(framing));
    return text;
}

RenderSetup render_setup(const RenderOptions& o) {
    RenderSetup r;
    const auto [width, height] = parse_size(o.size, "--size");
    Camera base;
    base.ortho = o.ortho;
    if (o.fov) base.fov = *o.fov;
    r.camera = parse_camera(o.camera, base);
    r.options.width = width;
    r.options.height = height;
    r.options.step = o.step;
    r.options.shading = o.shading;
    r.options.transparent = o.transparent;
    check_render_input(r.camera, r.options);
    const auto skip = parse_skip(o.skip);
    if (!skip) throw Error("--skip: unknown mode \"" + o.skip + "\" (none, kdtree, grid or hybrid)");
    r.skip = *skip;
    if (o.repeat < 1) throw Error("--repeat must be at least 1, got " + std::to_string(o.repeat));
    check_params(o.tree);
    return r;
}

int run_render(const RenderOptions& o) {
    // Everything that can be checked without the data first: cheap failures.
    const RenderSetup setup = render_setup(o);
    const Camera& camera = setup.camera;
    kdskip::RenderOptions ro = setup.options;
    const int width = ro.width, height = ro.height;
    const Skip skip = setup.skip;
    if (o.draw_boxes && skip == Skip::None) throw Error("--draw-boxes needs --skip kdtree, grid or hybrid");
    RendererConfig config;
    config.device = parse_device(o.device, "--device");
    config.skip = skip;
    config.threads = resolve_threads(o.threads);
    config.builder = o.builder;
    config.tree = o.tree;
    check_config(config);
    check_png_out(o.out, o.force);  // before any work: a .png in a writable folder, never a device or link
    const Scene scene = o.input.scene(config.threads);

    // --device gl: the headless context first (no GL, no render), then the
    // volume's upload.
    const std::unique_ptr<VolumeRenderer> renderer = scene.make_renderer(config);
    const bool gpu = config.device == Device::Gl;
    Image image;
    FrameStats stats;
    std::vector<double> frame_ms, gpu_ms, dispatch_ms;
    // SIGINT/SIGTERM from here on: the frames stop, nothing is written (exit
    // 130/143); during the writing, the signal waits until the PNG is whole.
    const interrupt::Scope interruptible;
    for (int i = 0; i < o.repeat; ++i) {
        interrupt::check();
        // cpu --json: the last frame also counts the occupied samples (in an
        // untimed second pass of the renderer's).
        ro.count_occupied = !gpu && o.json && i == o.repeat - 1;
        image = renderer->render(camera, ro, &stats);
        if (gpu) {
            gpu_ms.push_back(stats.frame_ms);
            dispatch_ms.push_back(stats.dispatch_ms);
        }
        frame_ms.push_back(stats.ms);
        if (o.repeat > 1) std::fprintf(stderr, "kdskip render: frame %d of %d: %.2f ms\n", i + 1, o.repeat, stats.ms);
    }
    interrupt::check();
    const double median_ms = report::median(frame_ms);
    if (o.draw_boxes) renderer->draw_boxes(image, camera);
    png::write_png(o.out, image.width, image.height, image.rgba.data(), o.force);

    if (o.json) {
        namespace field = report::field;
        RenderStats median_frame = stats;
        median_frame.ms = median_ms;
        nlohmann::json out = report::render_stats_json(median_frame);
        out.update(report::renderer_json(*renderer));
        out[field::width] = width;
        out[field::height] = height;
        out[field::repeat] = o.repeat;
        out[field::out] = o.out;
        out[field::simd_target] = simd::target_name();
        out[field::frames_ms] = frame_ms;
        if (gpu) {
            out[field::gpu_frame_ms] = report::median(gpu_ms);
            out[field::gpu_frames_ms] = gpu_ms;
            out[field::dispatch_ms] = report::median(dispatch_ms);
        }
        std::cout << report::dump(out) << '\n';
        return 0;
    }
    const std::int64_t boxes = renderer->boxes();
    if (gpu) {
        const GlDetails gl = renderer->gl_details();
        std::printf("device gl: %s (EGL %s); GPU times: volume upload %.2f ms, TF upload %.2f ms, frame %.2f ms; "
                    "dispatch to glFinish %.2f ms\n",
                    gl.renderer.c_str(), gl.platform.c_str(), gl.volume_upload_ms, gl.tf_upload_ms,
                    report::median(gpu_ms), report::median(dispatch_ms));
    }
    std::printf("%s: %dx%d, skip %s (%lld %s), %d threads\n", o.out.c_str(), width, height,
                std::string(skip_name(skip)).c_str(), (long long)boxes,
                skip == Skip::Grid ? "visible macrocells" : "leaves", renderer->threads());
    std::printf("frame %.2f ms (%s%d), build %.2f ms, prepare %.2f ms; %lld rays, %lld samples (%.0f M/s), %lld steps\n",
                median_ms, o.repeat > 1 ? "median of " : "frames: ", o.repeat, renderer->build_ms(),
                renderer->prepare_ms(), (long long)stats.rays, (long long)stats.samples,
                median_ms > 0 ? double(stats.samples) / (median_ms * 1e3) : 0.0, (long long)stats.steps);
    return 0;
}

}  // namespace kdskip::cli
