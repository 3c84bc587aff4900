// SPDX-License-Identifier: Apache-2.0
// kdskip-mpi build: every rank builds the local k-d tree of its brick (the
// rebuilds of --repeat / --alternate: cli::Rebuilds); rank 0 gathers the
// trees into the global tree of docs/distributed.md.
#include <algorithm>
#include <cstdio>
#include <memory>

#include "comm.hpp"
#include "piece.hpp"
#include "kdskip/builder.hpp"
#include "tools/report.hpp"
#include "util/timer.hpp"

namespace kdskip::mpi {

namespace {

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

}  // namespace

int run_build(const cli::BuildOptions& o) {
    Mode mode{};
    const TreeParams params = o.tree;
    Setup setup;
    const int ranks_here = ranks_on_node();
    agree([&] {
        if (!o.save.empty() || o.read_pass) throw Error("kdskip-mpi build does not take --save or --read-pass");
        mode = cli::resolve_mode(o.mode);
        check_params(params);
        if (o.repeat < 1) throw Error("--repeat must be at least 1, got " + std::to_string(o.repeat));
        make_builder(o.builder, 1);
        setup = check_setup(o.input, o.threads, ranks_here, o.repeat, o.alternate);
    });
    const int threads = setup.threads;
    Piece piece;
    Source source = open_source(o.input, piece);
    // The grid of the mode, split; a rank reads its cells' voxels.
    const std::int64_t cell = mode == Mode::Voxel ? 0 : 1;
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
    const TransferFunction tf = global_tf(setup.tf, global_range(local_range(piece.voxels)));

    std::unique_ptr<Builder> builder;
    Tree tree;
    std::vector<PhaseTimes> runs;
    double prepare_ms = 0;
    agree([&] {
        builder = make_builder(o.builder, threads);
        Stopwatch clock;
        builder->prepare(piece.voxels, mode);
        prepare_ms = clock.ms();
        setup.rebuilds.run(tf, [&](const TransferFunction& rebuild_tf, bool timed) {
            tree = builder->build(rebuild_tf, params);
            if (timed) runs.push_back(builder->last_times());
        });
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
    const std::vector<double> total_ms = gather(t.total, MPI_DOUBLE), prep = gather(prepare_ms, MPI_DOUBLE);
    const RankCosts costs = gather_costs(piece);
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
                    *std::max_element(costs.read_ms.begin(), costs.read_ms.end()), gather_ms);
        return 0;
    }
    nlohmann::json out = json_head(piece, threads, o.repeat);
    out[field::mode] = mode_name(mode);
    out[field::builder] = builder->name();
    report::add_tree(out, global);
    PhaseTimes slowest = t;
    slowest.total = *std::max_element(total_ms.begin(), total_ms.end());
    out[field::timings_ms] = report::timings_json(slowest);  // rank 0's phases, the slowest rank's total
    out[field::rank_total_ms] = total_ms;
    out[field::rank_prepare_ms] = prep;
    out[field::gather_ms] = gather_ms;
    print_json(out, bricks, boxes, piece, costs, o.alternate);
    return 0;
}

}  // namespace kdskip::mpi
