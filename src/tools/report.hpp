// SPDX-License-Identifier: Apache-2.0
#pragma once
// The small shared layer for the CLI, tests, benchmarks and Python bindings:
// the JSON of every result type (one serialiser each, field names in
// report::field), medians, option parsing helpers with the project's error
// messages.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/front.hpp"

namespace kdskip {
struct RenderStats;
}

namespace kdskip::report {

// The names of the fields of every JSON output (build/bench/render --json,
// bench.json, results.csv) and of the Python dicts: defined here only.
namespace field {
// a volume
inline constexpr const char* volume = "volume";            // bench: name of the data set
inline constexpr const char* path = "path";                // bench: the file
inline constexpr const char* volume_dims = "volume_dims";  // [x, y, z] voxels
inline constexpr const char* type = "type";                // scalar type
// how a tree was built
inline constexpr const char* mode = "mode";
inline constexpr const char* builder = "builder";
inline constexpr const char* threads = "threads";
inline constexpr const char* repeat = "repeat";
inline constexpr const char* simd_target = "simd_target";  // the SIMD target dispatch chose
inline constexpr const char* tf = "tf";
// a tree
inline constexpr const char* grid_dims = "grid_dims";
inline constexpr const char* occupied = "occupied";
inline constexpr const char* root = "root";
inline constexpr const char* nodes = "nodes";    // the node list
inline constexpr const char* leaves = "leaves";  // the leaf boxes
inline constexpr const char* node_count = "node_count";
inline constexpr const char* leaf_count = "leaf_count";
inline constexpr const char* empty_removed = "empty_removed";  // share of the grid, 0..1
// a node
inline constexpr const char* box = "box";
inline constexpr const char* axis = "axis";
inline constexpr const char* split = "split";
inline constexpr const char* children = "children";
// a tree file (info --json)
inline constexpr const char* file = "file";
inline constexpr const char* format_version = "format_version";
inline constexpr const char* bytes = "bytes";
inline constexpr const char* params = "params";  // {dl, leaf_div, gain_div}
inline constexpr const char* dl = "dl";
inline constexpr const char* leaf_div = "leaf_div";
inline constexpr const char* gain_div = "gain_div";
inline constexpr const char* tf_hash = "tf_hash";
inline constexpr const char* depth = "depth";
inline constexpr const char* leaf_volume = "leaf_volume";
// phase times and memory
inline constexpr const char* timings_ms = "timings_ms";
inline constexpr const char* phases[] = {"prepare", "classify", "index", "split", "total"};
inline constexpr const char* aux_bytes = "aux_bytes";
// the fast builder's read floor (build --read-pass)
inline constexpr const char* read_pass_ms = "read_pass_ms";
inline constexpr const char* cells_classified = "cells_classified";
// the machine
inline constexpr const char* machine = "machine";
inline constexpr const char* cpu = "cpu";
inline constexpr const char* cores = "cores";
inline constexpr const char* memory_bytes = "memory_bytes";
inline constexpr const char* compiler = "compiler";
inline constexpr const char* os = "os";
inline constexpr const char* date = "date";
inline constexpr const char* version = "version";  // of kdskip
// a bench run
inline constexpr const char* results = "results";
inline constexpr const char* builders_agree = "builders_agree";
inline constexpr const char* complete = "complete";  // false: a run still going, or stopped by a signal
// a rendered frame, and the renderer
inline constexpr const char* frame_ms = "frame_ms";    // the median frame
inline constexpr const char* frames_ms = "frames_ms";  // every timed frame
inline constexpr const char* rays = "rays";
inline constexpr const char* samples = "samples";                // interpolated and classified
inline constexpr const char* steps = "steps";                    // lattice positions visited
inline constexpr const char* samples_occupied = "samples_occupied";  // the lossless lower bound (-1: not counted)
inline constexpr const char* samples_per_occupied = "samples_per_occupied";
inline constexpr const char* msamples_per_s = "msamples_per_s";
inline constexpr const char* skip = "skip";
inline constexpr const char* sampling = "sampling";  // trilinear, or nearest (label volumes)
inline constexpr const char* channels = "channels";  // of a multi-channel volume (1 otherwise)
inline constexpr const char* boxes = "boxes";  // leaves (kdtree) or visible macrocells (grid)
inline constexpr const char* build_ms = "build_ms";
inline constexpr const char* prepare_ms = "prepare_ms";
inline constexpr const char* width = "width";
inline constexpr const char* height = "height";
inline constexpr const char* out = "out";  // the file written
// the GL renderer (--device gl)
inline constexpr const char* device = "device";            // "cpu" or "gl"
inline constexpr const char* gl_renderer = "gl_renderer";  // GL_RENDERER
inline constexpr const char* gl_platform = "gl_platform";  // the EGL display kind
inline constexpr const char* volume_upload_ms = "volume_upload_ms";  // GPU time (GL_TIME_ELAPSED)
inline constexpr const char* tf_upload_ms = "tf_upload_ms";          // GPU time of TF, tree, bits
inline constexpr const char* gpu_frame_ms = "gpu_frame_ms";    // the median frame's dispatch, GPU time
inline constexpr const char* gpu_frames_ms = "gpu_frames_ms";  // every timed frame's
inline constexpr const char* dispatch_ms = "dispatch_ms";  // the median frame's dispatch to glFinish, wall clock
// build --alternate
inline constexpr const char* alternate = "alternate";
// kdskip-mpi (apps/mpi/)
inline constexpr const char* ranks = "ranks";  // processes (kdskip-mpi)
inline constexpr const char* rank = "rank";
inline constexpr const char* bricks = "bricks";  // per rank: its cells (box) and the voxels it read
inline constexpr const char* voxels_lo = "voxels_lo";
inline constexpr const char* voxels_hi = "voxels_hi";
inline constexpr const char* scattered = "scattered";  // the volume was read by rank 0 and sent (compressed or whole-file formats)
inline constexpr const char* compositing = "compositing";  // "binary-swap", "direct-send" or "none"
inline constexpr const char* visibility_order = "visibility_order";  // ranks front to back
inline constexpr const char* render_ms = "render_ms";  // the slowest rank's (median frame)
inline constexpr const char* composite_ms = "composite_ms";  // the slowest rank's (median frame)
inline constexpr const char* gather_ms = "gather_ms";
inline constexpr const char* rank_render_ms = "rank_render_ms";  // per rank, median frame
inline constexpr const char* rank_composite_ms = "rank_composite_ms";  // per rank, median frame: exscan + swap + gather
inline constexpr const char* rank_exscan_ms = "rank_exscan_ms";
inline constexpr const char* rank_rerender_ms = "rank_rerender_ms";  // samples rendered again from the front opacity
inline constexpr const char* rank_wait_ms = "rank_wait_ms";  // waiting for the slowest rank (not compositing)
inline constexpr const char* rank_render_cpu_ms = "rank_render_cpu_ms";  // CPU time (all threads) of both passes
inline constexpr const char* rank_composite_cpu_ms = "rank_composite_cpu_ms";  // CPU time, MPI's polling included
inline constexpr const char* rank_swap_ms = "rank_swap_ms";  // binary swap or direct send
inline constexpr const char* rank_gather_ms = "rank_gather_ms";
inline constexpr const char* rank_rerendered_pixels = "rank_rerendered_pixels";
inline constexpr const char* rank_build_ms = "rank_build_ms";
inline constexpr const char* rank_read_ms = "rank_read_ms";
inline constexpr const char* rank_prepare_ms = "rank_prepare_ms";
inline constexpr const char* rank_total_ms = "rank_total_ms";  // per rank, the median rebuild
inline constexpr const char* rank_samples = "rank_samples";
inline constexpr const char* rank_max_rss_bytes = "rank_max_rss_bytes";  // per rank, its peak resident memory
}  // namespace field

// The text of a JSON output. Strings that are not valid UTF-8 (a file name
// in another encoding) have their bad bytes replaced by U+FFFD instead of
// failing the dump; `indent` as nlohmann::json::dump's.
std::string dump(const nlohmann::json& j, int indent = -1);

nlohmann::json box_json(const Box& b);
// The whole tree: grid_dims, occupied, root, nodes, leaves (the CLI
// contract of `build --json`), and its summary.
void add_tree(nlohmann::json& out, const Tree& tree);

// What reports need of a tree: counts and the empty space removed.
struct TreeSummary {
    std::int64_t node_count = 0, leaf_count = 0, occupied = 0;
    double empty_removed = 0;
    static TreeSummary of(const Tree& tree);
};
void add_tree_summary(nlohmann::json& out, const TreeSummary& s);
// Throws nlohmann::json::exception if a field is missing or of the wrong type.
TreeSummary tree_summary_from(const nlohmann::json& in);

nlohmann::json timings_json(const PhaseTimes& t);
PhaseTimes timings_from(const nlohmann::json& in);  // throws nlohmann::json::exception

// The builder's auxiliary memory, as `aux_bytes`.
void add_memory(nlohmann::json& out, std::size_t aux_bytes);

// The machine a run was made on: cpu, cores, memory_bytes, compiler, os,
// date (UTC) and kdskip's version.
nlohmann::json machine_json();

// A frame: frame_ms, rays, samples, steps, samples_occupied, their ratio
// (null unless counted) and M samples/s.
nlohmann::json render_stats_json(const RenderStats& stats);
// What a renderer ran as: device, skip, threads, builder, build_ms,
// prepare_ms, boxes; on gl also gl_renderer, gl_platform and the GPU
// upload times. The CLI's, kdskip-mpi's and Python's render reports.
nlohmann::json renderer_json(const VolumeRenderer& renderer);

double median(std::vector<double> v);
// Median of each phase over repeated builds.
PhaseTimes median_times(const std::vector<PhaseTimes>& runs);

// "LO:HI" -> {lo, hi}; throws kdskip::Error with a clear message.
std::array<double, 2> parse_alpha_range(const std::string& text, const std::string& option = "--alpha-range");
// "X,Y,Z" or "XxYxZ" -> dims; throws kdskip::Error naming `option`.
Dims parse_dims(const std::string& text, const std::string& option = "--dims");
// "X,Y,Z" -> a voxel spacing, each in [kMinSpacing, kMaxSpacing]; throws
// kdskip::Error naming `option`.
std::array<double, 3> parse_spacing(const std::string& text, const std::string& option = "--spacing");

// Share of the grid's cells outside every leaf, in [0, 1].
double empty_space_removed(const Tree& tree);

}  // namespace kdskip::report
