// SPDX-License-Identifier: Apache-2.0
// `kdskip view`: the 3-D view (kdskip's renderer into a texture, progressive
// on the CPU), the TF editor and the tree's figures beside it.
#include "view/viewer.hpp"

#define GLFW_INCLUDE_NONE
#include <GL/gl.h>
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kdskip/error.hpp"
#include "kdskip/gl.hpp"
#include "tools/png.hpp"
#include "util/atomic_file.hpp"
#include "view/backend.hpp"
#include "view/label_list.hpp"
#include "view/script.hpp"
#include "view/tf_editor.hpp"

namespace kdskip::view {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

constexpr int kPanelWidth = 430;
constexpr int kMinHeight = 660;
constexpr int kCoarse = 4;                // progressive frames: 1/4 of the size per axis
constexpr double kSettleMs = 150;         // no input for this long: the full frame
constexpr double kOrbitDegreesPerPixel = 0.4;

std::string glfw_error_text;
void on_glfw_error(int, const char* text) { glfw_error_text = text ? text : ""; }

// The camera as its --camera text reads back: what the window shows is
// what `kdskip render --camera` renders.
Camera quantised(const Camera& c) { return cli::parse_camera(cli::camera_text(c), c); }

std::string hex64(std::uint64_t v) {
    char t[20];
    std::snprintf(t, sizeof t, "%016llx", (unsigned long long)v);
    return t;
}

// GLFW, the window and Dear ImGui, torn down in order whatever happens.
struct Window {
    GLFWwindow* window = nullptr;
    bool imgui = false, imgui_glfw = false, imgui_gl = false;
    std::string gl_version, gl_renderer;
    int gl_major = 0, gl_minor = 0;
    Window(int width, int height, bool scripted) {
        glfwSetErrorCallback(on_glfw_error);
        if (!glfwInit())
            throw Error("cannot open a window (" + glfw_error_text +
                        "); without a display, run it under xvfb-run -a");
        // GL 4.3 core where there is one (the GPU renderer needs it), else 3.3
        // core, which the CPU path's texture and Dear ImGui need.
        for (const auto& [major, minor] : {std::pair{4, 3}, std::pair{3, 3}}) {
            glfwDefaultWindowHints();
            glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, major);
            glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, minor);
            glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
            glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
            glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
            if (scripted) glfwWindowHint(GLFW_FOCUS_ON_SHOW, GLFW_FALSE);
            window = glfwCreateWindow(width, height, "kdskip view", nullptr, nullptr);
            if (window) break;
        }
        if (!window) {
            glfwTerminate();
            throw Error("no OpenGL 3.3 context for the window (" + glfw_error_text + ")");
        }
        glfwMakeContextCurrent(window);
        glfwSwapInterval(scripted ? 0 : 1);
        const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
        gl_version = version ? version : "?";
        const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
        gl_renderer = renderer ? renderer : "?";
        glGetIntegerv(GL_MAJOR_VERSION, &gl_major);
        glGetIntegerv(GL_MINOR_VERSION, &gl_minor);
        IMGUI_CHECKVERSION();
        ImGui::CreateContext();
        imgui = true;
        ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini left behind
        ImGui::StyleColorsDark();
        imgui_glfw = ImGui_ImplGlfw_InitForOpenGL(window, true);
        imgui_gl = ImGui_ImplOpenGL3_Init("#version 330");
        if (!imgui_glfw || !imgui_gl) throw Error("Dear ImGui could not start on this OpenGL context");
    }
    ~Window() {
        if (imgui_gl) ImGui_ImplOpenGL3_Shutdown();
        if (imgui_glfw) ImGui_ImplGlfw_Shutdown();
        if (imgui) ImGui::DestroyContext();
        if (window) glfwDestroyWindow(window);
        glfwTerminate();
    }
};

// The window's pixels (framebuffer) as RGBA rows top to bottom, opaque.
std::vector<std::uint8_t> read_window(int width, int height) {
    std::vector<std::uint8_t> rows(std::size_t(width) * std::size_t(height) * 4);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadBuffer(GL_BACK);
    glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
    std::vector<std::uint8_t> out(rows.size());
    const std::size_t stride = std::size_t(width) * 4;
    for (int y = 0; y < height; ++y)
        std::copy_n(rows.data() + std::size_t(height - 1 - y) * stride, stride, out.data() + std::size_t(y) * stride);
    for (std::size_t i = 3; i < out.size(); i += 4) out[i] = 255;
    return out;
}

TransferFunction default_tf(double lo, double hi) {
    return TransferFunction::from_points({{lo + 0.25 * (hi - lo), 0}, {hi, 0.6}});
}

// The TF editor of a channel, over its values and histogram, starting from
// the scene's TF (given with --tf or --alpha-range) or default_tf; a channel
// of several in its colour unless the TF has colours.
TfEditor channel_editor(const cli::Scene& scene, std::size_t channel, bool have_tf) {
    const Volume& volume = scene.channels[channel];
    const auto values = value_range(volume);
    const double lo = values ? (*values)[0] : 0.0, hi = values && (*values)[1] > lo ? (*values)[1] : lo + 1;
    const bool integer = volume.type() != ScalarType::Float32 && volume.type() != ScalarType::Float64;
    TfEditor editor(lo, hi, integer, Histogram::of(volume, lo, hi, 256));
    TransferFunction tf = have_tf ? scene.tfs[channel] : default_tf(lo, hi);
    if (scene.channels.size() > 1 && tf.color_points().empty()) tf = tf.tinted(channel_color(int(channel)));
    editor.set(tf);
    return editor;
}

ImVec4 imgui_color(const std::array<double, 3>& rgb, double scale) {
    return ImVec4(float(rgb[0] * scale), float(rgb[1] * scale), float(rgb[2] * scale), 1);
}

// ", values LO .. HI" of an editor's range.
std::string format_values(const TfEditor& editor) {
    char text[64];
    std::snprintf(text, sizeof text, ", values %.6g .. %.6g", editor.lo(), editor.hi());
    return text;
}

nlohmann::json json_hash(const TransferFunction& tf) { return hex64(tf.visible_set_hash()); }

}  // namespace

int run(const cli::ViewOptions& o) {
    // Everything that can be checked without the data or a window first.
    const bool use_gl = o.device == "gl";
    if (use_gl && !gl::available())
        throw Error("--device gl: kdskip was built without the GL renderer (KDSKIP_GL off, or libepoxy-dev / "
                    "libegl-dev missing); use --device cpu");
    const auto [width, height] = cli::parse_size(o.size, "--size");
    if (width < 16 || height < 16 || width > 4096 || height > 4096)
        throw Error("--size: the 3-D view must be 16x16 to 4096x4096, got " + o.size);
    const Camera initial_camera = quantised(cli::parse_camera(o.camera));
    RenderOptions full;
    full.width = width;
    full.height = height;
    check_render_input(initial_camera, full);
    const Skip initial_skip = *parse_skip(o.skip);
    const int threads = cli::resolve_threads(o.threads);
    if (!o.screenshot.empty()) cli::check_png_out(o.screenshot, o.force, "--screenshot");
    if (!o.log.empty()) cli::check_output(o.log, o.force, "--log ");
    const bool scripted = !o.script.empty();
    const Script loaded = scripted ? load_script(o.script) : Script{};
    const std::vector<Action>& script = loaded.actions;
    // Scripts (unless they say otherwise) and screenshots wait for each
    // frame's image, so that the log has each frame's tree; the window never
    // waits.
    const bool wait_for_images = scripted ? loaded.wait_for_images : !o.screenshot.empty();
    const bool have_tf = !o.input.tf.empty() || !o.input.alpha_range.empty();
    // Without a TF the editors start from default_tf; the scene's TFs (the
    // renderer's first) are the same ramp, placed on each channel's values.
    cli::InputOptions input = o.input;
    (void)o.input.range();  // (a bad --tf-range is an error without a TF too)
    if (!have_tf) {
        input.fallback_tf = TransferFunction::from_points({{0, 0}, {0.25, 0}, {1, 0.6}});
        input.tf_range = "data";
    }
    const cli::Scene scene = input.scene(threads);
    const Volume& volume = scene.volume();
    // What the panel edits: a label volume's label list, else one TF editor
    // per channel. tf_dirty: the channels whose TF changed since the last job.
    std::optional<LabelList> label_list;
    std::vector<TfEditor> editors;
    if (scene.labels) {
        label_list.emplace(*scene.labels, scene.label_counts);
    } else {
        for (std::size_t c = 0; c < scene.channels.size(); ++c) editors.push_back(channel_editor(scene, c, have_tf));
    }
    const int channel_count = int(scene.channels.size());
    // A label list starts with the scene's table, whose TF the renderer was
    // made with (a table of thousands of labels takes seconds to build once).
    std::vector<char> tf_dirty(std::size_t(channel_count), label_list ? 0 : 1);
    const auto any_tf_dirty = [&] { return std::find(tf_dirty.begin(), tf_dirty.end(), 1) != tf_dirty.end(); };
    const auto channel_tf = [&](int c) -> const TransferFunction& {
        return label_list ? label_list->transfer_function() : editors[std::size_t(c)].transfer_function();
    };
    const auto any_dragging = [&] {
        return std::any_of(editors.begin(), editors.end(), [](const TfEditor& e) { return e.dragging(); });
    };
    std::optional<int> select_tab;  // the channel tab a script's TF action selects
    std::size_t shown_channel = 0;  // the channel whose editor is on screen (its messages shown)
    // The CPU renderer (and its first tree builder's prepare) before the
    // window: a volume it refuses is a one-line error without a window
    // flashing by. The GL renderer needs the window's context: it is made
    // after the Window (and destroyed before it, while the context lives).
    std::unique_ptr<RenderService> cpu_service;
    RendererConfig config;
    config.device = use_gl ? Device::Gl : Device::Cpu;
    config.threads = threads;
    if (!use_gl) cpu_service = std::make_unique<RenderService>(renderer_factory(scene, config), initial_skip);

    const int window_w = width + kPanelWidth, window_h = std::max(height, kMinHeight);
    Window win(window_w, window_h, scripted || !o.screenshot.empty());
    std::unique_ptr<RenderService> gl_service;
    if (use_gl) {
        if (win.gl_major * 10 + win.gl_minor < 43)
            throw Error("--device gl: the window's OpenGL context is " + win.gl_version + " (" + win.gl_renderer +
                        "); the GL renderer needs OpenGL 4.3 (compute shaders); use --device cpu");
        gl_service = std::make_unique<RenderService>(renderer_factory(scene, config), initial_skip);
    }
    // GL state shared with Dear ImGui: GlRenderer leaves its program
    // unbound and texture unit 0 active, and binds only a 3-D texture and
    // shader-storage buffers; ImGui's opengl3 backend sets (and restores)
    // everything it draws with every frame (ImGui_ImplOpenGL3_SetupRenderState:
    // program, VAO, buffers, blend, scissor, viewport, unit 0's 2-D texture),
    // and the upload of the image below sets its own unpack alignment.
    RenderService& service = use_gl ? *gl_service : *cpu_service;
    // What renders, on screen.
    const std::string device_text = use_gl ? "gl renderer: " + win.gl_renderer + ", " + std::to_string(threads) + " threads"
                                           : win.gl_version + ", " + std::to_string(threads) + " threads, cpu renderer";

    // The state the UI edits.
    Camera camera = initial_camera;
    std::array<float, 2> pan{0, 0};  // of the image in the window (view only)
    Skip skip = initial_skip;
    bool boxes = false;
    std::string message;  // a problem to show (a failed frame, a script's bad file)

    // What is on screen.
    GLuint texture = 0;
    glGenTextures(1, &texture);
    Result shown;
    bool have_image = false;
    double last_full_ms = 0, last_coarse_ms = 0, last_rebuild_ms = 0;

    bool view_dirty = true;  // since the last job
    bool last_job_coarse = false;
    std::uint64_t next_id = 1;
    auto last_input = Clock::now() - std::chrono::seconds(1);
    int view_drag = -1;  // mouse button dragging in the 3-D view

    std::size_t action = 0;
    int action_step = 0;
    std::array<float, 2> script_mouse{-1, -1};
    std::array<bool, 3> script_mouse_down{false, false, false};
    bool script_mouse_used = false;
    // The log is written as the frames go (a TF of 10^6 points is tens of
    // MB a line), and kept whatever ends the session: an error below still
    // leaves every frame before it.
    std::optional<AtomicFile> log;
    if (!o.log.empty()) log.emplace(o.log, o.force);
    struct KeepLog {
        std::optional<AtomicFile>& file;
        ~KeepLog() {
            if (!file || std::uncaught_exceptions() == 0) return;  // (a normal end commits below)
            try {
                file->commit();
            } catch (...) {  // the error on its way out is the one to report
            }
        }
    } keep_log{log};
    int frame = 0;
    bool done = false;
    bool first_full_shot = !scripted && !o.screenshot.empty();
    // The newest job's result: whether it has come, and its error. A frame
    // that failed is never waited for again: the full frame after a motion,
    // a screenshot and the end of the script go on without it.
    std::uint64_t last_result_id = 0;
    std::string last_error;

    // A camera the renderer refuses (a distance past 1e6 radii, an
    // elevation past 90 degrees, a NaN angle) is never taken: the view stays
    // and the message says why, instead of a frame that cannot come.
    const auto take_camera = [&](const Camera& c, const char* what) {
        try {
            const Camera q = quantised(c);
            check_render_input(q, full);
            camera = q;
            view_dirty = true;
            return true;
        } catch (const std::exception& e) {
            message = std::string("script: ") + what + ": " + e.what();
            return false;
        }
    };

    while (!done && !glfwWindowShouldClose(win.window)) {
        const auto frame_start = Clock::now();
        glfwPollEvents();
        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        ImGuiIO& io = ImGui::GetIO();
        // A script's mouse, once it has one, replaces GLFW's (before
        // NewFrame, where Dear ImGui turns it into clicks and drags).
        bool script_mouse_moving = false;
        if (scripted && action < script.size() && script[action].kind == Action::Kind::Mouse) {
            const Action& a = script[action];
            const double left = double(a.frames - action_step);
            script_mouse_moving = script_mouse_down[0] || script_mouse_down[1] || script_mouse_down[2];
            script_mouse[0] += float((a.xy[0] - script_mouse[0]) / left);
            script_mouse[1] += float((a.xy[1] - script_mouse[1]) / left);
            if (action_step + 1 == a.frames && a.down) script_mouse_down[std::size_t(a.index)] = *a.down;
            if (action_step == 0) io.MouseWheel += float(a.wheel);
            script_mouse_used = true;
        }
        if (script_mouse_used) {
            io.MousePos = ImVec2(script_mouse[0], script_mouse[1]);
            for (int b = 0; b < 3; ++b) io.MouseDown[b] = script_mouse_down[std::size_t(b)];
        }
        ImGui::NewFrame();

        // --- the script's step for this frame
        bool script_motion = false;
        std::string screenshot_now;
        std::string action_name;
        if (scripted && action < script.size()) {
            const Action& a = script[action];
            action_name = a.name();
            const double part = 1.0 / a.frames;
            // The editor a TF action edits (its channel's tab shown), or a
            // message and none.
            const auto edited = [&]() -> TfEditor* {
                if (label_list) {
                    message = "script: " + action_name + ": a label volume has no TF editor (label, labels_show)";
                    return nullptr;
                }
                if (a.channel >= channel_count) {
                    message = "script: " + action_name + ": no channel " + std::to_string(a.channel);
                    return nullptr;
                }
                if (channel_count > 1) select_tab = a.channel;
                shown_channel = std::size_t(a.channel);
                return &editors[shown_channel];
            };
            const auto needs_labels = [&]() -> LabelList* {
                if (!label_list) message = "script: " + action_name + ": not a label volume (view it with --labels)";
                return label_list ? &*label_list : nullptr;
            };
            switch (a.kind) {
                case Action::Kind::Wait: break;
                case Action::Kind::Camera:
                    try {
                        take_camera(cli::parse_camera(a.text, camera), "camera");
                    } catch (const std::exception& e) {
                        message = "script: camera: " + std::string(e.what());
                    }
                    break;
                case Action::Kind::Orbit: {
                    Camera c = camera;
                    c.azimuth += a.xy[0] * part;
                    c.elevation = std::clamp(c.elevation + a.xy[1] * part, -90.0, 90.0);
                    script_motion = take_camera(c, "orbit");
                    break;
                }
                case Action::Kind::Zoom: {
                    Camera c = camera;
                    c.distance = *quantised(camera).distance * std::pow(a.factor, part);
                    script_motion = take_camera(c, "zoom");
                    break;
                }
                case Action::Kind::Pan:
                    pan[0] += float(a.xy[0] * part);
                    pan[1] += float(a.xy[1] * part);
                    script_motion = true;
                    break;
                case Action::Kind::ResetView:
                    camera = initial_camera;
                    pan = {0, 0};
                    view_dirty = true;
                    break;
                case Action::Kind::DragPoint: {
                    TfEditor* editor = edited();
                    if (!editor) break;
                    if (a.index >= int(editor->points().size())) {
                        message = "script: drag_point: no point " + std::to_string(a.index);
                    } else {
                        // From where the point is to the target, in equal steps.
                        const OpacityPoint p = editor->points()[std::size_t(a.index)];
                        const double left = double(a.frames - action_step);
                        tf_dirty[std::size_t(a.channel)] |=
                            editor->move(a.index, p.x + (a.xy[0] - p.x) / left, p.alpha + (a.xy[1] - p.alpha) / left);
                        script_motion = true;
                    }
                    break;
                }
                case Action::Kind::AddPoint:
                    if (TfEditor* editor = edited()) {
                        editor->add(a.xy[0], a.xy[1]);
                        tf_dirty[std::size_t(a.channel)] = true;
                    }
                    break;
                case Action::Kind::DeletePoint: {
                    TfEditor* editor = edited();
                    if (!editor) break;
                    if (editor->remove(a.index))
                        tf_dirty[std::size_t(a.channel)] = true;
                    else
                        message = "script: delete_point: no point " + std::to_string(a.index) + " to delete";
                    break;
                }
                case Action::Kind::Boxes:
                    boxes = a.on;
                    view_dirty = true;
                    break;
                case Action::Kind::Skip:
                    if (auto s = parse_skip(a.text)) {
                        skip = *s;
                        view_dirty = true;
                    } else {
                        message = "script: skip: unknown mode \"" + a.text + "\"";
                    }
                    break;
                case Action::Kind::ColorMap: {
                    TfEditor* editor = edited();
                    if (!editor) break;
                    bool found = false;
                    for (const auto& m : builtin_color_maps())
                        if (m.name == a.text) editor->set_color_map(m), found = true;
                    try {
                        if (!found) editor->set_color_map(load_color_map(a.text));
                        tf_dirty[std::size_t(a.channel)] = true;
                    } catch (const std::exception& e) {
                        editor->set_message(e.what());
                    }
                    break;
                }
                case Action::Kind::LoadTf:
                    if (TfEditor* editor = edited()) tf_dirty[std::size_t(a.channel)] |= editor->load(a.text);
                    break;
                case Action::Kind::SaveTf:
                    if (TfEditor* editor = edited()) editor->save(a.text, o.force);
                    break;
                case Action::Kind::Label:
                    if (LabelList* labels = needs_labels()) {
                        // (Each edit runs, so that a bad id is one message.)
                        bool changed = false;
                        if (a.visible) changed |= labels->set_visible(a.id, *a.visible);
                        if (a.opacity) changed |= labels->set_opacity(a.id, *a.opacity);
                        if (a.color) changed |= labels->set_color(a.id, *a.color);
                        tf_dirty[0] |= changed;
                        if (!labels->message().empty()) message = "script: label: " + labels->message();
                    }
                    break;
                case Action::Kind::LabelsShow:
                    if (LabelList* labels = needs_labels()) {
                        tf_dirty[0] |= a.ids ? labels->show_only(*a.ids) : labels->show_all();
                        if (!labels->message().empty()) message = "script: labels_show: " + labels->message();
                    }
                    break;
                case Action::Kind::Screenshot:
                    // A file that cannot be written is a message, as for
                    // save_tf; the script goes on.
                    try {
                        cli::check_png_out(a.text, o.force, "script: screenshot");
                        screenshot_now = a.text;
                    } catch (const std::exception& e) {
                        message = e.what();
                    }
                    break;
                case Action::Kind::Mouse: script_motion = script_mouse_moving; break;  // (applied above)
            }
            if (++action_step >= a.frames) {
                ++action;
                action_step = 0;
            }
        }

        // --- the mouse in the 3-D view: orbit (left), pan (right, middle,
        // shift+left), zoom (wheel); R resets.
        const bool over_view = io.MousePos.x >= 0 && io.MousePos.y >= 0 && io.MousePos.x < width &&
                               io.MousePos.y < height && !io.WantCaptureMouse;
        for (int b = 0; b < 3; ++b)
            if (over_view && ImGui::IsMouseClicked(b)) view_drag = b;
        if (view_drag >= 0 && !ImGui::IsMouseDown(view_drag)) view_drag = -1;
        if (view_drag >= 0 && (io.MouseDelta.x != 0 || io.MouseDelta.y != 0)) {
            if (view_drag == 0 && !io.KeyShift) {
                camera.azimuth -= io.MouseDelta.x * kOrbitDegreesPerPixel;
                camera.elevation = std::clamp(camera.elevation + io.MouseDelta.y * kOrbitDegreesPerPixel, -90.0, 90.0);
                camera.azimuth = std::remainder(camera.azimuth, 360.0);
                camera = quantised(camera);
                view_dirty = true;
            } else {
                pan[0] += io.MouseDelta.x;
                pan[1] += io.MouseDelta.y;
            }
            last_input = Clock::now();
        }
        if (over_view && io.MouseWheel != 0) {
            camera.distance = std::clamp(*camera.distance * std::pow(0.9, double(io.MouseWheel)), 0.3, 100.0);
            camera = quantised(camera);
            view_dirty = true;
            last_input = Clock::now();
        }
        const auto reset_view = [&] {
            camera = initial_camera;
            pan = {0, 0};
            view_dirty = true;
        };
        if (!io.WantCaptureKeyboard && ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Home))) reset_view();
        if (!io.WantCaptureKeyboard && glfwGetKey(win.window, GLFW_KEY_R) == GLFW_PRESS) reset_view();

        // --- the panel
        ImGui::SetNextWindowPos(ImVec2(float(width), 0));
        ImGui::SetNextWindowSize(ImVec2(float(kPanelWidth), float(window_h)));
        ImGui::Begin("kdskip view", nullptr,
                     ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse |
                         ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoSavedSettings);
        ImGui::Text("%s", o.input.volume.c_str());
        const std::string kind = label_list          ? ", labels"
                                 : channel_count > 1 ? ", " + std::to_string(channel_count) + " channels"
                                                     : format_values(editors.front());
        ImGui::TextDisabled("%lld x %lld x %lld %s%s", (long long)volume.dims()[0], (long long)volume.dims()[1],
                            (long long)volume.dims()[2], std::string(scalar_name(volume.type())).c_str(), kind.c_str());
        ImGui::Separator();
        if (label_list) {
            ImGui::Text("labels (nearest-voxel sampling; a toggle rebuilds)");
            if (label_list->draw()) {
                tf_dirty[0] = true;
                last_input = Clock::now();
            }
        } else {
            // One editor per channel, a tab each in the channel's colour.
            const bool tabs = channel_count > 1 && ImGui::BeginTabBar("channels");
            for (int c = 0; c < channel_count; ++c) {
                TfEditor& editor = editors[std::size_t(c)];
                if (tabs) {
                    const auto rgb = channel_color(c);
                    ImGui::PushStyleColor(ImGuiCol_Tab, imgui_color(rgb, 0.35));
                    ImGui::PushStyleColor(ImGuiCol_TabHovered, imgui_color(rgb, 0.6));
                    ImGui::PushStyleColor(ImGuiCol_TabActive, imgui_color(rgb, 0.6));
                    const ImGuiTabItemFlags flags = select_tab == c ? ImGuiTabItemFlags_SetSelected : 0;
                    const bool open = ImGui::BeginTabItem(("channel " + std::to_string(c)).c_str(), nullptr, flags);
                    ImGui::PopStyleColor(3);
                    if (!open) continue;
                    shown_channel = std::size_t(c);
                }
                if (tabs) ImGui::TextDisabled("%s", format_values(editor).c_str() + 2);
                ImGui::Text("transfer function (opacity over log histogram)");
                if (editor.draw()) {
                    tf_dirty[std::size_t(c)] = true;
                    last_input = Clock::now();
                }
                if (editor.dragging()) last_input = Clock::now();
                if (tabs) ImGui::EndTabItem();
            }
            if (tabs) ImGui::EndTabBar();
            select_tab.reset();
        }
        ImGui::Separator();
        ImGui::Text("rebuild %.3f ms   frame %.1f ms (coarse %.1f ms)", last_rebuild_ms, last_full_ms, last_coarse_ms);
        ImGui::Text("leaves %lld   nodes %lld   skipped %.1f %%", (long long)shown.tree.leaves,
                    (long long)shown.tree.nodes, 100.0 * shown.tree.skipped);
        int skip_index = int(skip);
        const char* skip_names[] = {"none", "kdtree", "grid", "hybrid"};
        ImGui::SetNextItemWidth(120);
        if (ImGui::Combo("skip", &skip_index, skip_names, 4)) {
            skip = Skip(skip_index);
            view_dirty = true;
        }
        ImGui::SameLine();
        if (ImGui::Checkbox("leaf boxes", &boxes)) view_dirty = true;
        ImGui::Separator();
        std::string cam = "--camera " + cli::camera_text(camera);
        ImGui::TextUnformatted(cam.c_str());
        if (ImGui::Button("copy camera")) ImGui::SetClipboardText(cam.c_str());
        ImGui::SameLine();
        if (ImGui::Button("reset view")) reset_view();
        if (pan[0] != 0 || pan[1] != 0) ImGui::TextDisabled("pan %.0f,%.0f px (of the image; render centres it)", pan[0], pan[1]);
        ImGui::TextDisabled("left: orbit, right/shift: pan, wheel: zoom, R: reset");
        ImGui::TextDisabled("%s", device_text.c_str());
        if (!message.empty()) ImGui::TextColored(ImVec4(1, 0.45f, 0.4f, 1), "%s", message.c_str());
        ImGui::End();

        // --- a job when something changed; the full frame once input settles
        const bool interacting = scripted ? script_motion : (ms_since(last_input) < kSettleMs || any_dragging());
        const bool last_in = last_result_id + 1 == next_id;  // the newest job's result has come
        const bool last_failed = last_in && !last_error.empty();
        const bool need_full = !interacting && last_job_coarse && ((have_image && shown.coarse) || last_failed);
        const bool want_full_now = !screenshot_now.empty() || (first_full_shot && frame >= 1);
        bool submitted = false;
        if (any_tf_dirty() || view_dirty || need_full || (want_full_now && last_job_coarse)) {
            Job job;
            job.id = next_id++;
            for (int c = 0; c < channel_count; ++c)
                if (tf_dirty[std::size_t(c)]) job.tfs.emplace(c, channel_tf(c));
            job.skip = skip;
            job.camera = camera;
            job.boxes = boxes;
            job.coarse = interacting && screenshot_now.empty();
            job.options = full;
            if (job.coarse) {
                job.options.width = std::max(1, width / kCoarse);
                job.options.height = std::max(1, height / kCoarse);
            }
            last_job_coarse = job.coarse;
            service.submit(std::move(job));
            std::fill(tf_dirty.begin(), tf_dirty.end(), 0);
            view_dirty = false;
            submitted = true;
        }
        double wait_ms = 0;
        std::optional<Result> result;
        if ((wait_for_images || !screenshot_now.empty()) && (submitted || !service.idle())) {
            const auto w0 = Clock::now();
            result = service.wait();
            wait_ms = ms_since(w0);
        } else {
            result = service.poll();
        }
        const bool new_result = result.has_value();
        if (result) {
            last_result_id = std::max(last_result_id, result->id);
            if (result->id + 1 == next_id) last_error = result->error;
            if (!result->error.empty()) {
                message = "frame failed: " + result->error;
            } else {
                shown = std::move(*result);
                have_image = true;
                if (shown.rebuilt) last_rebuild_ms = shown.rebuild_ms;
                (shown.coarse ? last_coarse_ms : last_full_ms) = shown.stats.ms;
                glBindTexture(GL_TEXTURE_2D, texture);
                const GLint filter = shown.coarse ? GL_LINEAR : GL_NEAREST;
                glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, filter);
                glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, filter);
                glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
                glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
                glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
                glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, shown.image.width, shown.image.height, 0, GL_RGBA,
                             GL_UNSIGNED_BYTE, shown.image.rgba.data());
            }
        }
        if (have_image) {
            ImDrawList* bg = ImGui::GetBackgroundDrawList();
            bg->PushClipRect(ImVec2(0, 0), ImVec2(float(width), float(height)));
            bg->AddImage(reinterpret_cast<ImTextureID>(std::intptr_t(texture)), ImVec2(pan[0], pan[1]),
                         ImVec2(pan[0] + float(width), pan[1] + float(height)));
            bg->PopClipRect();
        }

        ImGui::Render();
        int fb_w = 0, fb_h = 0;
        glfwGetFramebufferSize(win.window, &fb_w, &fb_h);
        glViewport(0, 0, fb_w, fb_h);
        glClearColor(0, 0, 0, 1);
        glClear(GL_COLOR_BUFFER_BIT);
        ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());

        // The newest job is a full frame and its result is in: on screen, or
        // failed (its message is).
        const bool settled = last_result_id + 1 == next_id && !last_job_coarse && !any_tf_dirty() && !view_dirty;
        std::string end_shot;  // --screenshot
        if (first_full_shot && settled && frame >= 1) {
            if (!last_error.empty()) throw Error("--screenshot: the frame failed: " + last_error);
            end_shot = o.screenshot, done = true;
        }
        // The script is over once its last action has run and a full frame
        // of the final state is on screen (or failed, with its message):
        // --screenshot saves that one.
        if (scripted && action >= script.size() && settled && service.idle()) {
            end_shot = o.screenshot;
            done = true;
        }
        if (!screenshot_now.empty() || !end_shot.empty()) {
            const auto pixels = read_window(fb_w, fb_h);
            if (!screenshot_now.empty()) {
                try {  // (checked when the action played; a message as for save_tf if it still fails)
                    png::write_png(screenshot_now, fb_w, fb_h, pixels.data(), o.force);
                } catch (const std::exception& e) {
                    message = e.what();
                    screenshot_now.clear();
                }
            }
            // --screenshot was checked before the window opened: an error now ends the session.
            if (!end_shot.empty()) png::write_png(end_shot, fb_w, fb_h, pixels.data(), o.force);
        }
        const std::string& shot = !screenshot_now.empty() ? screenshot_now : end_shot;
        glfwSwapBuffers(win.window);

        if (log) {
            nlohmann::json e;
            e["frame"] = frame;
            e["action"] = action_name.empty() ? nlohmann::json(nullptr) : nlohmann::json(action_name);
            // Channel 0's TF (a label volume's: its table's), and each channel's hash.
            const TransferFunction& tf = channel_tf(0);
            auto points = nlohmann::json::array();
            for (const auto& p : tf.opacity_points()) points.push_back({p.x, p.alpha});
            e["tf_points"] = std::move(points);
            e["tf_hash"] = json_hash(tf);
            if (channel_count > 1) {
                auto hashes = nlohmann::json::array();
                for (const TfEditor& editor : editors) hashes.push_back(json_hash(editor.transfer_function()));
                e["channel_tf_hashes"] = std::move(hashes);
            }
            if (label_list) e["labels_visible"] = label_list->visible_ids();
            e["new_image"] = new_result;
            e["rebuilt"] = new_result && shown.rebuilt;
            e["rebuilt_channels"] = new_result ? shown.rebuilt_channels : std::vector<int>{};
            e["rebuild_ms"] = new_result && shown.rebuilt ? shown.rebuild_ms : 0.0;
            e["render_ms"] = new_result ? shown.stats.ms : 0.0;
            e["wait_ms"] = wait_ms;
            e["frame_ms"] = ms_since(frame_start);
            e["coarse"] = shown.coarse;
            e["image"] = {shown.image.width, shown.image.height};
            e["leaves"] = shown.tree.leaves;
            e["nodes"] = shown.tree.nodes;
            e["nodes_crc32"] = shown.tree.crc32;
            e["skipped"] = shown.tree.skipped;
            e["skip"] = skip_name(shown.skip);
            e["renderer"] = use_gl ? win.gl_renderer : std::string("cpu");
            e["camera"] = cli::camera_text(camera);
            e["boxes"] = boxes;
            if (!shot.empty()) e["screenshot"] = shot;
            const std::string& m = !message.empty() || editors.empty() ? message : editors[shown_channel].message();
            if (!m.empty()) e["message"] = m;
            log->write(e.dump() + "\n");
        }
        ++frame;
    }
    glDeleteTextures(1, &texture);
    if (log) log->commit();
    return 0;
}

}  // namespace kdskip::view
