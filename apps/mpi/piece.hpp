// SPDX-License-Identifier: Apache-2.0
#pragma once
// What kdskip-mpi's build and render share: the checks every rank makes
// before reading (threads, the TF, --alternate), a rank's brick of the
// volume (read in parts, or scattered by rank 0), the TF placed on the whole
// volume's values, and what their --json ends with.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bricks.hpp"
#include "commands.hpp"
#include "kdskip/io.hpp"

namespace kdskip::mpi {

// The options build and render share, checked on every rank (inside agree()).
struct Setup {
    int threads = 1;       // --threads, or the cores of this node shared by its ranks
    cli::TfInput tf;       // --tf / --alpha-range and --tf-range, not yet placed
    cli::Rebuilds rebuilds;  // --repeat and --alternate
};
// `ranks_here`: ranks_on_node(), found outside agree() (it is collective).
Setup check_setup(const cli::InputOptions& in, std::optional<int> threads, int ranks_here, int repeat,
                  const std::string& alternate);

// What a rank holds of the volume: the whole volume's dims, type and spacing,
// and the voxels [lo, hi) of its brick (ghosts included).
struct Piece {
    Dims dims{0, 0, 0};
    ScalarType type = ScalarType::UInt8;
    std::array<double, 3> spacing{1, 1, 1};
    Dims lo{0, 0, 0}, hi{0, 0, 0};
    Volume voxels;
    bool scattered = false;  // read by rank 0 and sent (compressed or other formats)
    double read_ms = 0;
};

// The whole volume's dims, type and spacing, agreed by every rank: read from
// the header where the voxels can be read in parts; otherwise rank 0 loads
// the whole volume (kept in `whole` until read_piece()).
struct Source {
    std::optional<VoxelFile> file;
    Volume whole;  // rank 0, when !file
};
Source open_source(const cli::InputOptions& in, Piece& piece);

// Reads voxels [lo, hi) of every rank: each its own (positioned reads), or
// rank 0 sends each rank its box of the whole volume.
void read_piece(Source& s, Piece& piece, const std::vector<std::array<Dims, 2>>& boxes);

// The volume's value range, NaN ignored ({inf, -inf} when every voxel is NaN).
std::array<double, 2> local_range(const Volume& v);
// The TF placed on the whole volume's values `all` (global_range of the
// ranks' local_range; lo > hi: every voxel NaN); rank 0 alone warns.
TransferFunction global_tf(const cli::TfInput& tf, std::array<double, 2> all);

// CPU time of the process (all its threads), in ms: the work a step took,
// whatever share of the cores the rank got (oversubscribed, the wall clock
// also counts the time other ranks ran). MPI's waits poll, so a step that
// waits for messages counts that polling too.
double cpu_ms();

// Every rank's read time (Piece::read_ms) and peak memory, on rank 0
// (collective: every rank calls it).
struct RankCosts {
    std::vector<double> read_ms;
    std::vector<std::int64_t> max_rss_bytes;
};
RankCosts gather_costs(const Piece& piece);

// What build's and render's --json begin with: the volume's dims and type,
// the ranks, threads and --repeat.
nlohmann::json json_head(const Piece& piece, int threads, int repeat);
// What build's and render's --json end with, printed: the bricks, whether
// rank 0 scattered the voxels, the ranks' costs, --alternate (empty: none).
void print_json(nlohmann::json& out, const Bricks& bricks, const std::vector<std::array<Dims, 2>>& boxes,
                const Piece& piece, const RankCosts& costs, const std::string& alternate);

// The two commands (build.cpp, render.cpp).
int run_build(const cli::BuildOptions& o);
int run_render(const cli::RenderOptions& o);

}  // namespace kdskip::mpi
