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

namespace {

// The volume and its TF: a label volume's from its table (--labels: mode
// label unless --mode says otherwise, --toggle), else --tf's; the rebuilds.
struct BuildInput {
    Volume volume;
    TransferFunction tf;
    Mode mode;
    Rebuilds rebuilds;
    std::size_t labels = 0, visible_labels = 0;  // a label volume's ids, and those its table shows
};

BuildInput build_input(const BuildOptions& o, int threads) {
    if (o.input.source.multi_channel())
        throw Error("--channel: build takes one channel (a multi-channel volume's tree is render's, of its channels' union)");
    if (!o.input.labels) {
        if (o.toggle) throw Error("--toggle needs --labels");
        if (!o.input.show.empty() || !o.input.hide.empty())
            throw Error(std::string(o.input.show.empty() ? "--hide" : "--show") + " needs --labels");
        // The TF and --alternate first: their errors are cheaper to find than a volume's.
        const TfInput tf_input = o.input.tf_input();
        Rebuilds rebuilds = Rebuilds::parse(o.repeat, o.alternate);
        Volume volume = o.input.load();
        TransferFunction tf = tf_input.on(volume);
        return {std::move(volume), std::move(tf), resolve_mode(o.mode), std::move(rebuilds), 0, 0};
    }
    if (!o.alternate.empty())
        throw Error("--alternate and --labels: a label volume's TF is its table's; --toggle ID rebuilds with a label "
                    "shown and hidden");
    // Any mode is allowed: cell builds the tree conservative for trilinear sampling of the table's TF.
    const Mode mode = o.mode_given ? resolve_mode(o.mode) : Mode::Label;
    const Scene scene = o.input.scene(threads);
    Rebuilds rebuilds = Rebuilds::parse(o.repeat, "");
    if (o.toggle) {
        check_labels_present({*o.toggle}, scene.label_ids, "--toggle");
        LabelTable toggled = *scene.labels;
        toggled.set_visible(*o.toggle, !toggled.find(*o.toggle)->visible);
        rebuilds.other = toggled.transfer_function(&scene.label_ids);
    }
    return {scene.volume(), scene.tfs.front(), mode, std::move(rebuilds), scene.label_ids.size(),
            scene.labels->visible_ids().size()};
}

}  // namespace

int run_build(const BuildOptions& o) {
    const int threads = resolve_threads(o.threads);
    check_positive(o.tree.dl, "--dl");
    check_positive(o.tree.leaf_div, "--leaf-div");
    check_positive(o.tree.gain_div, "--gain-div");
    check_positive(o.repeat, "--repeat");
    auto builder = make_builder(o.builder, threads);
    const TreeParams params = o.tree;
    const BuildInput in = build_input(o, threads);
    const Volume& volume = in.volume;
    const TransferFunction& tf = in.tf;
    const Mode mode = in.mode;
    const Rebuilds& rebuilds = in.rebuilds;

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
        if (o.input.labels) std::printf("%zu labels, %zu visible\n", in.labels, in.visible_labels);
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
    if (!o.alternate.empty()) out[field::alternate] = o.alternate;
    if (o.toggle) out["toggle"] = *o.toggle;
    if (o.input.labels) {
        out["labels"] = in.labels;
        out["visible_labels"] = in.visible_labels;
    }
    if (read_pass) {
        out[field::read_pass_ms] = *read_pass;
        out[field::cells_classified] = classified;
    }
    std::cout << report::dump(out) << '\n';
    return 0;
}

}  // namespace kdskip::cli
