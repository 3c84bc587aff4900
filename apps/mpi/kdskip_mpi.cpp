// SPDX-License-Identifier: Apache-2.0
// kdskip-mpi: `kdskip build` and `kdskip render` over MPI, data-parallel
// (docs/distributed.md). Every process (rank) reads its own brick of the
// volume, builds its tree and renders its brick's samples of the whole
// volume's rays; rank 0 gathers the trees and composites the partial images
// sort-last in visibility order (binary swap for P a power of two, direct
// send otherwise), then prints and writes what `kdskip` would.
//
//   mpirun -n 4 kdskip-mpi render VOLUME --tf TF.json --out image.png
//   mpirun -n 4 kdskip-mpi build VOLUME --alpha-range 40:255 --json
#include <mpi.h>
#include <sys/resource.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "bricks.hpp"
#include "composite.hpp"
#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "kdskip/render.hpp"
#include "kdskip/version.hpp"
#include "tools/png.hpp"
#include "tools/report.hpp"
#include "util/timer.hpp"

namespace kdskip::mpi {
namespace {

int g_rank = 0, g_size = 1;

// Thrown when some rank failed: its message was printed by rank 0 already.
struct Failed {};

// Every rank runs `step`; then all agree whether one failed. If one did, the
// lowest such rank's message is printed once (by rank 0) and every rank
// throws Failed, so that all exit with status 2 together (no rank is left
// waiting in a collective for one that stopped).
void agree(const std::function<void()>& step) {
    std::string message;
    try {
        step();
    } catch (const std::exception& e) {
        message = e.what();
        if (message.empty()) message = "unknown error";
    }
    int mine = message.empty() ? g_size : g_rank, first = g_size;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (first == g_size) return;
    int failed = message.empty() ? 0 : 1, failures = 0;
    MPI_Allreduce(&failed, &failures, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    int length = int(message.size());
    MPI_Bcast(&length, 1, MPI_INT, first, MPI_COMM_WORLD);
    message.resize(std::size_t(length));
    MPI_Bcast(message.data(), length, MPI_CHAR, first, MPI_COMM_WORLD);
    if (g_rank == 0) {
        // (the rank only where some ranks failed and others did not)
        const std::string where = failures < g_size ? "rank " + std::to_string(first) + ": " : "";
        std::fprintf(stderr, "kdskip-mpi: error: %s\n", cli::one_line(where + message).c_str());
    }
    throw Failed{};
}

// Threads per rank: all cores shared by the ranks on this node.
int default_threads() {
    MPI_Comm node;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, g_rank, MPI_INFO_NULL, &node);
    int here = 1;
    MPI_Comm_size(node, &here);
    MPI_Comm_free(&node);
    const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
    return std::max(1, cores / std::max(1, here));
}

// Sends / receives n bytes in pieces MPI's int counts can hold.
void send_bytes(const std::byte* data, std::size_t n, int to) {
    constexpr std::size_t kPiece = std::size_t(1) << 30;
    for (std::size_t at = 0; at < n; at += kPiece)
        MPI_Send(data + at, int(std::min(kPiece, n - at)), MPI_BYTE, to, 7, MPI_COMM_WORLD);
}
void recv_bytes(std::byte* data, std::size_t n, int from) {
    constexpr std::size_t kPiece = std::size_t(1) << 30;
    for (std::size_t at = 0; at < n; at += kPiece)
        MPI_Recv(data + at, int(std::min(kPiece, n - at)), MPI_BYTE, from, 7, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
}

// The voxels lo <= v < hi of `volume` as a volume of their own.
Volume crop(const Volume& volume, const Dims& lo, const Dims& hi) {
    const Dims n{hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
    const std::size_t w = scalar_size(volume.type());
    std::vector<std::byte> out(std::size_t(n[0] * n[1] * n[2]) * w);
    const Dims& d = volume.dims();
    std::byte* o = out.data();
    for (std::int64_t z = lo[2]; z < hi[2]; ++z)
        for (std::int64_t y = lo[1]; y < hi[1]; ++y) {
            const std::byte* row = volume.data() + std::size_t((z * d[1] + y) * d[0] + lo[0]) * w;
            std::memcpy(o, row, std::size_t(n[0]) * w);
            o += std::size_t(n[0]) * w;
        }
    return Volume(n, volume.type(), std::move(out), volume.spacing());
}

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
// the whole volume (kept in `whole` until scatter()).
struct Source {
    std::optional<VoxelFile> file;
    Volume whole;  // rank 0, when !file
};

Source open_source(const cli::InputOptions& in, Piece& piece) {
    Source s;
    agree([&] {
        s.file = locate_voxels(in.volume, in.source.options());
        if (s.file) {
            piece.dims = s.file->dims;
            piece.type = s.file->type;
            piece.spacing = s.file->spacing;
        } else if (g_rank == 0) {
            s.whole = in.load();
            piece.dims = s.whole.dims();
            piece.type = s.whole.type();
            piece.spacing = s.whole.spacing();
        }
    });
    if (!s.file) {  // rank 0 says what it loaded
        std::int64_t d[4] = {piece.dims[0], piece.dims[1], piece.dims[2], std::int64_t(piece.type)};
        MPI_Bcast(d, 4, MPI_INT64_T, 0, MPI_COMM_WORLD);
        MPI_Bcast(piece.spacing.data(), 3, MPI_DOUBLE, 0, MPI_COMM_WORLD);
        piece.dims = {d[0], d[1], d[2]};
        piece.type = ScalarType(d[3]);
        piece.scattered = true;
    }
    return s;
}

// Reads voxels [lo, hi) of every rank: each its own (positioned reads), or
// rank 0 sends each rank its box of the whole volume.
void read_piece(Source& s, Piece& piece, const std::vector<std::array<Dims, 2>>& boxes) {
    Stopwatch clock;
    piece.lo = boxes[std::size_t(g_rank)][0];
    piece.hi = boxes[std::size_t(g_rank)][1];
    if (s.file) {
        agree([&] {
            if (const char* fail = std::getenv("KDSKIP_MPI_TEST_FAIL_READ"); fail && std::atoi(fail) == g_rank)
                throw Error(s.file->data_file.string() + ": cannot read the brick (KDSKIP_MPI_TEST_FAIL_READ)");
            piece.voxels = read_voxel_box(*s.file, piece.lo, piece.hi);
        });
    } else {
        const std::size_t w = scalar_size(piece.type);
        auto bytes_of = [&](const std::array<Dims, 2>& b) {
            return std::size_t((b[1][0] - b[0][0]) * (b[1][1] - b[0][1]) * (b[1][2] - b[0][2])) * w;
        };
        if (g_rank == 0) {
            for (int r = 1; r < g_size; ++r) {
                const Volume part = crop(s.whole, boxes[std::size_t(r)][0], boxes[std::size_t(r)][1]);
                send_bytes(part.data(), part.byte_size(), r);
            }
            piece.voxels = crop(s.whole, piece.lo, piece.hi);
            s.whole = Volume();
        } else {
            const Dims n{piece.hi[0] - piece.lo[0], piece.hi[1] - piece.lo[1], piece.hi[2] - piece.lo[2]};
            std::vector<std::byte> data(bytes_of(boxes[std::size_t(g_rank)]));
            recv_bytes(data.data(), data.size(), 0);
            piece.voxels = Volume(n, piece.type, std::move(data), piece.spacing);
        }
    }
    piece.voxels.set_spacing(piece.spacing);
    piece.read_ms = clock.ms();
}

// The TF of the options placed on the whole volume's values (the ranks'
// ranges reduced); rank 0 alone warns.
TransferFunction global_tf(const cli::InputOptions& in, std::array<double, 2> local) {
    double lo = local[0], hi = -local[1];
    MPI_Allreduce(MPI_IN_PLACE, &lo, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &hi, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
    hi = -hi;
    std::optional<std::array<double, 2>> values;
    if (lo <= hi) values = std::array<double, 2>{lo, hi};
    TransferFunction tf;
    agree([&] { tf = cli::for_values(in.transfer_function(), in.range(), values, g_rank == 0); });
    return tf;
}

std::array<double, 2> local_range(const Volume& v) {
    const auto r = value_range(v);
    return r ? *r : std::array<double, 2>{INFINITY, -INFINITY};
}

// CPU time of the process (all its threads), in ms: the work a step took,
// whatever share of the cores the rank got (oversubscribed, the wall clock
// also counts the time other ranks ran). MPI's waits poll, so a step that
// waits for messages counts that polling too.
double cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

std::int64_t max_rss_bytes() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return std::int64_t(u.ru_maxrss) * 1024;
}

template <class T>
std::vector<T> gather(T value, MPI_Datatype type) {
    std::vector<T> all(static_cast<std::size_t>(g_size));
    MPI_Gather(&value, 1, type, all.data(), 1, type, 0, MPI_COMM_WORLD);
    return all;
}

nlohmann::json bricks_json(const std::vector<Box>& owned, const std::vector<std::array<Dims, 2>>& voxels,
                           ScalarType type) {
    nlohmann::json out = nlohmann::json::array();
    for (std::size_t r = 0; r < owned.size(); ++r) {
        const auto& v = voxels[r];
        const std::int64_t count = (v[1][0] - v[0][0]) * (v[1][1] - v[0][1]) * (v[1][2] - v[0][2]);
        out.push_back({{report::field::rank, r},
                       {report::field::box, report::box_json(owned[r])},
                       {report::field::voxels_lo, v[0]},
                       {report::field::voxels_hi, v[1]},
                       {report::field::bytes, count * std::int64_t(scalar_size(type))}});
    }
    return out;
}

// What build's and render's --json end with, printed.
void print_json(nlohmann::json& out, const Bricks& bricks, const std::vector<std::array<Dims, 2>>& boxes,
                const Piece& piece, const std::string& alternate) {
    out[report::field::bricks] = bricks_json(bricks.boxes, boxes, piece.type);
    out[report::field::scattered] = piece.scattered;
    if (!alternate.empty()) out[report::field::alternate] = alternate;
    std::cout << report::dump(out) << '\n';
}

// ------------------------------------------------------------------ build

// The global tree: the bisection planes as inner nodes over the ranks' local
// trees (moved to global cells), pre-order. An inner node's box is the union
// of its children's; a side without occupied cells has no child.
Tree global_tree(const Bricks& bricks, const std::vector<Tree>& local, const Dims& grid) {
    Tree t;
    t.grid_dims = grid;
    struct Rec {
        const Bricks& b;
        const std::vector<Tree>& local;
        Tree& t;
        int add(int n) {  // index of the subtree's root in t.nodes, -1 if empty
            const BrickNode& bn = b.nodes[std::size_t(n)];
            if (bn.axis < 0) {
                const Tree& l = local[std::size_t(bn.rank_lo)];
                if (l.nodes.empty()) return -1;
                const int base = int(t.nodes.size());
                for (Node node : l.nodes) {
                    for (int c = 0; c < 2; ++c)
                        if (node.child[c] >= 0) node.child[c] += base;
                    t.nodes.push_back(node);
                }
                return base;
            }
            const int at = int(t.nodes.size());
            t.nodes.push_back(Node{});
            const int c0 = add(bn.child[0]);
            const int c1 = add(bn.child[1]);
            if (c0 < 0 && c1 < 0) {
                t.nodes.pop_back();
                return -1;
            }
            Node& node = t.nodes[std::size_t(at)];
            node.axis = bn.axis;
            node.split = bn.plane;
            node.child[0] = c0;
            node.child[1] = c1;
            node.box = box_union(c0 >= 0 ? t.nodes[std::size_t(c0)].box : kEmptyBox,
                                 c1 >= 0 ? t.nodes[std::size_t(c1)].box : kEmptyBox);
            return at;
        }
    } rec{bricks, local, t};
    rec.add(0);
    for (const Tree& l : local) t.occupied += l.occupied;
    t.derive_leaves();
    return t;
}

int run_build(const cli::BuildOptions& o) {
    Mode mode{};
    int threads = 1;
    TreeParams params = o.tree;
    std::optional<TransferFunction> other;
    agree([&] {
        if (!o.save.empty() || o.read_pass) throw Error("kdskip-mpi build does not take --save or --read-pass");
        mode = cli::resolve_mode(o.mode);
        threads = o.threads ? cli::resolve_threads(o.threads) : default_threads();
        check_params(params);
        if (o.repeat < 1) throw Error("--repeat must be at least 1, got " + std::to_string(o.repeat));
        o.input.range();
        o.input.transfer_function();
        make_builder(o.builder, 1);
        if (!o.alternate.empty()) {
            const auto r = report::parse_alpha_range(o.alternate, "--alternate");
            other = TransferFunction::alpha_range(r[0], r[1]);
        }
    });
    Piece piece;
    Source source = open_source(o.input, piece);
    // The grid of the mode, split; a rank reads its cells' voxels.
    const std::int64_t cell = mode == Mode::Cell ? 1 : 0;
    const Dims grid{piece.dims[0] - cell, piece.dims[1] - cell, piece.dims[2] - cell};
    Bricks bricks;
    agree([&] {
        if (grid[0] < 1 || grid[1] < 1 || grid[2] < 1) throw Error("the volume has no cells in this mode");
        bricks = bisect(grid, g_size);
    });
    std::vector<std::array<Dims, 2>> boxes;
    for (const Box& b : bricks.boxes)
        boxes.push_back({Dims{b.lo[0], b.lo[1], b.lo[2]}, Dims{b.hi[0] + cell, b.hi[1] + cell, b.hi[2] + cell}});
    read_piece(source, piece, boxes);
    const TransferFunction tf = global_tf(o.input, local_range(piece.voxels));

    std::unique_ptr<Builder> builder;
    Tree tree;
    std::vector<PhaseTimes> runs;
    double prepare_ms = 0;
    agree([&] {
        builder = make_builder(o.builder, threads);
        Stopwatch clock;
        builder->prepare(piece.voxels, mode);
        prepare_ms = clock.ms();
        for (int r = 0; r < o.repeat; ++r) {
            const bool use_other = other && r % 2 == 0;
            tree = builder->build(use_other ? *other : tf, params);
            runs.push_back(builder->last_times());
        }
        if (other && o.repeat % 2 == 1) tree = builder->build(tf, params);
    });
    const PhaseTimes t = report::median_times(runs);
    // The local tree in global cells.
    const Box& own = bricks.boxes[std::size_t(g_rank)];
    for (Node& n : tree.nodes) {
        for (int a = 0; a < 3; ++a) {
            n.box.lo[std::size_t(a)] += own.lo[std::size_t(a)];
            n.box.hi[std::size_t(a)] += own.lo[std::size_t(a)];
        }
        if (!n.is_leaf()) n.split += own.lo[std::size_t(n.axis)];
    }

    // Rank 0 gathers the nodes.
    Stopwatch gather_clock;
    const int count = int(tree.nodes.size());
    const std::vector<int> counts = gather(count, MPI_INT);
    std::vector<int> bytes(counts.size()), displs(counts.size());
    std::size_t total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) {
        bytes[r] = counts[r] * int(sizeof(Node));
        displs[r] = int(total * sizeof(Node));
        total += std::size_t(counts[r]);
    }
    std::vector<Node> all(g_rank == 0 ? total : 0);
    MPI_Gatherv(tree.nodes.data(), count * int(sizeof(Node)), MPI_BYTE, all.data(), bytes.data(), displs.data(),
                MPI_BYTE, 0, MPI_COMM_WORLD);
    const std::vector<std::int64_t> occupied = gather(tree.occupied, MPI_INT64_T);
    const double gather_ms = gather_clock.ms();
    const std::vector<double> total_ms = gather(t.total, MPI_DOUBLE), prep = gather(prepare_ms, MPI_DOUBLE),
                              read = gather(piece.read_ms, MPI_DOUBLE);
    const std::vector<std::int64_t> rss = gather(max_rss_bytes(), MPI_INT64_T);
    if (g_rank != 0) return 0;

    std::vector<Tree> local(static_cast<std::size_t>(g_size));
    for (int r = 0; r < g_size; ++r) {
        local[std::size_t(r)].occupied = occupied[std::size_t(r)];
        const Node* first = all.data() + displs[std::size_t(r)] / int(sizeof(Node));
        local[std::size_t(r)].nodes.assign(first, first + counts[std::size_t(r)]);  // (local child indices)
    }
    const Tree global = global_tree(bricks, local, grid);
    namespace field = report::field;
    if (!o.json) {
        std::printf("%lld ranks: %zu nodes, %zu leaves, %lld occupied cells of %lldx%lldx%lld (%s mode)\n",
                    (long long)g_size, global.nodes.size(), global.leaves.size(), (long long)global.occupied,
                    (long long)grid[0], (long long)grid[1], (long long)grid[2], std::string(mode_name(mode)).c_str());
        std::printf("rebuild %.3f ms (slowest rank, median of %d), read %.1f ms, gather %.3f ms\n",
                    *std::max_element(total_ms.begin(), total_ms.end()), o.repeat,
                    *std::max_element(read.begin(), read.end()), gather_ms);
        return 0;
    }
    nlohmann::json out;
    out[field::volume_dims] = piece.dims;
    out[field::type] = scalar_name(piece.type);
    out[field::mode] = mode_name(mode);
    out[field::builder] = builder->name();
    out[field::threads] = threads;
    out[field::repeat] = o.repeat;
    out[field::ranks] = g_size;
    report::add_tree(out, global);
    PhaseTimes slowest = t;
    slowest.total = *std::max_element(total_ms.begin(), total_ms.end());
    out[field::timings_ms] = report::timings_json(slowest);  // rank 0's phases, the slowest rank's total
    out[field::rank_total_ms] = total_ms;
    out[field::rank_prepare_ms] = prep;
    out[field::rank_read_ms] = read;
    out[field::gather_ms] = gather_ms;
    out[field::rank_max_rss_bytes] = rss;
    print_json(out, bricks, boxes, piece, other ? o.alternate : "");
    return 0;
}

// ----------------------------------------------------------------- render

// MPI_Exscan's operator on opacities (inout = in over inout, in in front).
void alpha_over(void* in, void* inout, int* len, MPI_Datatype*) {
    const float* a = static_cast<const float*>(in);
    float* b = static_cast<float*>(inout);
    for (int i = 0; i < *len; ++i) b[i] = mpi::alpha_over(a[i], b[i]);
}

struct Composited {
    double exscan_ms = 0, rerender_ms = 0, swap_ms = 0, gather_ms = 0;
    std::int64_t rerendered = 0;  // pixels rendered again from their front opacity
    const char* method = "";
};

int run_render(const cli::RenderOptions& o) {
    kdskip::RenderOptions ro;
    Camera camera;
    Skip skip = kDefaultSkip;
    int threads = 1;
    std::optional<TransferFunction> other;
    agree([&] {
        const cli::RenderSetup setup = cli::render_setup(o);
        camera = setup.camera;
        ro = setup.options;
        skip = setup.skip;
        if (o.draw_boxes) throw Error("kdskip-mpi render does not take --draw-boxes");
        threads = o.threads ? cli::resolve_threads(o.threads) : default_threads();
        if (g_rank == 0) cli::check_png_out(o.out, o.force);
        o.input.range();
        o.input.transfer_function();
        if (!o.alternate.empty()) {
            const auto r = report::parse_alpha_range(o.alternate, "--alternate");
            other = TransferFunction::alpha_range(r[0], r[1]);
        }
    });
    Piece piece;
    Source source = open_source(o.input, piece);
    // Bricks of cells between voxel centres; a rank reads its cells' corners
    // and the ghosts around them: one voxel below, two above (Brick).
    const Dims grid{piece.dims[0] - 1, piece.dims[1] - 1, piece.dims[2] - 1};
    Bricks bricks;
    agree([&] {
        if (grid[0] < 1 || grid[1] < 1 || grid[2] < 1) throw Error("rendering needs at least 2 voxels on every axis");
        bricks = bisect(grid, g_size);
    });
    std::vector<std::array<Dims, 2>> boxes;
    for (const Box& b : bricks.boxes) {
        std::array<Dims, 2> v;
        for (std::size_t a = 0; a < 3; ++a) {
            v[0][a] = std::max<std::int64_t>(b.lo[a] - 1, 0);
            v[1][a] = std::min<std::int64_t>(b.hi[a] + 2, piece.dims[a]);
        }
        boxes.push_back(v);
    }
    read_piece(source, piece, boxes);
    Brick brick;
    brick.global_dims = piece.dims;
    brick.origin = piece.lo;
    for (std::size_t a = 0; a < 3; ++a) {
        brick.own_lo[a] = bricks.boxes[std::size_t(g_rank)].lo[a];
        brick.own_hi[a] = bricks.boxes[std::size_t(g_rank)].hi[a];
    }

    std::unique_ptr<Renderer> renderer;
    agree([&] { renderer = std::make_unique<Renderer>(piece.voxels, skip, threads, o.builder); });
    const std::array<double, 2> local = renderer->value_range();
    const TransferFunction tf = global_tf(o.input, local);
    {  // the TF tables span the whole volume's values
        double lo = local[0], hi = -local[1];
        MPI_Allreduce(MPI_IN_PLACE, &lo, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
        MPI_Allreduce(MPI_IN_PLACE, &hi, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
        renderer->set_value_range(lo, -hi);
    }

    // Visibility order from the eye's side of every bisection plane.
    const CameraFrame frame = camera_frame(camera, piece.dims, piece.spacing, ro.width, ro.height);
    std::array<double, 3> eye, dir;
    for (std::size_t a = 0; a < 3; ++a) {
        eye[a] = frame.eye[a] / piece.spacing[a];
        dir[a] = frame.forward[a];
    }
    const std::vector<int> order = visibility_order(bricks, eye, dir, camera.ortho);
    int position = 0;
    for (int i = 0; i < g_size; ++i)
        if (order[std::size_t(i)] == g_rank) position = i;
    MPI_Comm vis;  // ranks front to back
    MPI_Comm_split(MPI_COMM_WORLD, 0, position, &vis);
    MPI_Op alpha_op;
    MPI_Op_create(&alpha_over, 0, &alpha_op);

    const std::size_t pixels = std::size_t(ro.width) * std::size_t(ro.height);
    const bool power_of_two = (g_size & (g_size - 1)) == 0;
    std::vector<double> render_ms, composite_ms, build_ms, wait_ms, render_cpu_ms, composite_cpu_ms;
    std::vector<float> image(g_rank == 0 ? pixels * 4 : 0);
    RenderStats stats, stats2;
    Composited comp;
    comp.method = g_size == 1 ? "none" : power_of_two ? "binary-swap" : "direct-send";

    auto one_frame = [&](const TransferFunction& frame_tf, bool timed) {
        agree([&] {
            renderer->set_transfer_function(frame_tf, o.tree);
        });
        if (timed) build_ms.push_back(renderer->build_ms());
        MPI_Barrier(MPI_COMM_WORLD);
        // 1. Every brick from opacity 0.
        Stopwatch clock;
        const double cpu_start = cpu_ms();
        PartialImage part;
        agree([&] { part = renderer->render_brick(camera, ro, brick, nullptr, &stats); });
        double rendered = clock.ms();
        double rendered_cpu = cpu_ms() - cpu_start;
        // (waiting for the slowest rank is timed apart from compositing)
        Stopwatch wait_clock;
        MPI_Barrier(MPI_COMM_WORLD);
        double waited = wait_clock.ms();
        // 2. The opacity in front of every pixel (an exclusive scan in
        // visibility order); where the ray turns opaque inside this brick
        // behind others, its samples again from that opacity, so that it
        // stops where the single-process ray stops; behind an opaque front,
        // nothing.
        double composite_cpu = cpu_ms();
        Stopwatch scan_clock;
        std::vector<float> alpha(pixels), front(pixels, 0.0f);
        for (std::size_t i = 0; i < pixels; ++i) alpha[i] = part.rgba[i * 4 + 3];
        MPI_Exscan(alpha.data(), front.data(), int(pixels), MPI_FLOAT, alpha_op, vis);
        if (position == 0) std::fill(front.begin(), front.end(), 0.0f);
        comp.exscan_ms = scan_clock.ms();
        composite_cpu = cpu_ms() - composite_cpu;
        const double again_cpu = cpu_ms();
        Stopwatch again;
        std::int64_t redo = 0;
        const std::vector<float> start = plan_rerender(part.rgba, front, redo);
        // (every rank agrees, whether or not it renders again: one may fail)
        PartialImage fix;
        stats2 = RenderStats{};
        agree([&] {
            if (redo > 0) fix = renderer->render_brick(camera, ro, brick, start.data(), &stats2);
        });
        if (redo > 0) apply_rerender(part.rgba, fix.rgba, start);
        comp.rerender_ms = again.ms();
        rendered_cpu += cpu_ms() - again_cpu;
        wait_clock = Stopwatch();
        MPI_Barrier(MPI_COMM_WORLD);
        waited += wait_clock.ms();
        comp.rerendered = redo;
        rendered += comp.rerender_ms;
        // 3. Sort-last compositing of the partial images, front to back.
        const double swap_cpu = cpu_ms();
        Stopwatch swap_clock;
        int lo = 0, hi = int(pixels);  // the pixels this rank composites
        std::vector<float> mine_rgba;
        if (g_size == 1) {
            mine_rgba = std::move(part.rgba);
        } else if (power_of_two) {  // binary swap: halve the pixels each round
            std::vector<float> recv;
            for (int bit = 1; bit < g_size; bit <<= 1) {
                const int partner = position ^ bit, mid = lo + (hi - lo) / 2;
                const bool keep_low = (position & bit) == 0;
                const int keep_lo = keep_low ? lo : mid, keep_hi = keep_low ? mid : hi;
                const int send_lo = keep_low ? mid : lo, send_hi = keep_low ? hi : mid;
                recv.resize(std::size_t(keep_hi - keep_lo) * 4);
                MPI_Sendrecv(part.rgba.data() + std::size_t(send_lo) * 4, (send_hi - send_lo) * 4, MPI_FLOAT, partner, 3,
                             recv.data(), (keep_hi - keep_lo) * 4, MPI_FLOAT, partner, 3, vis, MPI_STATUS_IGNORE);
                float* own = part.rgba.data() + std::size_t(keep_lo) * 4;
                if (partner < position) under(own, recv.data(), std::size_t(keep_hi - keep_lo));
                else over(own, recv.data(), std::size_t(keep_hi - keep_lo));
                lo = keep_lo;
                hi = keep_hi;
            }
            mine_rgba.assign(part.rgba.begin() + std::ptrdiff_t(lo) * 4, part.rgba.begin() + std::ptrdiff_t(hi) * 4);
        } else {  // direct send: rank i composites the i-th strip of pixels
            const std::size_t ranks = static_cast<std::size_t>(g_size);
            std::vector<int> counts(ranks), displs(ranks), rcounts(ranks),
                rdispls(ranks);
            auto strip = [&](int i) { return int(std::int64_t(pixels) * i / g_size); };
            lo = strip(position);
            hi = strip(position + 1);
            for (int i = 0; i < g_size; ++i) {
                counts[std::size_t(i)] = (strip(i + 1) - strip(i)) * 4;
                displs[std::size_t(i)] = strip(i) * 4;
                rcounts[std::size_t(i)] = (hi - lo) * 4;
                rdispls[std::size_t(i)] = i * (hi - lo) * 4;
            }
            std::vector<float> recv(std::size_t(g_size) * std::size_t(hi - lo) * 4);
            MPI_Alltoallv(part.rgba.data(), counts.data(), displs.data(), MPI_FLOAT, recv.data(), rcounts.data(),
                          rdispls.data(), MPI_FLOAT, vis);
            mine_rgba.assign(recv.begin(), recv.begin() + std::ptrdiff_t(hi - lo) * 4);
            for (int i = 1; i < g_size; ++i)
                over(mine_rgba.data(), recv.data() + std::size_t(i) * std::size_t(hi - lo) * 4, std::size_t(hi - lo));
        }
        comp.swap_ms = swap_clock.ms();
        // 4. Rank 0 gathers the composited pixels.
        Stopwatch gather_clock;
        int range[2] = {lo, hi};
        std::vector<int> ranges(std::size_t(g_size) * 2);
        MPI_Gather(range, 2, MPI_INT, ranges.data(), 2, MPI_INT, 0, vis);
        std::vector<int> counts(static_cast<std::size_t>(g_size)), displs(counts.size());
        for (int i = 0; i < g_size; ++i) {
            counts[std::size_t(i)] = (ranges[std::size_t(i) * 2 + 1] - ranges[std::size_t(i) * 2]) * 4;
            displs[std::size_t(i)] = ranges[std::size_t(i) * 2] * 4;
        }
        // (vis's rank 0 is the front brick; the image goes to world rank 0)
        std::vector<float> full(position == 0 ? pixels * 4 : 0);
        MPI_Gatherv(mine_rgba.data(), (hi - lo) * 4, MPI_FLOAT, full.data(), counts.data(), displs.data(), MPI_FLOAT,
                    0, vis);
        const int front_rank = order[0];
        if (front_rank == 0) {
            if (g_rank == 0) image = std::move(full);
        } else if (g_rank == front_rank) {
            MPI_Send(full.data(), int(pixels * 4), MPI_FLOAT, 0, 5, MPI_COMM_WORLD);
        } else if (g_rank == 0) {
            MPI_Recv(image.data(), int(pixels * 4), MPI_FLOAT, front_rank, 5, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        }
        comp.gather_ms = gather_clock.ms();
        composite_cpu += cpu_ms() - swap_cpu;
        if (timed) {
            render_ms.push_back(rendered);
            composite_ms.push_back(comp.exscan_ms + comp.swap_ms + comp.gather_ms);
            wait_ms.push_back(waited);
            render_cpu_ms.push_back(rendered_cpu);
            composite_cpu_ms.push_back(composite_cpu);
        }
    };
    for (int i = 0; i < o.repeat; ++i) one_frame(other && i % 2 == 0 ? *other : tf, true);
    if (other && o.repeat % 2 == 1) one_frame(tf, false);  // the TF's image, untimed

    const double render_median = report::median(render_ms), composite_median = report::median(composite_ms);
    const std::vector<double> rank_render = gather(render_median, MPI_DOUBLE),
                              rank_composite = gather(composite_median, MPI_DOUBLE),
                              rank_build = gather(report::median(build_ms), MPI_DOUBLE),
                              rank_read = gather(piece.read_ms, MPI_DOUBLE),
                              rank_prepare = gather(renderer->prepare_ms(), MPI_DOUBLE),
                              rank_exscan = gather(comp.exscan_ms, MPI_DOUBLE),
                              rank_rerender = gather(comp.rerender_ms, MPI_DOUBLE),
                              rank_wait = gather(report::median(wait_ms), MPI_DOUBLE),
                              rank_swap = gather(comp.swap_ms, MPI_DOUBLE),
                              rank_gather = gather(comp.gather_ms, MPI_DOUBLE),
                              rank_render_cpu = gather(report::median(render_cpu_ms), MPI_DOUBLE),
                              rank_composite_cpu = gather(report::median(composite_cpu_ms), MPI_DOUBLE);
    const std::vector<std::int64_t> rank_samples = gather(stats.samples + stats2.samples, MPI_INT64_T),
                                    rank_rerendered = gather(comp.rerendered, MPI_INT64_T),
                                    rss = gather(max_rss_bytes(), MPI_INT64_T);
    MPI_Op_free(&alpha_op);
    MPI_Comm_free(&vis);
    if (g_rank != 0) return 0;

    PartialImage result;
    result.width = ro.width;
    result.height = ro.height;
    result.rgba = std::move(image);
    const Image png_image = to_image(result, ro.transparent);
    png::write_png(o.out, png_image.width, png_image.height, png_image.rgba.data(), o.force);
    const double slowest_render = *std::max_element(rank_render.begin(), rank_render.end());
    const double slowest_composite = *std::max_element(rank_composite.begin(), rank_composite.end());
    if (!o.json) {
        std::printf("%s: %dx%d, %d ranks, skip %s, %s compositing\n", o.out.c_str(), ro.width, ro.height, g_size,
                    std::string(skip_name(skip)).c_str(), comp.method);
        std::printf("render %.2f ms (slowest rank), compositing %.2f ms (slowest rank), %s%d\n", slowest_render,
                    slowest_composite, o.repeat > 1 ? "median of " : "frames: ", o.repeat);
        return 0;
    }
    namespace field = report::field;
    nlohmann::json out;
    out[field::volume_dims] = piece.dims;
    out[field::type] = scalar_name(piece.type);
    out[field::ranks] = g_size;
    out[field::compositing] = comp.method;
    out[field::skip] = skip_name(skip);
    out[field::width] = ro.width;
    out[field::height] = ro.height;
    out[field::threads] = threads;
    out[field::repeat] = o.repeat;
    out[field::out] = o.out;
    out[field::render_ms] = slowest_render;
    out[field::composite_ms] = slowest_composite;
    out[field::rank_render_ms] = rank_render;
    out[field::rank_composite_ms] = rank_composite;
    out[field::rank_exscan_ms] = rank_exscan;
    out[field::rank_rerender_ms] = rank_rerender;
    out[field::rank_wait_ms] = rank_wait;
    out[field::rank_render_cpu_ms] = rank_render_cpu;
    out[field::rank_composite_cpu_ms] = rank_composite_cpu;
    out[field::rank_swap_ms] = rank_swap;
    out[field::rank_gather_ms] = rank_gather;
    out[field::rank_rerendered_pixels] = rank_rerendered;
    out[field::rank_build_ms] = rank_build;
    out[field::rank_read_ms] = rank_read;
    out[field::rank_prepare_ms] = rank_prepare;
    out[field::rank_samples] = rank_samples;
    out[field::rank_max_rss_bytes] = rss;
    out[field::visibility_order] = order;
    print_json(out, bricks, boxes, piece, other ? o.alternate : "");
    return 0;
}

}  // namespace
}  // namespace kdskip::mpi

int main(int argc, char** argv) {
    MPI_Init(&argc, &argv);
    using namespace kdskip;
    MPI_Comm_rank(MPI_COMM_WORLD, &mpi::g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &mpi::g_size);
    CLI::App app{"kdskip-mpi: kdskip build and render over MPI, one brick of the volume per process "
                 "(mpirun -n P kdskip-mpi ...; docs/distributed.md)"};
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string("kdskip-mpi ") + kdskip::kVersion);
    cli::BuildOptions build;
    auto* b = app.add_subcommand("build", "local k-d trees per brick, gathered into one tree on rank 0");
    cli::add_input_options(b, build.input, true);
    cli::add_build_options(b, build);
    cli::RenderOptions render;
    auto* r = app.add_subcommand("render", "each rank renders its brick; sort-last compositing; rank 0 writes the PNG");
    cli::add_input_options(r, render.input, true);
    cli::add_render_options(r, render);
    r->add_option("--alternate", render.alternate,
                  "with --repeat: rebuild and render alternately under this alpha range and the TF (a TF being "
                  "dragged); the image written is the TF's")
        ->type_name("LO:HI");
    cli::refuse_empty_values(app);
    int status = 0;
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) {  // --help, --version
            if (mpi::g_rank == 0) app.exit(e);
        } else {
            if (mpi::g_rank == 0) std::fprintf(stderr, "kdskip-mpi: error: %s\n", cli::one_line(e.what()).c_str());
            status = 2;
        }
        MPI_Finalize();
        return status;
    }
    try {
        status = b->parsed() ? mpi::run_build(build) : mpi::run_render(render);
    } catch (const mpi::Failed&) {
        status = 2;  // (rank 0 printed the error)
    } catch (const std::exception& e) {
        // On one rank only (the others may wait in a collective): nothing but
        // an abort ends them.
        std::fprintf(stderr, "kdskip-mpi: error: rank %d: %s\n", mpi::g_rank, cli::one_line(e.what()).c_str());
        MPI_Abort(MPI_COMM_WORLD, 2);
    }
    MPI_Finalize();
    return status;
}
