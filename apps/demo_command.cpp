// SPDX-License-Identifier: Apache-2.0
// `kdskip demo`: every builder on a built-in procedural sparse volume, with
// a check that they all return the same tree.
#include <cstdio>

#include "commands.hpp"
#include "kdskip/procedural.hpp"
#include "tools/report.hpp"

namespace kdskip::cli {

int run_demo(std::optional<int> requested_threads) {
    const int threads = resolve_threads(requested_threads);
    const Dims dims{192, 192, 192};
    std::printf("kdskip demo: procedural sparse volume %lldx%lldx%lld uint8 (24 blobs), TF alpha-range 40:255,"
                " %d threads, median of 5 rebuilds\n\n",
                (long long)dims[0], (long long)dims[1], (long long)dims[2], threads);
    const Volume volume = procedural::sparse_blobs(dims);
    const TransferFunction tf = TransferFunction::alpha_range(40, 255);
    bool agree = true;
    for (Mode mode : {Mode::Voxel, Mode::Cell}) {
        std::printf("%s mode\n", std::string(mode_name(mode)).c_str());
        std::printf("  %-10s %10s %10s %10s %10s %10s %8s %9s %10s\n", "builder", "prepare", "classify", "index",
                    "split", "total", "leaves", "removed", "aux MiB");
        std::optional<Tree> first;
        for (const auto& name : builder_names()) {
            auto b = make_builder(name, threads);
            b->prepare(volume, mode);
            std::vector<PhaseTimes> runs;
            Tree tree;
            for (int r = 0; r < 5; ++r) {
                tree = b->build(tf);
                runs.push_back(b->last_times());
            }
            const PhaseTimes t = report::median_times(runs);
            std::printf("  %-10s %8.2fms %8.2fms %8.2fms %8.2fms %8.2fms %8zu %8.2f%% %10.2f\n", name.c_str(),
                        t.prepare, t.classify, t.index, t.split, t.total, tree.leaves.size(),
                        100.0 * report::empty_space_removed(tree), double(b->aux_bytes()) / (1024.0 * 1024.0));
            if (!first)
                first = tree;
            else if (!(*first == tree))
                agree = false;
        }
        std::printf("\n");
    }
    std::printf(agree ? "all builders returned the same tree, node for node\n"
                      : "ERROR: the builders disagree\n");
    return agree ? 0 : 1;
}

}  // namespace kdskip::cli
