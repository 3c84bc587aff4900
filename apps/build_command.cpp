// SPDX-License-Identifier: Apache-2.0
// `kdskip build`: the k-d tree of a volume under a TF, timed; --repeat and
// --alternate rebuild it (Rebuilds, apps/input.hpp), --save writes it.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>

#include "commands.hpp"
#include "util/interrupt.hpp"
#include "tools/read_pass.hpp"
#include "tools/report.hpp"
#include "util/simd.hpp"

namespace kdskip::cli {

namespace {

void check_positive(int v, const char* option) {
    if (v < 1) throw Error(std::string(option) + " must be at least 1, got " + std::to_string(v));
}

void print_summary(const Tree& tree, const PhaseTimes& t, const Builder& b, int repeat) {
    std::printf("grid %lld x %lld x %lld (%s mode), %lld occupied cells\n", (long long)tree.grid_dims[0],
                (long long)tree.grid_dims[1], (long long)tree.grid_dims[2], std::string(mode_name(b.mode())).c_str(),
                (long long)tree.occupied);
    std::printf("%zu nodes, %zu leaves, %.2f %% of the grid removed as empty space\n", tree.nodes.size(),
                tree.leaves.size(), 100.0 * report::empty_space_removed(tree));
    std::printf("builder %s, %d threads, %s%d rebuild%s: classify %.3f ms, index %.3f ms, split %.3f ms, total %.3f ms"
                " (prepare %.3f ms)\n",
                std::string(b.name()).c_str(), b.threads(), repeat > 1 ? "median of " : "", repeat,
                repeat > 1 ? "s" : "", t.classify, t.index, t.split, t.total, t.prepare);
    std::printf("auxiliary memory %.2f MiB\n", double(b.aux_bytes()) / (1024.0 * 1024.0));
}

}  // namespace

void add_build_options(CLI::App* b, BuildOptions& build) {
    // [defaults] in --help are the options' initial values (commands.hpp).
    one_of(b->add_option("--mode", build.mode, "occupancy: voxel (the paper's), cell (conservative for trilinear) or label (label volumes, nearest-voxel)"),
           "mode", mode_names())
        ->capture_default_str();
    one_of(b->add_option("--builder", build.builder, "k-d tree builder (all give the same tree)"), "builder",
           builder_names())
        ->capture_default_str();
    add_threads_option(b, build.threads);
    b->add_option("--dl", build.tree.dl, "candidate plane spacing")->capture_default_str();
    b->add_option("--leaf-div", build.tree.leaf_div, "leaf divisor Dleaf")->capture_default_str();
    b->add_option("--gain-div", build.tree.gain_div, "gain divisor Dgain")->capture_default_str();
    b->add_option("--repeat", build.repeat, "prepare once, rebuild N times, report medians")->capture_default_str();
    b->add_flag("--json", build.json, "print one JSON object");
    add_alternate_option(b, build.alternate,
                         "rebuild alternately under this alpha range and the TF, so that every rebuild follows a TF "
                         "change (a TF being dragged); the tree reported is the TF's");
}

int run_build(const BuildOptions& o) {
    const Mode mode = resolve_mode(o.mode);
    const int threads = resolve_threads(o.threads);
    check_positive(o.tree.dl, "--dl");
    check_positive(o.tree.leaf_div, "--leaf-div");
    check_positive(o.tree.gain_div, "--gain-div");
    check_positive(o.repeat, "--repeat");
    auto builder = make_builder(o.builder, threads);
    const TreeParams params = o.tree;
    // The TF and --alternate first: their errors are cheaper to find than a volume's.
    const TfInput tf_input = o.input.tf_input();
    const Rebuilds rebuilds = Rebuilds::parse(o.repeat, o.alternate);
    const Volume volume = o.input.load();
    const TransferFunction tf = tf_input.on(volume);

    if (!o.save.empty()) check_output(o.save, o.force, "--save: ");

    builder->prepare(volume, mode);
    Tree tree;
    std::vector<PhaseTimes> runs;
    rebuilds.run(tf, [&](const TransferFunction& rebuild_tf, bool timed) {
        tree = builder->build(rebuild_tf, params);
        if (timed) runs.push_back(builder->last_times());
    });
    const PhaseTimes t = report::median_times(runs);
    // The memory floor of the fast builder's classification, measured the
    // same way (median over --repeat).
    std::optional<double> read_pass;
    std::int64_t classified = 0;
    if (o.read_pass) {
        const std::optional<ClassifiedBlocks> blocks = builder->classified_blocks();
        if (!blocks) throw Error("--read-pass is only for the fast builder");
        std::vector<double> passes;
        for (int r = 0; r < o.repeat; ++r) passes.push_back(tools::read_pass_ms(volume, mode, *blocks));
        read_pass = report::median(passes);
        classified = blocks->cells();
    }

    if (!o.save.empty()) {
        const interrupt::Scope deferred;  // a signal waits until the file is whole (or its temporary file gone)
        tree.save(o.save, o.force);
    }
    if (!o.json) {
        print_summary(tree, t, *builder, o.repeat);
        if (!o.save.empty())
            std::printf("tree saved to %s (%zu bytes)\n", o.save.c_str(),
                        sizeof(TreeFileHeader) + tree.nodes.size() * sizeof(Node));
        if (read_pass)
            std::printf("classified %lld cells voxel by voxel (%.1f %% of the grid); one plain read of their voxels: %.3f ms"
                        " (classify / read = %.2f)\n",
                        (long long)classified, 100.0 * double(classified) / double(std::max<std::int64_t>(1, tree.grid_dims[0] * tree.grid_dims[1] * tree.grid_dims[2])),
                        *read_pass, t.classify / std::max(1e-9, *read_pass));
        return 0;
    }
    namespace field = report::field;
    nlohmann::json out;
    out[field::volume_dims] = volume.dims();
    out[field::type] = scalar_name(volume.type());
    out[field::mode] = mode_name(mode);
    out[field::builder] = builder->name();
    out[field::threads] = threads;
    out[field::repeat] = o.repeat;
    out[field::simd_target] = simd::target_name();  // the SIMD target dispatch chose ("AVX2", "SCALAR", ...)
    report::add_tree(out, tree);
    out[field::timings_ms] = report::timings_json(t);
    report::add_memory(out, builder->aux_bytes());
    if (rebuilds.other) out[field::alternate] = o.alternate;
    if (read_pass) {
        out[field::read_pass_ms] = *read_pass;
        out[field::cells_classified] = classified;
    }
    std::cout << report::dump(out) << '\n';
    return 0;
}

}  // namespace kdskip::cli
