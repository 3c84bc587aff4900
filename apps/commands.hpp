// SPDX-License-Identifier: Apache-2.0
#pragma once
// The kdskip subcommands. Each returns the process exit status; problems with
// the user's input are thrown as kdskip::Error and printed by main().
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "kdskip/render.hpp"
#include "input.hpp"  // the volume, TF, --tf-range, --threads and --alternate options

namespace CLI {
class App;
class Option;
}

namespace kdskip::cli {

// The options' initial values are the library's defaults (kDefaultMode,
// kDefaultBuilder, TreeParams, kRenderTreeParams, kDefaultSkip, Camera,
// kdskip::RenderOptions), which --help shows (apps/kdskip.cpp captures them).

// `message` as one line: control characters (a newline, a tab, an escape
// sequence in a path, preset name or option value) written as C escapes
// (\n, \t, \x1b). Every error and warning line goes through it.
std::string one_line(std::string_view message);

// Makes every option of `app` and its subcommands that takes a value refuse
// an empty one ("--save ''" would otherwise read as no --save at all).
// Called once the options are all added.
void refuse_empty_values(CLI::App& app);
// "kdskip: warning: MESSAGE" on stderr (one line: one_line()).
void warn(const std::string& message);
// Fails before any work when `path` cannot take a PNG: a missing or
// unwritable folder, a directory, another extension, or (without force) an
// existing file. `option` names it in the message.
void check_png_out(const std::string& path, bool force, const std::string& option = "--out");

struct BuildOptions {
    InputOptions input;
    std::string mode = std::string(mode_name(kDefaultMode));
    bool mode_given = false;  // --mode on the command line (with --labels the mode is label unless given)
    std::string builder = std::string(kDefaultBuilder);
    std::optional<int> threads;  // all cores unless given
    TreeParams tree;             // --dl, --leaf-div, --gain-div
    int repeat = 1;
    bool json = false;
    bool read_pass = false;  // fast builder: also time a plain read of the voxels it classified
    std::string alternate;   // --alternate LO:HI: every other rebuild under this alpha range (Rebuilds)
    std::optional<std::int64_t> toggle;  // --toggle ID (--labels): every other rebuild with label ID's visibility flipped
    std::string save;        // --save FILE: write the tree file (docs/tree-format.md)
    bool force = false;      // --force: let --save replace an existing file
};

// `kdskip info FILE`: a volume's dims, type, range and histogram, or, for a
// tree file (known by its magic), its header and counts.
struct InfoOptions {
    InputOptions input;
    bool json = false;  // tree files, --labels
    bool devices = false;  // what EGL offers (apps/gl_command.cpp)
    std::optional<std::string> labels;  // --labels [TABLE]: the labels present ("" without a table)
};
// `kdskip info --devices`: EGL's devices and displays (apps/gl_command.cpp).
int run_devices(bool json);

// Declares build's options (all but the input ones) on its subcommand.
void add_build_options(CLI::App* cmd, BuildOptions& options);
int run_build(const BuildOptions& options);           // apps/build_command.cpp
int run_info(const InfoOptions& options);             // apps/info_command.cpp
int run_demo(std::optional<int> threads);             // apps/demo_command.cpp

// `kdskip bench` (apps/bench_command.cpp): every builder on every (volume,
// TF) pair, or reports from the JSON of earlier runs (`merge`).
struct BenchOptions {
    std::vector<std::string> volumes;
    VolumeSource source;  // --dims, --type for raw volumes without telling names
    std::string tf_range = TfRange{kDefaultTfRange}.str();
    std::vector<std::string> tfs;  // in command-line order: "file:PATH" or "range:LO:HI"
    std::vector<std::string> merge;  // earlier `bench --json` outputs instead of volumes
    std::string builders;            // comma-separated; empty: all
    std::string mode = std::string(mode_name(kDefaultMode));
    std::optional<int> threads;
    int repeat = 5;
    bool scaling = false, json = false, force = false;
    std::string out;
};
int run_bench(const BenchOptions& options);

// `kdskip resample IN OUT --dims X,Y,Z`: synthetic large volumes for benchmarks;
// OUT is .nrrd or name_XxYxZ_type.raw (.raw.gz), so that it reads back.
struct ResampleOptions {
    std::string in, out, dims;
    VolumeSource source{.prefix = "--in-"};  // --in-dims, --in-type, --in-array of IN
    std::optional<int> threads;
};
int run_resample(const ResampleOptions& options);

// `kdskip chart SPEC.json --out PNG`: a stacked-bar chart from a JSON
// description, for scripts that make their own reports (bench/fast_targets.sh).
struct ChartOptions {
    std::string spec, out;
    bool force = false;
};
int run_chart(const ChartOptions& options);

// `kdskip render` (apps/render_command.cpp): a ray-cast PNG of a volume.
struct RenderOptions {
    InputOptions input;
    std::string out, size = default_size(), camera, skip = std::string(skip_name(kDefaultSkip));
    std::string builder = std::string(kDefaultBuilder);
    std::string device = "cpu";  // cpu, or gl (the OpenGL compute-shader ray caster)
    std::optional<double> fov;
    double step = kdskip::RenderOptions{}.step;
    std::optional<int> threads;
    int repeat = 1;
    TreeParams tree = kRenderTreeParams;  // --dl, --leaf-div, --gain-div of the kdtree
    std::string alternate;  // kdskip-mpi render --alternate LO:HI (with --repeat)

    // "512x512": kdskip::RenderOptions' width and height as --size takes them.
    static std::string default_size();
    // "30,20": Camera's azimuth and elevation as --camera takes them.
    static std::string default_camera();
    bool ortho = false, shading = false, draw_boxes = false, transparent = false, force = false, json = false;
};
// What render needs before any data, from the options, checked (sizes,
// camera, step, --skip, --repeat, the tree parameters): cheap failures first.
struct RenderSetup {
    Camera camera;
    kdskip::RenderOptions options;
    Skip skip = kDefaultSkip;
};
RenderSetup render_setup(const RenderOptions& options);
// Declares render's options (all but the input ones) on its subcommand.
void add_render_options(CLI::App* cmd, RenderOptions& options);
int run_render(const RenderOptions& options);

// `kdskip bench edit` (apps/bench_edit_command.cpp): a viewer's TF edit
// timed, its skip structures' update and the next frame: a label toggled
// (--labels) beside --skip none, or a channel's TF dragged (several
// --channel) beside each channel alone.
struct BenchEditOptions {
    InputOptions input;
    RenderOptions render;  // --size, --camera, --skip, --threads, --repeat (the edits)
    std::optional<std::int64_t> toggle;  // the label toggled; default: each in turn
    int drag_channel = 0;
    double drag_step = 4;  // values the dragged opacity point moves to either side
    bool json = false;
};
void add_bench_edit_options(CLI::App* cmd, BenchEditOptions& options);
int run_bench_edit(const BenchEditOptions& options);

// `WxH` ("512x512"); kdskip::Error naming `option` otherwise.
std::array<int, 2> parse_size(const std::string& text, const std::string& option);
// `--camera AZ,EL[,DIST]` onto `base` (its fov and projection kept); empty
// text: `base`. kdskip::Error naming --camera otherwise.
Camera parse_camera(const std::string& text, Camera base = {});
// The camera as --camera takes it, always with DIST ("30,20,3.97"), so that
// `kdskip render` reproduces a view (the distance framing the volume when
// the camera has none).
std::string camera_text(const Camera& camera);

// `kdskip view` (apps/view_command.cpp; the window itself in apps/view/,
// built only where GLFW 3.3 and Dear ImGui are found).
struct ViewOptions {
    InputOptions input;
    std::string device = "cpu";  // cpu | gl
    std::string camera, size = "512x512", skip = std::string(skip_name(kDefaultSkip));
    std::optional<int> threads;
    std::string screenshot, script, log;  // --screenshot FILE.png, --script FILE.json, --log FILE.jsonl
    bool force = false;
};
void add_view_options(CLI::App* cmd, ViewOptions& options);
int run_view(const ViewOptions& options);

// Fails before any work when an output file could not be written: a path
// that is never replaced (a device, directory, FIFO, socket or symbolic link;
// src/util/atomic_file.hpp), a missing folder, or without --force any file
// that exists ("OPTION PATH already exists; pass --force to overwrite it").
void check_output(const std::string& path, bool force, const std::string& option);

Mode resolve_mode(const std::string& name);
// "ser, ser-split, par, fast": the builders, for help texts and messages.
std::string builder_list();
// The choices of --mode and --skip, from the library's enums.
std::vector<std::string> mode_names();
std::vector<std::string> skip_names();
// Restricts `option` to `names`, which --help then lists ("{a,b,c}"); any
// other value is `unknown WHAT "x" (a, b or c)`.
CLI::Option* one_of(CLI::Option* option, const std::string& what, const std::vector<std::string>& names);

}  // namespace kdskip::cli
