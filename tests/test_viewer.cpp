// SPDX-License-Identifier: Apache-2.0
// `kdskip view`: its errors without a window, and, under Xvfb (xvfb-run -a;
// Mesa's llvmpipe), scripted sessions whose JSON log and screenshots are
// checked against `kdskip build` and `kdskip render`.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/gl.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/render.hpp"
#include "real_data.hpp"
#include "test_util.hpp"
#include "tools/png.hpp"
#include "view/curve.hpp"

namespace fs = std::filesystem;
using kdskip::testing::run_cli;

namespace {

#ifdef KDSKIP_VIEWER_BUILT
constexpr bool kViewerBuilt = true;
#else
constexpr bool kViewerBuilt = false;
#endif

void write_text(const fs::path& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
}

// `kdskip view` without a display: what fails before any window opens.
kdskip::testing::CliRun run_view(const std::string& args) { return run_cli("view " + args); }

// The prefix that runs the viewer under its own X server (Mesa's software
// GL). Sanitizer runs: Mesa's own leaks are not kdskip's (LeakSanitizer off
// for that process only).
std::string xvfb() {
    return "xvfb-run -a -s '-screen 0 1600x1200x24' env ASAN_OPTIONS=detect_leaks=0 LIBGL_ALWAYS_SOFTWARE=1 ";
}
class Viewer : public kdskip::testing::TempDirTest {
protected:
    fs::path scratch(const std::string& name) const { return dir_ / name; }
    // A small procedural volume as a raw file whose name gives dims and type
    // (written once per test).
    std::string blobs_volume() {
        if (volume_.empty()) volume_ = blobs({64, 56, 48}, 24, 3);
        return volume_;
    }
    std::string volume_;
    // `kdskip view ARGS` under xvfb(), with `env` ("NAME=VALUE ...") set,
    // `wrap` (a command such as /usr/bin/time ...) before it; killed after
    // `timeout_s` (status 124), so that a viewer that hangs fails its test.
    kdskip::testing::CliRun run_view_x(const std::string& args, const std::string& env = "",
                                       const std::string& wrap = "", int timeout_s = 300) const;
};

}  // namespace

kdskip::testing::CliRun Viewer::run_view_x(const std::string& args, const std::string& env, const std::string& wrap,
                                           int timeout_s) const {
    static int counter = 0;
    const fs::path err = dir_ / ("err_" + std::to_string(counter++));
    const std::string cmd = xvfb() + env + " timeout -k 10 " + std::to_string(timeout_s) + " " + wrap + " " +
                            KDSKIP_CLI_PATH + " view " + args + " 2>" + err.string() + " </dev/null";
    kdskip::testing::CliRun r;
    FILE* pipe = ::popen(cmd.c_str(), "r");
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, n);
    const int status = ::pclose(pipe);
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::ifstream e(err);
    std::stringstream ss;
    ss << e.rdbuf();
    r.err = ss.str();
    return r;
}

namespace {

#ifdef KDSKIP_VIEWER_NO_XVFB
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

#define NEED_VIEWER()                                                                                 \
    do {                                                                                              \
        if (!kViewerBuilt) GTEST_SKIP() << "kdskip view is not built here (GLFW / Dear ImGui missing)"; \
        if (kSanitized) GTEST_SKIP() << "sanitizer build: the Xvfb sessions run in the release tests";  \
        if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0)                                  \
            GTEST_SKIP() << "xvfb-run is missing (scripts/install-deps.sh installs xvfb)";            \
    } while (0)

#define NEED_GL_VIEWER()                                                                          \
    do {                                                                                          \
        NEED_VIEWER();                                                                            \
        if (!kdskip::gl::available()) GTEST_SKIP() << "kdskip is built without the GL renderer"; \
    } while (0)

std::vector<nlohmann::json> read_log(const fs::path& path) {
    std::ifstream in(path);
    std::vector<nlohmann::json> frames;
    std::string line;
    while (std::getline(in, line))
        if (!line.empty()) frames.push_back(nlohmann::json::parse(line));
    return frames;
}

std::uint32_t nodes_crc(const kdskip::Tree& tree) {
    return std::uint32_t(crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(tree.nodes.data()),
                               uInt(tree.nodes.size() * sizeof(kdskip::Node))));
}

kdskip::TransferFunction tf_of(const nlohmann::json& frame) {
    std::vector<kdskip::OpacityPoint> points;
    for (const auto& p : frame["tf_points"]) points.push_back({p[0].get<double>(), p[1].get<double>()});
    return kdskip::TransferFunction::from_points(points);
}

// Every logged frame's tree is the one the CPU builder (cell mode, the
// renderer's parameters) makes for that frame's TF; returns how many frames
// were TF edits (action drag_point), each of which must have rebuilt.
int expect_cpu_trees(const kdskip::Volume& volume, const std::vector<nlohmann::json>& frames) {
    auto builder = kdskip::make_builder("fast", 2);
    builder->prepare(volume, kdskip::render_mode(kdskip::Sampling::Trilinear));
    int edits = 0;
    for (const auto& f : frames) {
        if (f["action"] == "drag_point") {
            ++edits;
            EXPECT_TRUE(f["rebuilt"].get<bool>()) << "frame " << f["frame"] << ": a TF edit without a rebuild";
        }
        const kdskip::Tree tree = builder->build(tf_of(f), kdskip::kRenderTreeParams);
        EXPECT_EQ(f["nodes"].get<std::int64_t>(), std::int64_t(tree.nodes.size())) << "frame " << f["frame"];
        EXPECT_EQ(f["nodes_crc32"].get<std::uint32_t>(), nodes_crc(tree)) << "frame " << f["frame"];
        EXPECT_EQ(f["leaves"].get<std::int64_t>(), std::int64_t(tree.leaves.size())) << "frame " << f["frame"];
    }
    return edits;
}

// The fraction of pixels of the window's top-left width x height (the 3-D
// view) that differ from `reference` by more than 2/255 in some channel.
double mismatch(const kdskip::png::Pixels& window, const kdskip::png::Pixels& reference) {
    std::int64_t bad = 0;
    for (int y = 0; y < reference.height; ++y)
        for (int x = 0; x < reference.width; ++x)
            for (int c = 0; c < 3; ++c) {
                const int a = window.rgba[(std::size_t(y) * std::size_t(window.width) + std::size_t(x)) * 4 + std::size_t(c)];
                const int b = reference.rgba[(std::size_t(y) * std::size_t(reference.width) + std::size_t(x)) * 4 + std::size_t(c)];
                if (std::abs(a - b) > 2) {
                    ++bad;
                    break;
                }
            }
    return double(bad) / double(reference.width * reference.height);
}

std::int64_t lit_pixels(const kdskip::png::Pixels& p, int width, int height) {
    std::int64_t n = 0;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            const auto* px = &p.rgba[(std::size_t(y) * std::size_t(p.width) + std::size_t(x)) * 4];
            n += (px[0] > 8 || px[1] > 8 || px[2] > 8);
        }
    return n;
}


}  // namespace

TEST_F(Viewer, BadInputIsOneErrorLine) {
    const auto missing = run_view("/nonexistent/volume_8x8x8_uint8.raw");
    EXPECT_EQ(missing.status, 2);
    if (kViewerBuilt) {
        EXPECT_NE(missing.err.find("kdskip: error: "), std::string::npos) << missing.err;
        EXPECT_EQ(std::count(missing.err.begin(), missing.err.end(), '\n'), 1) << missing.err;
        // Without a display (or without the GL build): one error line.
        const char* display = std::getenv("DISPLAY");
        const std::string saved = display ? display : "";
        ::unsetenv("DISPLAY");
        const auto gl = run_view(blobs_volume() + " --device gl");
        if (display) ::setenv("DISPLAY", saved.c_str(), 1);
        EXPECT_EQ(gl.status, 2);
        EXPECT_EQ(std::count(gl.err.begin(), gl.err.end(), '\n'), 1) << gl.err;
        if (!kdskip::gl::available()) {
            EXPECT_NE(gl.err.find("built without the GL renderer"), std::string::npos) << gl.err;
        }
        const fs::path script = scratch("bad_script.json");
        write_text(script, R"({"actions": [{"do": "fly"}]})");
        const auto bad = run_view(blobs_volume() + " --script " + script.string());
        EXPECT_EQ(bad.status, 2);
        EXPECT_NE(bad.err.find("unknown action \"fly\""), std::string::npos) << bad.err;
        const auto size = run_view(blobs_volume() + " --size 10x10");
        EXPECT_EQ(size.status, 2);
    } else {
        EXPECT_NE(missing.err.find("built without the viewer"), std::string::npos) << missing.err;
    }
}

// --screenshot alone: the first full frame, the same pixels as `kdskip
// render` in the 3-D view's region.
TEST_F(Viewer, ScreenshotMatchesRender) {
    NEED_VIEWER();
    const std::string vol = blobs_volume();
    const fs::path shot = scratch("shot.png"), ref = scratch("ref.png");
    fs::remove(shot);
    fs::remove(ref);
    const std::string common = " --alpha-range 30:255 --camera 40,25,2.5 --size 160x120 --threads 2";
    const auto v = run_view_x(vol + common + " --screenshot " + shot.string());
    ASSERT_EQ(v.status, 0) << v.err;
    const auto r = run_cli("render " + vol + common + " --out " + ref.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto window = kdskip::png::read_png(shot);
    const auto reference = kdskip::png::read_png(ref);
    ASSERT_GE(window.width, 160 + 400);
    ASSERT_GE(window.height, 120);
    EXPECT_GT(lit_pixels(reference, 160, 120), 200);  // the volume is there
    EXPECT_LE(mismatch(window, reference), 0.001);
    // The panel beside the view is drawn (the editor's canvas, text).
    EXPECT_GT(lit_pixels(window, window.width, window.height), lit_pixels(window, 160, 120) + 2000);
}

// A TF file that is not one: a message in the window (and the log), no crash.
TEST_F(Viewer, BadTfFileIsAMessage) {
    NEED_VIEWER();
    const fs::path bad = scratch("bad_tf.json"), script = scratch("load_bad.json"), log = scratch("load_bad.jsonl");
    write_text(bad, "[{\"Points\": [1, 2");
    write_text(script, R"({"actions": [{"do": "load_tf", "file": ")" + bad.string() +
                           R"("}, {"do": "wait", "frames": 2}]})");
    fs::remove(log);
    const auto v = run_view_x(blobs_volume() + " --size 64x64 --threads 2 --script " + script.string() +
                              " --log " + log.string());
    ASSERT_EQ(v.status, 0) << v.err;
    const auto frames = read_log(log);
    ASSERT_GE(frames.size(), 2u);
    ASSERT_TRUE(frames.back().contains("message")) << frames.back();
    EXPECT_NE(frames.back()["message"].get<std::string>().find("malformed JSON"), std::string::npos) << frames.back();
}

// The issue's session: 50 TF edits dragged on aneurism. Every frame's tree
// is the one `kdskip build` makes for that frame's TF (in cell mode with the
// renderer's parameters), and the final screenshot is `kdskip render`'s.
TEST_F(Viewer, ScriptedDragOnAneurism) {
    NEED_VIEWER();
    if (kdskip::testing::quick()) GTEST_SKIP() << "KDSKIP_TEST_QUICK: the 50-frame real-volume session is left out";
    const fs::path vol = kdskip::testing::shared_data() / "aneurism_256x256x256_uint8.raw";
    KDSKIP_NEED_DATA(vol);
    const fs::path script = scratch("drag.json"), log = scratch("drag.jsonl"), shot = scratch("drag.png"),
                   final_tf = scratch("final.json");
    fs::remove(log);
    fs::remove(shot);
    fs::remove(final_tf);
    // Point 0 of the preset (x 40, opacity 0) dragged to 95 in 50 frames, one TF edit each.
    write_text(script, R"({"actions": [
        {"do": "wait", "frames": 2},
        {"do": "drag_point", "point": 0, "to": [95, 0], "frames": 50},
        {"do": "wait", "frames": 1},
        {"do": "save_tf", "file": ")" + final_tf.string() + R"("}]})");
    const fs::path tf_file = fs::path(KDSKIP_SOURCE_DIR) / "docs/tf/aneurism.json";
    const std::string common = " --camera 30,20,3.5 --size 256x256 --threads 2";
    const auto v = run_view_x(vol.string() + " --tf " + tf_file.string() + common + " --script " + script.string() +
                              " --log " + log.string() + " --screenshot " + shot.string());
    ASSERT_EQ(v.status, 0) << v.err;
    const auto frames = read_log(log);
    ASSERT_GE(frames.size(), 53u);

    const kdskip::Volume volume = kdskip::load_volume(vol);
    int rebuilt = 0;
    for (const auto& f : frames) rebuilt += f["rebuilt"].get<bool>();
    EXPECT_EQ(expect_cpu_trees(volume, frames), 50);
    EXPECT_GE(rebuilt, 50);
    // The TF moved: the first and the last trees differ.
    EXPECT_NE(frames.front()["nodes_crc32"], frames.back()["nodes_crc32"]);

    // `kdskip build --save` for the first, a middle and the last frame.
    for (std::size_t i : {std::size_t(0), frames.size() / 2, frames.size() - 1}) {
        const fs::path tf = scratch("frame.json"), tree = scratch("frame.kdt");
        write_text(tf, tf_of(frames[i]).to_paraview());
        const auto b = run_cli("build " + vol.string() + " --tf " + tf.string() +
                               " --tf-range preset --mode cell --dl 4 --leaf-div 1000 --gain-div 20 --threads 2 --force --save " +
                               tree.string());
        ASSERT_EQ(b.status, 0) << b.err;
        const kdskip::Tree saved = kdskip::Tree::load(tree);
        EXPECT_EQ(frames[i]["nodes_crc32"].get<std::uint32_t>(), nodes_crc(saved)) << "frame " << i;
    }

    // The final screenshot against `kdskip render` of the TF the viewer
    // saved at the end (its colours too) and the last camera.
    const fs::path ref = scratch("final_ref.png");
    EXPECT_EQ(kdskip::TransferFunction::load_paraview(final_tf).visible_set_hash(), tf_of(frames.back()).visible_set_hash());
    fs::remove(ref);
    const auto r = run_cli("render " + vol.string() + " --tf " + final_tf.string() + " --tf-range preset --camera " +
                           frames.back()["camera"].get<std::string>() + " --size 256x256 --threads 2 --out " + ref.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto window = kdskip::png::read_png(shot);
    const auto reference = kdskip::png::read_png(ref);
    EXPECT_GT(lit_pixels(reference, 256, 256), 1000);
    EXPECT_LE(mismatch(window, reference), 0.001);
}

// The mouse, as GLFW would report it: a drag in the 3-D view orbits, the
// wheel zooms; in the TF editor a click adds a point, a drag moves it, a
// right click deletes it.
TEST_F(Viewer, MouseOrbitsZoomsAndEditsTheTf) {
    NEED_VIEWER();
    const fs::path script = scratch("mouse.json"), log = scratch("mouse.jsonl");
    // The view is 200x200 at the top left; the editor's canvas lies about
    // 208..630 x 63..213 in the panel beside it.
    write_text(script, R"({"actions": [
        {"do": "wait", "frames": 2},
        {"do": "mouse", "at": [100, 100]},
        {"do": "mouse", "at": [100, 100], "down": true},
        {"do": "mouse", "at": [160, 110], "frames": 5},
        {"do": "mouse", "at": [160, 110], "down": false},
        {"do": "mouse", "at": [415, 140]},
        {"do": "mouse", "at": [415, 140], "down": true},
        {"do": "mouse", "at": [440, 120], "frames": 3},
        {"do": "mouse", "at": [440, 120], "down": false},
        {"do": "wait", "frames": 1},
        {"do": "mouse", "at": [440, 120], "button": 1, "down": true},
        {"do": "mouse", "at": [440, 120], "button": 1, "down": false},
        {"do": "mouse", "at": [100, 100], "wheel": 2},
        {"do": "wait", "frames": 2}]})");
    const auto v = run_view_x(blobs_volume() + " --size 200x200 --camera 30,20,4 --threads 2 --script " +
                              script.string() + " --log " + log.string());
    ASSERT_EQ(v.status, 0) << v.err;
    const auto frames = read_log(log);
    ASSERT_GE(frames.size(), 22u);
    const auto camera = [](const nlohmann::json& f) {
        std::array<double, 3> a{};
        std::sscanf(f["camera"].get<std::string>().c_str(), "%lf,%lf,%lf", &a[0], &a[1], &a[2]);
        return a;
    };
    const auto points = [](const nlohmann::json& f) { return f["tf_points"].size(); };
    EXPECT_EQ(camera(frames[0])[0], 30);
    EXPECT_NEAR(camera(frames[9])[0], 30 - 60 * 0.4, 1e-9);  // 0.4 degrees per pixel, dragged left to right
    EXPECT_GT(camera(frames[9])[1], 20);
    EXPECT_EQ(points(frames[10]), 2u);
    ASSERT_EQ(points(frames[11]), 3u);  // the click added one
    const double added = frames[11]["tf_points"][1][0].get<double>();
    EXPECT_GT(frames[14]["tf_points"][1][0].get<double>(), added);  // and the drag moved it right
    EXPECT_GT(frames[14]["tf_points"][1][1].get<double>(), frames[11]["tf_points"][1][1].get<double>());  // and up
    EXPECT_TRUE(frames[12]["coarse"].get<bool>());  // progressive while dragging
    EXPECT_EQ(points(frames.back()), 2u);  // the right click deleted it
    EXPECT_FALSE(frames.back()["coarse"].get<bool>());
    EXPECT_LT(camera(frames.back())[2], 4);  // the wheel zoomed in
}

// --device gl: the GL ray caster in the window's context. Its screenshot is
// `kdskip render --device cpu`'s image within 2/255, and the GL renderer's
// name is on screen.
TEST_F(Viewer, GlScreenshotMatchesCpuRender) {
    NEED_GL_VIEWER();
    const std::string vol = blobs_volume();
    const fs::path shot = scratch("gl_shot.png"), ref = scratch("gl_ref.png"), log = scratch("gl_shot.jsonl");
    const std::string common = " --alpha-range 30:255 --camera 40,25,2.5 --size 160x120";
    const auto v = run_view_x(vol + common + " --device gl --screenshot " + shot.string() + " --log " + log.string());
    ASSERT_EQ(v.status, 0) << v.err;
    const auto r = run_cli("render " + vol + common + " --device cpu --threads 2 --out " + ref.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto window = kdskip::png::read_png(shot);
    const auto reference = kdskip::png::read_png(ref);
    EXPECT_GT(lit_pixels(reference, 160, 120), 200);
    EXPECT_LE(mismatch(window, reference), 0.001);
    const auto frames = read_log(log);
    ASSERT_FALSE(frames.empty());
    EXPECT_FALSE(frames.back().contains("message")) << frames.back();
    EXPECT_NE(frames.back()["renderer"].get<std::string>(), "cpu");  // GL_RENDERER: the GL path drew it
}

// A window whose context is below 4.3 (Mesa capped at 3.3): one clear error.
TEST_F(Viewer, GlNeedsOpenGl43) {
    NEED_GL_VIEWER();
    const auto v = run_view_x(blobs_volume() + " --device gl --size 64x64", "MESA_GL_VERSION_OVERRIDE=3.3");
    EXPECT_EQ(v.status, 2);
    EXPECT_NE(v.err.find("kdskip: error: --device gl: the window's OpenGL context is 3.3"), std::string::npos) << v.err;
    EXPECT_NE(v.err.find("needs OpenGL 4.3"), std::string::npos) << v.err;
    EXPECT_EQ(std::count(v.err.begin(), v.err.end(), '\n'), 1) << v.err;
}

// A short TF drag rendered by the GL ray caster: every frame's tree is the
// CPU builder's for that frame's TF (the GL renderer uploads the CPU tree).
TEST_F(Viewer, GlScriptedDragTreesMatchCpu) {
    NEED_GL_VIEWER();
    const fs::path script = scratch("gl_drag.json"), log = scratch("gl_drag.jsonl");
    write_text(script, R"({"actions": [
        {"do": "wait", "frames": 1},
        {"do": "drag_point", "point": 0, "to": [140, 0], "frames": 4},
        {"do": "wait", "frames": 1}]})");
    const auto v = run_view_x(blobs_volume() + " --device gl --size 128x128 --script " +
                              script.string() + " --log " + log.string());
    ASSERT_EQ(v.status, 0) << v.err;
    const auto frames = read_log(log);
    ASSERT_GE(frames.size(), 6u);
    const kdskip::Volume volume = kdskip::load_volume(blobs_volume());
    EXPECT_EQ(expect_cpu_trees(volume, frames), 4);
    EXPECT_NE(frames.front()["nodes_crc32"], frames.back()["nodes_crc32"]);  // the drag changed the tree
    for (const auto& f : frames) EXPECT_NE(f["renderer"].get<std::string>(), "cpu") << "frame " << f["frame"];
}

// Script numbers that are not what their field needs, and a screenshot that
// is not a PNG: one error line before any window opens (issue 25: 3e9 was an
// undefined double-to-int conversion, 0.5 silently point 0, x.jpg got PNG
// bytes).
TEST_F(Viewer, ScriptRefusesBadIndicesAndNonPngScreenshots) {
    if (!kViewerBuilt) GTEST_SKIP() << "kdskip view is not built here (GLFW / Dear ImGui missing)";
    const fs::path script = scratch("bad_numbers.json");
    const std::pair<std::string, std::string> cases[] = {
        {R"({"do": "drag_point", "point": 3e9, "to": [1, 1]})", R"("point" must be a point's index, a whole number 0..2147483647, got 3e+09)"},
        {R"({"do": "delete_point", "point": 0.5})", R"("point" must be a point's index, a whole number 0..2147483647, got 0.5)"},
        {R"({"do": "delete_point", "point": -1})", R"("point" must be a point's index)"},
        {R"({"do": "delete_point"})", R"("point" is missing)"},
        {R"({"do": "mouse", "at": [1, 1], "button": 1.5})", R"("button" must be 0, 1 or 2 (left, right, middle), got 1.5)"},
        {R"({"do": "mouse", "at": [1, 1], "button": 3e9})", R"("button" must be 0, 1 or 2)"},
        {R"({"do": "mouse", "at": [1e300, 1]})", R"("at" must lie within +-1e6 (pixels or degrees))"},
        {R"({"do": "pan", "by": [0, -1e39]})", R"("by" must lie within +-1e6)"},
        {R"({"do": "mouse", "at": [1, 1], "wheel": 1e40})", R"("wheel" must lie within +-1e6)"},
        {R"({"do": "screenshot", "file": "x.jpg"})", "(screenshot): x.jpg: kdskip writes PNG images only; give a name ending in .png"},
        {R"({"do": "label", "id": 2})", R"((label): give "visible", "opacity" or "color")"},
        {R"({"do": "label", "id": 2, "opacity": 1.5})", R"("opacity" must lie in [0, 1])"},
        {R"({"do": "labels_show", "ids": [1.5]})", "(labels_show): label ids must be 32-bit integers"},
        {R"({"do": "add_point", "at": [1, 1], "channel": 4})", R"("channel" must be a channel, a whole number 0..3, got 4)"},
        {R"({"do": "boxes", "on": true, "channel": 1})", R"("channel" is for the TF actions only)"},
    };
    for (const auto& [action, error] : cases) {
        write_text(script, R"({"actions": [{"do": "wait"}, )" + action + "]}");
        const auto v = run_view(blobs_volume() + " --script " + script.string());
        EXPECT_EQ(v.status, 2) << action;
        EXPECT_NE(v.err.find("kdskip: error: --script " + script.string() + ": action 1 "), std::string::npos) << v.err;
        EXPECT_NE(v.err.find(error), std::string::npos) << action << "\n" << v.err;
        EXPECT_EQ(std::count(v.err.begin(), v.err.end(), '\n'), 1) << v.err;
    }
}

namespace {

// Cameras the renderer refuses (issue 25: the viewer waited for their frame
// forever and wrote no log): each is a message in the log, the view stays,
// the script goes on to its end, exit 0, with the log and --screenshot.
void expect_refused_cameras_end(const kdskip::testing::CliRun& v, const std::vector<nlohmann::json>& frames,
                                const fs::path& shot) {
    ASSERT_NE(v.status, 124) << "the viewer hung (killed after its timeout)";
    ASSERT_EQ(v.status, 0) << v.err;
    ASSERT_GE(frames.size(), 7u);
    const auto message = [&](std::size_t i) {
        return frames[i].contains("message") ? frames[i]["message"].get<std::string>() : std::string();
    };
    // 0: the refused camera before any image, 1: zoom x1e7, 3, 4: the
    // other refused cameras, then waits.
    EXPECT_NE(message(0).find("script: camera: camera distance must be positive"), std::string::npos) << frames[0];
    EXPECT_NE(message(1).find("script: zoom: camera distance must be positive"), std::string::npos) << frames[1];
    EXPECT_NE(message(3).find("script: camera: camera elevation must be within -90..90 degrees, got 95"), std::string::npos)
        << frames[3];
    EXPECT_NE(message(4).find("script: camera: camera angles must be finite"), std::string::npos) << frames[4];
    for (const auto& f : frames) EXPECT_EQ(f["camera"].get<std::string>(), "30,20,3") << f;  // never taken
    EXPECT_FALSE(frames.back()["coarse"].get<bool>());
    EXPECT_EQ(frames.back()["image"][0].get<int>(), 64);  // a full frame of the view that stayed
    EXPECT_TRUE(fs::exists(shot));
}

const char* kRefusedCameras = R"({"actions": [
    {"do": "camera", "camera": "0,0,2e6"},
    {"do": "zoom", "factor": 1e7},
    {"do": "wait"},
    {"do": "camera", "camera": "0,95"},
    {"do": "camera", "camera": "nan,0"},
    {"do": "wait", "frames": 2}]})";

}  // namespace

TEST_F(Viewer, RefusedCameraIsAMessageAndTheScriptEnds) {
    NEED_VIEWER();
    const fs::path script = scratch("refused.json"), log = scratch("refused.jsonl"), shot = scratch("refused.png");
    write_text(script, kRefusedCameras);
    const auto v = run_view_x(blobs_volume() + " --size 64x64 --camera 30,20,3 --threads 2 --script " + script.string() +
                                  " --log " + log.string() + " --screenshot " + shot.string(),
                              "", "", 60);
    expect_refused_cameras_end(v, read_log(log), shot);
}

TEST_F(Viewer, GlRefusedCameraIsAMessageAndTheScriptEnds) {
    NEED_GL_VIEWER();
    const fs::path script = scratch("gl_refused.json"), log = scratch("gl_refused.jsonl"), shot = scratch("gl_refused.png");
    write_text(script, kRefusedCameras);
    const auto v = run_view_x(blobs_volume() + " --device gl --size 64x64 --camera 30,20,3 --script " + script.string() +
                                  " --log " + log.string() + " --screenshot " + shot.string(),
                              "", "", 120);
    expect_refused_cameras_end(v, read_log(log), shot);
}

// A screenshot action whose file cannot be written (issue 25: exit 2, no
// log): a message as for save_tf, and the script goes on.
TEST_F(Viewer, ScreenshotToABadFolderIsAMessage) {
    NEED_VIEWER();
    const fs::path script = scratch("bad_shot.json"), log = scratch("bad_shot.jsonl"), good = scratch("good_shot.png");
    fs::remove(good);
    write_text(script, R"({"actions": [
        {"do": "wait"},
        {"do": "screenshot", "file": "/nonexistent-folder/x.png"},
        {"do": "screenshot", "file": ")" + good.string() + R"("},
        {"do": "wait"}]})");
    const auto v = run_view_x(blobs_volume() + " --size 64x64 --threads 2 --script " + script.string() + " --log " +
                                  log.string(),
                              "", "", 60);
    ASSERT_EQ(v.status, 0) << v.err;
    const auto frames = read_log(log);
    ASSERT_GE(frames.size(), 4u);
    ASSERT_TRUE(frames[1].contains("message")) << frames[1];
    EXPECT_EQ(frames[1]["message"].get<std::string>(),
              "script: screenshot: /nonexistent-folder/x.png: no such folder /nonexistent-folder");
    EXPECT_FALSE(frames[1].contains("screenshot")) << frames[1];
    EXPECT_EQ(frames[2]["screenshot"].get<std::string>(), good.string());
    EXPECT_GE(kdskip::png::read_png(good).width, 64 + 400);
}

// The TF editor's curve, thinned for drawing: at most 4 points per pixel
// column, each column's first, last, lowest and highest kept, so that the
// drawn curve covers the same pixels; a curve with a point or less per
// column is kept whole.
TEST(ThinPolyline, KeepsEachColumnsExtremesAndEnds) {
    std::vector<std::array<float, 2>> curve;
    const std::size_t n = 1000000;
    for (std::size_t i = 0; i < n; ++i)
        curve.push_back({10.0f + 400.0f * float(i) / float(n), 150.0f * float(0.5 + 0.5 * std::sin(double(i) * 0.01))});
    const auto keep = kdskip::view::thin_polyline(n, [&](std::size_t i) { return curve[i]; });
    EXPECT_LE(keep.size(), 4u * 401u);
    ASSERT_FALSE(keep.empty());
    EXPECT_EQ(keep.front(), 0u);
    EXPECT_EQ(keep.back(), n - 1);
    EXPECT_TRUE(std::is_sorted(keep.begin(), keep.end()));
    // Per column, the kept points span what all of them span.
    std::map<int, std::array<float, 2>> all, kept;
    const auto span = [](std::map<int, std::array<float, 2>>& m, const std::array<float, 2>& p) {
        const int c = int(std::floor(p[0]));
        auto [it, fresh] = m.try_emplace(c, std::array<float, 2>{p[1], p[1]});
        it->second = {std::min(it->second[0], p[1]), std::max(it->second[1], p[1])};
    };
    for (const auto& p : curve) span(all, p);
    for (std::size_t i : keep) span(kept, curve[i]);
    EXPECT_EQ(all, kept);
    // The points where the curve crosses from one column to the next are kept.
    for (std::size_t i = 1; i < n; ++i)
        if (std::floor(curve[i][0]) != std::floor(curve[i - 1][0])) {
            EXPECT_TRUE(std::binary_search(keep.begin(), keep.end(), i - 1)) << i;
            EXPECT_TRUE(std::binary_search(keep.begin(), keep.end(), i)) << i;
        }

    const std::vector<std::array<float, 2>> few = {{0, 5}, {3.5f, 1}, {3.6f, 2}, {10, 7}};
    const auto all_few = kdskip::view::thin_polyline(few.size(), [&](std::size_t i) { return few[i]; });
    EXPECT_EQ(all_few, (std::vector<std::size_t>{0, 1, 2, 3}));
}

// A TF of 10^6 points (issue 25: the editor handed every point to ImGui's
// AddPolyline, which overflowed the stack; at 2e5 a frame took 10 s and
// 1.2 GB): the viewer opens it and screenshots it, in bounded time and
// memory, and renders every point of it (the same image as `kdskip render`).
TEST_F(Viewer, TfOfAMillionPoints) {
    NEED_VIEWER();
    if (std::system("test -x /usr/bin/time") != 0) GTEST_SKIP() << "GNU time (/usr/bin/time) is missing";
    const fs::path tf = scratch("million.json"), shot = scratch("million.png"), ref = scratch("million_ref.png"),
                   rss = scratch("million.rss");
    {
        std::ofstream out(tf, std::ios::binary);
        out << R"([{"Name": "million", "Points": [)";
        const int n = 1000000;
        char buf[64];
        for (int i = 0; i < n; ++i) {
            // Opacity 0 below 30 and a ripple above, in ParaView's [0, 1]
            // (spread over the volume's values).
            const double x = double(i) / (n - 1), a = x < 30.0 / 255 ? 0.0 : 0.5 + 0.4 * std::sin(i * 0.01);
            std::snprintf(buf, sizeof buf, "%s%.9g, %.6g, 0.5, 0", i ? ", " : "", x, a);
            out << buf;
        }
        out << "]}]";
    }
    fs::remove(shot);
    fs::remove(ref);
    const std::string common = " --tf " + tf.string() + " --camera 40,25,2.5 --size 96x96 --threads 2";
    const auto v = run_view_x(blobs_volume() + common + " --screenshot " + shot.string(), "",
                              "/usr/bin/time -f %M -o " + rss.string(), 120);
    ASSERT_NE(v.status, 124) << "the viewer took over 120 s";
    ASSERT_EQ(v.status, 0) << v.err;
    std::ifstream in(rss);
    long kb = 0;
    in >> kb;
    EXPECT_GT(kb, 0);
    EXPECT_LT(kb, 800L * 1024) << "peak RSS " << kb << " KB";  // the TF itself, parsed, is about 200 MB
    const auto r = run_cli("render " + blobs_volume() + common + " --out " + ref.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto window = kdskip::png::read_png(shot), reference = kdskip::png::read_png(ref);
    EXPECT_GT(lit_pixels(reference, 96, 96), 200);
    EXPECT_LE(mismatch(window, reference), 0.001);
}

namespace {

// A 24^3 uint8 label volume as dir/NAME_24x24x24_uint8.raw: background 0 and
// three boxes of labels 1, 2 and 3 side by side along x.
std::string label_boxes(const fs::path& dir) {
    const kdskip::Dims dims{24, 24, 24};
    std::vector<std::byte> voxels(std::size_t(dims[0] * dims[1] * dims[2]), std::byte{0});
    for (std::int64_t z = 6; z < 18; ++z)
        for (std::int64_t y = 6; y < 18; ++y)
            for (std::int64_t x = 2; x < 22; ++x)
                voxels[std::size_t((z * dims[1] + y) * dims[0] + x)] = std::byte(1 + (x - 2) * 3 / 20);
    const fs::path p = dir / "labels_24x24x24_uint8.raw";
    kdskip::save_raw(kdskip::Volume(dims, kdskip::ScalarType::UInt8, std::move(voxels)), p);
    return p.string();
}

const nlohmann::json& frame_of(const std::vector<nlohmann::json>& frames, const std::string& action) {
    const auto it = std::find_if(frames.begin(), frames.end(), [&](const auto& f) { return f["action"] == action; });
    if (it == frames.end()) throw std::runtime_error("no frame of action " + action);
    return *it;
}

}  // namespace

// A label volume (--labels): a scripted toggle of one label rebuilds at once
// (the log says so, with its tree), the image changes, and the screenshots
// before and after are `kdskip render --labels`'s with and without --hide.
TEST_F(Viewer, LabelToggleRebuildsAndMatchesRender) {
    NEED_VIEWER();
    const std::string vol = label_boxes(dir_);
    const fs::path script = scratch("labels.json"), log = scratch("labels.jsonl"), before = scratch("before.png"),
                   after = scratch("after.png");
    write_text(script, R"({"actions": [
        {"do": "wait", "frames": 1},
        {"do": "screenshot", "file": ")" + before.string() + R"("},
        {"do": "label", "id": 2, "visible": false},
        {"do": "wait", "frames": 1}]})");
    const std::string common = " --labels --camera 30,20,2.5 --size 128x128 --threads 2";
    const auto v = run_view_x(vol + common + " --script " + script.string() + " --log " + log.string() +
                              " --screenshot " + after.string());
    ASSERT_EQ(v.status, 0) << v.err;
    const auto frames = read_log(log);
    ASSERT_GE(frames.size(), 4u);
    EXPECT_EQ(frames.front()["labels_visible"], nlohmann::json({1, 2, 3}));
    const auto& toggle = frame_of(frames, "label");
    EXPECT_TRUE(toggle["rebuilt"].get<bool>()) << toggle;
    EXPECT_EQ(toggle["rebuilt_channels"], nlohmann::json({0}));
    EXPECT_EQ(toggle["labels_visible"], nlohmann::json({1, 3}));
    EXPECT_NE(toggle["nodes_crc32"], frames.front()["nodes_crc32"]);  // the tree followed
    std::vector<kdskip::png::Pixels> references;
    for (const auto& [shot, hide] : {std::pair{before, std::string()}, std::pair{after, std::string(" --hide 2")}}) {
        const fs::path ref = scratch("ref" + std::to_string(hide.size()) + ".png");
        const auto r = run_cli("render " + vol + common + hide + " --out " + ref.string());
        ASSERT_EQ(r.status, 0) << r.err;
        references.push_back(kdskip::png::read_png(ref));
        EXPECT_GT(lit_pixels(references.back(), 128, 128), 500) << hide;
        EXPECT_LE(mismatch(kdskip::png::read_png(shot), references.back()), 0.001) << hide;
    }
    EXPECT_GT(mismatch(kdskip::png::read_png(before), references[1]), 0.05);  // label 2 went
}

// Two channels (--channel FILE): a scripted drag of channel 1's TF sends
// only that channel's TF (only it is rebuilt; channel 0's stays), and the
// final screenshot is `kdskip render` of the two TFs the viewer saved.
TEST_F(Viewer, ChannelTfEditRebuildsOnlyThatChannel) {
    NEED_VIEWER();
    const kdskip::Dims dims{40, 36, 32};
    const fs::path a = scratch("a_40x36x32_uint8.raw"), b = scratch("b_40x36x32_uint8.raw");
    kdskip::save_raw(kdskip::procedural::sparse_blobs(dims, 12, 3), a);
    kdskip::save_raw(kdskip::procedural::sparse_blobs(dims, 12, 7), b);
    const fs::path script = scratch("channels.json"), log = scratch("channels.jsonl"), shot = scratch("channels.png"),
                   tf0 = scratch("tf0.json"), tf1 = scratch("tf1.json");
    write_text(script, R"({"actions": [
        {"do": "wait", "frames": 1},
        {"do": "drag_point", "channel": 1, "point": 0, "to": [160, 0]},
        {"do": "wait", "frames": 1},
        {"do": "save_tf", "channel": 0, "file": ")" + tf0.string() + R"("},
        {"do": "save_tf", "channel": 1, "file": ")" + tf1.string() + R"("}]})");
    const std::string common = " --camera 40,25,2.5 --size 128x128 --threads 2";
    const auto v = run_view_x(a.string() + " --channel " + b.string() + common + " --script " + script.string() +
                              " --log " + log.string() + " --screenshot " + shot.string());
    ASSERT_EQ(v.status, 0) << v.err;
    const auto frames = read_log(log);
    ASSERT_GE(frames.size(), 4u);
    EXPECT_EQ(frames.front()["rebuilt_channels"], nlohmann::json({0, 1}));
    const auto& drag = frame_of(frames, "drag_point");
    EXPECT_EQ(drag["rebuilt_channels"], nlohmann::json({1})) << drag;
    EXPECT_GT(drag["rebuild_ms"].get<double>(), 0.0);
    EXPECT_EQ(drag["channel_tf_hashes"][0], frames.front()["channel_tf_hashes"][0]);
    EXPECT_NE(drag["channel_tf_hashes"][1], frames.front()["channel_tf_hashes"][1]);
    const fs::path ref = scratch("channels_ref.png");
    const auto r = run_cli("render " + a.string() + " --channel " + b.string() + " --tf " + tf0.string() + " --tf " +
                           tf1.string() + " --tf-range preset" + common + " --out " + ref.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto window = kdskip::png::read_png(shot), reference = kdskip::png::read_png(ref);
    EXPECT_GT(lit_pixels(reference, 128, 128), 500);
    EXPECT_LE(mismatch(window, reference), 0.001);
}
