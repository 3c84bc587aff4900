// SPDX-License-Identifier: Apache-2.0
// `kdskip bench edit`: a TF edit as a viewer makes it, timed (issue 28's
// targets). A label volume (--labels): one label's visibility toggled at
// every edit; the renderer's skip structures updated under the table's new
// TF, then the next frame, beside --skip none's frame under the same TF.
// A multi-channel volume (--channel ...): one opacity point of one channel's
// TF dragged back and forth; that channel's update and the next frame,
// beside each channel rendered alone. Medians over --repeat edits.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "bench.hpp"
#include "commands.hpp"
#include "tools/report.hpp"
#include "util/interrupt.hpp"

namespace kdskip::cli {

void add_bench_edit_options(CLI::App* cmd, BenchEditOptions& o) {
    add_input_options(cmd, o.input, true, true);
    RenderOptions& r = o.render;
    r.repeat = 20;
    cmd->add_option("--repeat", r.repeat, "edits, each followed by a frame; medians over them")->capture_default_str();
    cmd->add_option("--toggle", o.toggle, "with --labels: toggle this label at every edit (default: each label in turn, "
                                          "toggled twice: hidden or shown, then back)")
        ->type_name("ID");
    cmd->add_option("--drag-channel", o.drag_channel, "with several --channel: the channel whose TF is dragged")
        ->capture_default_str();
    cmd->add_option("--drag-step", o.drag_step,
                    "with several --channel: the dragged opacity point (the first one above 0; an alpha range's low "
                    "end) moves between its value - STEP and + STEP")
        ->capture_default_str();
    cmd->add_option("--size", r.size, "image size")->type_name("WxH")->capture_default_str();
    cmd->add_option("--camera", r.camera, "orbit camera as render takes it")->type_name("AZ,EL[,DIST]");
    one_of(cmd->add_option("--skip", r.skip, "the skipping timed (beside none)"), "skip mode", skip_names())
        ->capture_default_str();
    add_threads_option(cmd, r.threads);
    cmd->add_flag("--json", o.json, "print one JSON object (with machine, and every edit's times)");
}

namespace {

// "  WHAT   12.345 ms  (NOTE)": a row of the text table.
void print_row(const std::string& what, double ms, const std::string& note) {
    std::printf("  %-40s %9.3f ms%s\n", what.c_str(), ms, note.empty() ? "" : ("  (" + note + ")").c_str());
}

struct Frame {
    double build_ms = 0, frame_ms = 0;
};

// The median build and frame of `frames` (edits).
Frame medians(const std::vector<Frame>& frames) {
    std::vector<double> build, frame;
    for (const Frame& f : frames) build.push_back(f.build_ms), frame.push_back(f.frame_ms);
    return {report::median(build), report::median(frame)};
}

double frame_ms(const VolumeRenderer& renderer, const RenderSetup& setup) {
    interrupt::check();
    FrameStats stats;
    renderer.render(setup.camera, setup.options, &stats);
    return stats.ms;
}

// Times `renderer`'s update under `tf` (channel -1: every channel's) and its next frame.
Frame edit(VolumeRenderer& renderer, int channel, const TransferFunction& tf, const RenderSetup& setup) {
    if (channel < 0)
        renderer.set_transfer_function(tf);
    else
        renderer.set_transfer_function(channel, tf);
    const double build_ms = renderer.build_ms();
    return {build_ms, frame_ms(renderer, setup)};
}

nlohmann::json times_json(const std::vector<Frame>& frames) {
    nlohmann::json builds = nlohmann::json::array(), out = nlohmann::json::array();
    for (const Frame& f : frames) builds.push_back(f.build_ms), out.push_back(f.frame_ms);
    return {{"builds_ms", builds}, {report::field::frames_ms, out}};
}

int run_label_toggles(const BenchEditOptions& o, const Scene& scene, const RenderSetup& setup, RendererConfig config) {
    if (o.toggle) check_labels_present({*o.toggle}, scene.label_ids, "--toggle");
    const std::vector<std::int64_t> ids = o.toggle ? std::vector<std::int64_t>{*o.toggle} : scene.label_ids;
    const std::unique_ptr<VolumeRenderer> skipping = scene.make_renderer(config);
    config.skip = Skip::None;
    const std::unique_ptr<VolumeRenderer> none = scene.make_renderer(config);
    LabelTable table = *scene.labels;
    const std::size_t visible = table.visible_ids().size();
    std::vector<Frame> edits, none_frames;
    for (int e = 0; e < o.render.repeat; ++e) {
        const std::int64_t id = ids[std::size_t(e / 2) % ids.size()];
        table.set_visible(id, !table.find(id)->visible);
        const TransferFunction tf = table.transfer_function(&scene.label_ids);
        edits.push_back(edit(*skipping, -1, tf, setup));
        none_frames.push_back(edit(*none, -1, tf, setup));
    }
    const Frame m = medians(edits), n = medians(none_frames);
    const double speedup = n.frame_ms / std::max(1e-9, m.frame_ms);
    const std::string skip(skip_name(setup.skip));
    if (!o.json) {
        std::printf("label toggle: %zu labels, %zu visible (%.1f %%); %dx%d, %d threads, median of %d edits\n",
                    scene.label_ids.size(), visible, 100.0 * double(visible) / double(scene.label_ids.size()),
                    setup.options.width, setup.options.height, config.threads, o.render.repeat);
        print_row("structures after a toggle (--skip " + skip + ")", m.build_ms, "target <= 1 ms");
        print_row("next frame (--skip " + skip + ")", m.frame_ms, "");
        print_row("frame (--skip none)", n.frame_ms, bench::fmt("%.2fx slower; target >= 3x", speedup));
        return 0;
    }
    nlohmann::json out = {{report::field::machine, report::machine_json()},
                          {"edit", "label-toggle"},
                          {report::field::sampling, sampling_name(scene.sampling())},
                          {report::field::channels, 1},
                          {report::field::skip, skip},
                          {report::field::threads, config.threads},
                          {report::field::width, setup.options.width},
                          {report::field::height, setup.options.height},
                          {report::field::repeat, o.render.repeat},
                          {"labels", scene.label_ids.size()},
                          {"visible_labels", visible},
                          {report::field::build_ms, m.build_ms},
                          {report::field::frame_ms, m.frame_ms},
                          {"none_frame_ms", n.frame_ms},
                          {"speedup", speedup}};
    out.update(times_json(edits));
    std::cout << report::dump(out) << '\n';
    return 0;
}

// `tf` with its first opacity point above 0 (else its first) at `offset`
// from where it is; an alpha range (no points) with its low end moved, in
// the colour it has.
TransferFunction dragged(const TransferFunction& tf, double offset) {
    std::vector<OpacityPoint> points = tf.opacity_points();
    if (points.empty()) {
        if (tf.visible().size() != 1) throw Error("--drag-channel: the channel's TF has no opacity point to drag");
        const Interval range = tf.visible().front();
        return TransferFunction::alpha_range(range.lo + offset, range.hi).tinted(tf.color(range.lo));
    }
    const auto moved = std::find_if(points.begin(), points.end(), [](const OpacityPoint& p) { return p.alpha > 0; });
    (moved == points.end() ? points.front() : *moved).x += offset;
    return TransferFunction::from_points(points, tf.color_points());
}

int run_channel_drag(const BenchEditOptions& o, const Scene& scene, const RenderSetup& setup, const RendererConfig& config) {
    const int n = int(scene.channels.size());
    const int c = o.drag_channel;
    if (c < 0 || c >= n)
        throw Error("--drag-channel: " + std::to_string(c) + " is not a channel (0 to " + std::to_string(n - 1) + ")");
    const std::unique_ptr<VolumeRenderer> all = scene.make_renderer(config);
    std::vector<Frame> edits;
    for (int e = 0; e < o.render.repeat; ++e)
        edits.push_back(edit(*all, c, dragged(scene.tfs[std::size_t(c)], e % 2 == 0 ? o.drag_step : -o.drag_step), setup));
    // Each channel alone, under its TF, as many frames.
    std::vector<double> alone_ms;
    for (int k = 0; k < n; ++k) {
        const std::unique_ptr<VolumeRenderer> one = make_renderer(scene.channels[std::size_t(k)], config);
        one->set_transfer_function(scene.tfs[std::size_t(k)]);
        std::vector<double> frames;
        for (int e = 0; e < o.render.repeat; ++e) frames.push_back(frame_ms(*one, setup));
        alone_ms.push_back(report::median(frames));
    }
    const Frame m = medians(edits);
    const double slowest = *std::max_element(alone_ms.begin(), alone_ms.end());
    const double ratio = m.frame_ms / std::max(1e-9, slowest);
    const std::string skip(skip_name(setup.skip));
    if (!o.json) {
        std::printf("channel drag: %d channels, channel %d's TF dragged by +-%g; %dx%d, --skip %s, %d threads, median of "
                    "%d edits\n",
                    n, c, o.drag_step, setup.options.width, setup.options.height, skip.c_str(), config.threads,
                    o.render.repeat);
        print_row("structures after an edit", m.build_ms, "target <= 2 ms");
        print_row("next frame, all channels", m.frame_ms, bench::fmt("%.2fx the slowest channel alone; target <= 1.5x", ratio));
        for (int k = 0; k < n; ++k) print_row("frame, channel " + std::to_string(k) + " alone", alone_ms[std::size_t(k)], "");
        return 0;
    }
    nlohmann::json out = {{report::field::machine, report::machine_json()},
                          {"edit", "channel-drag"},
                          {report::field::sampling, sampling_name(scene.sampling())},
                          {report::field::channels, n},
                          {"drag_channel", c},
                          {"drag_step", o.drag_step},
                          {report::field::skip, skip},
                          {report::field::threads, config.threads},
                          {report::field::width, setup.options.width},
                          {report::field::height, setup.options.height},
                          {report::field::repeat, o.render.repeat},
                          {report::field::build_ms, m.build_ms},
                          {report::field::frame_ms, m.frame_ms},
                          {"alone_frame_ms", alone_ms},
                          {"ratio_to_slowest_alone", ratio}};
    out.update(times_json(edits));
    std::cout << report::dump(out) << '\n';
    return 0;
}

}  // namespace

int run_bench_edit(const BenchEditOptions& o) {
    const RenderSetup setup = render_setup(o.render);
    if (setup.skip == Skip::None) throw Error("--skip none: bench edit times a skipping mode beside none");
    const bool labels = o.input.labels.has_value(), channels = o.input.source.multi_channel();
    if (o.toggle && !labels) throw Error("--toggle needs --labels");
    if (!labels && !channels)
        throw Error("bench edit needs --labels (a label toggled) or several --channel (a channel's TF dragged)");
    RendererConfig config;
    config.skip = setup.skip;
    config.threads = resolve_threads(o.render.threads);
    const Scene scene = o.input.scene(config.threads);
    const interrupt::Scope interruptible;
    return labels ? run_label_toggles(o, scene, setup, config) : run_channel_drag(o, scene, setup, config);
}

}  // namespace kdskip::cli
