// SPDX-License-Identifier: Apache-2.0
#pragma once
// The kdskip subcommands. Each returns the process exit status; problems with
// the user's input are thrown as kdskip::Error and printed by main().
#include <optional>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "kdskip/render.hpp"

namespace CLI {
class App;
}

namespace kdskip::cli {

// The options' initial values are the library's defaults (kDefaultMode,
// kDefaultBuilder, TreeParams, kRenderTreeParams, kDefaultSkip, Camera,
// kdskip::RenderOptions), which --help shows (apps/kdskip.cpp captures them).

// Options every command that reads a volume and a TF shares.
struct InputOptions {
    std::string volume;
    std::string dims;       // --dims X,Y,Z for raw files without a telling name
    std::string type;       // --type T
    std::string tf;         // --tf FILE (ParaView preset JSON)
    std::optional<std::string> tf_name;
    std::string alpha_range;  // --alpha-range LO:HI
    std::string max_memory;   // --max-memory SIZE ("4G"); empty: the memory available

    Volume load() const;
    TransferFunction transfer_function() const;
};

struct BuildOptions {
    InputOptions input;
    std::string mode = std::string(mode_name(kDefaultMode));
    std::string builder = std::string(kDefaultBuilder);
    std::optional<int> threads;  // all cores unless given
    TreeParams tree;             // --dl, --leaf-div, --gain-div
    int repeat = 1;
    bool json = false;
    bool read_pass = false;  // fast builder: also time a plain read of the voxels it classified
    std::string alternate;   // --alternate LO:HI: every other rebuild under this alpha range
    std::string save;        // --save FILE: write the tree file (docs/tree-format.md)
    bool force = false;      // --force: let --save replace an existing file
};

// `kdskip info FILE`: a volume's dims, type, range and histogram, or, for a
// tree file (known by its magic), its header and counts.
struct InfoOptions {
    InputOptions input;
    bool json = false;  // tree files only
};

int run_build(const BuildOptions& options);
int run_info(const InfoOptions& options);
int run_demo(std::optional<int> threads);

// `kdskip bench` (apps/bench_command.cpp): every builder on every (volume,
// TF) pair, or reports from the JSON of earlier runs (`merge`).
struct BenchOptions {
    std::vector<std::string> volumes;
    std::vector<std::string> tfs;  // in command-line order: "file:PATH" or "range:LO:HI"
    std::vector<std::string> merge;  // earlier `bench --json` outputs instead of volumes
    std::string builders;            // comma-separated; empty: all
    std::string mode = std::string(mode_name(kDefaultMode));
    std::optional<int> threads;
    int repeat = 5;
    bool scaling = false, json = false, force = false;
    std::string out;
    std::string max_memory;  // --max-memory SIZE, for every volume
};
int run_bench(const BenchOptions& options);

// `kdskip resample IN OUT --dims X,Y,Z`: synthetic large volumes for benchmarks.
struct ResampleOptions {
    std::string in, out, dims;
    std::optional<int> threads;
    std::string max_memory;  // --max-memory SIZE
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
    std::optional<double> fov;
    double step = kdskip::RenderOptions{}.step;
    std::optional<int> threads;
    int repeat = 1;
    TreeParams tree = kRenderTreeParams;  // --dl, --leaf-div, --gain-div of the kdtree

    // "512x512": kdskip::RenderOptions' width and height as --size takes them.
    static std::string default_size();
    // "30,20": Camera's azimuth and elevation as --camera takes them.
    static std::string default_camera();
    bool ortho = false, shading = false, draw_boxes = false, transparent = false, force = false, json = false;
};
// Declares render's options (all but the input ones) on its subcommand.
void add_render_options(CLI::App* cmd, RenderOptions& options);
int run_render(const RenderOptions& options);

// --max-memory: LoadOptions::max_memory (unset when `text` is empty).
std::optional<std::uint64_t> resolve_max_memory(const std::string& text);
// The help text of --max-memory, shared by every command that reads volumes.
inline constexpr const char* kMaxMemoryHelp =
    "largest volume to load, e.g. 4G, 512M (default: the memory available now)";

// All cores unless the user asked for a number (which must be >= 1).
int resolve_threads(std::optional<int> requested);
Mode resolve_mode(const std::string& name);
// "ser, ser-split, par, fast": the builders, for help texts and messages.
std::string builder_list();

}  // namespace kdskip::cli
