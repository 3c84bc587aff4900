// SPDX-License-Identifier: Apache-2.0
// The fast builder in label mode after a label toggle, on label volumes made
// from a real uint8 volume: value classes (value / STEP: every block of the
// object holds many classes, the hard case) or, with STEP 0, segments (the
// connected components of the value bands value / 32, the 150 largest
// labelled 1..150, the rest 0: blocks hold a label or a few, as in a
// segmentation). A few labels visible, one label toggled on and off after
// another. Per toggle the classify time (the bits,
// what the renderer reads) and the tree from those bits; side by side, the
// cell-mode rebuild of the same TFs (the visible classes as value ranges)
// on the same label volume. Medians over all toggles.
// Run: build/bench/kdskip_label_toggle VOLUME.raw [STEP=3] [THREADS=2] [VISIBLE_PERCENT=5] [TOGGLES=60]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "occupancy/cell_occupancy.hpp"
#include "util/timer.hpp"

namespace {

using namespace kdskip;

TransferFunction label_tf(const std::set<int>& visible) {
    std::vector<OpacityPoint> points;
    for (const int id : visible) points.insert(points.end(), {{id - 0.25, 0}, {double(id), 1}, {id + 0.25, 0}});
    if (points.empty()) points.push_back({0, 0});
    return TransferFunction::from_points(points);
}

// The connected components (6-neighbours) of the value bands value / 32;
// the `keep` largest labelled 1..keep by size, the rest 0.
void label_segments(const Volume& real, int keep, std::uint8_t* out) {
    const std::uint8_t* in = real.as<std::uint8_t>();
    const Dims& d = real.dims();
    const std::int64_t n = real.voxel_count();
    std::vector<std::int32_t> component(std::size_t(n), -1);
    std::vector<std::int64_t> size;
    std::vector<std::int64_t> stack;
    for (std::int64_t seed = 0; seed < n; ++seed) {
        if (component[std::size_t(seed)] >= 0) continue;
        const auto c = std::int32_t(size.size());
        size.push_back(0);
        component[std::size_t(seed)] = c;
        stack.assign(1, seed);
        while (!stack.empty()) {
            const std::int64_t i = stack.back();
            stack.pop_back();
            ++size.back();
            const std::int64_t x = i % d[0], y = (i / d[0]) % d[1], z = i / (d[0] * d[1]);
            const std::int64_t next[6][2] = {{x > 0, i - 1}, {x + 1 < d[0], i + 1}, {y > 0, i - d[0]},
                                             {y + 1 < d[1], i + d[0]}, {z > 0, i - d[0] * d[1]}, {z + 1 < d[2], i + d[0] * d[1]}};
            for (const auto& [inside, j] : next)
                if (inside && component[std::size_t(j)] < 0 && in[j] / 32 == in[i] / 32) {
                    component[std::size_t(j)] = c;
                    stack.push_back(j);
                }
        }
    }
    std::vector<std::int32_t> order(size.size());
    for (std::size_t c = 0; c < order.size(); ++c) order[c] = std::int32_t(c);
    std::sort(order.begin(), order.end(), [&](std::int32_t a, std::int32_t b) { return size[std::size_t(a)] > size[std::size_t(b)]; });
    std::vector<std::uint8_t> id(size.size(), 0);
    // The largest component is the background: it stays 0.
    for (std::size_t r = 1; r < order.size() && r <= std::size_t(keep); ++r) id[std::size_t(order[r])] = std::uint8_t(r);
    for (std::int64_t i = 0; i < n; ++i) out[i] = id[std::size_t(component[std::size_t(i)])];
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s VOLUME.raw [STEP] [THREADS] [VISIBLE_PERCENT] [TOGGLES]\n", argv[0]);
        return 2;
    }
    const int step = argc > 2 ? std::atoi(argv[2]) : 3;
    const int threads = argc > 3 ? std::atoi(argv[3]) : 2;
    const int percent = argc > 4 ? std::atoi(argv[4]) : 5;
    const int toggles = argc > 5 ? std::atoi(argv[5]) : 60;
    const Volume real = load_volume(argv[1]);
    if (real.type() != ScalarType::UInt8) {
        std::fprintf(stderr, "a uint8 volume, please\n");
        return 2;
    }
    Volume labels = Volume::zeros(real.dims(), ScalarType::UInt8);
    const std::uint8_t* in = real.as<std::uint8_t>();
    std::uint8_t* out = labels.mutable_as<std::uint8_t>();
    if (step > 0)
        for (std::int64_t i = 0; i < real.voxel_count(); ++i) out[i] = std::uint8_t(in[i] / step);
    else
        label_segments(real, 150, out);
    std::vector<std::int64_t> voxels_of(256, 0);
    for (std::int64_t i = 0; i < real.voxel_count(); ++i) ++voxels_of[out[i]];
    std::vector<int> present;  // the classes, background (0) aside
    for (int id = 1; id < 256; ++id)
        if (voxels_of[std::size_t(id)]) present.push_back(id);
    std::mt19937 rng(28);
    std::shuffle(present.begin(), present.end(), rng);
    const std::size_t base_count = std::max<std::size_t>(1, present.size() * std::size_t(percent) / 100);
    const std::set<int> base(present.begin(), present.begin() + std::ptrdiff_t(base_count));

    auto label = make_builder("fast", threads);
    Stopwatch watch;
    label->prepare(labels, Mode::Label);
    const double prepare_ms = watch.lap();
    detail::CellOccupancy* bits = label->cell_occupancy();
    auto cell = make_builder("fast", threads);
    cell->prepare(labels, Mode::Cell);

    std::vector<double> classify_ms, tree_ms, cell_ms, occupied_share;
    const TreeParams params;
    bits->classify(label_tf(base));
    for (int t = 0; t < toggles; ++t) {
        const int id = present[base_count + std::size_t(t) % (present.size() - base_count)];
        std::set<int> with = base;
        with.insert(id);
        const std::set<int>& visible = with;
        for (const std::set<int>* tf_set : {&visible, &base}) {  // on, then off again
            const TransferFunction tf = label_tf(*tf_set);
            watch.lap();
            const std::int64_t occupied = bits->classify(tf);
            classify_ms.push_back(watch.lap());
            const Tree tree = bits->tree_from_bits(tf, params);
            tree_ms.push_back(watch.lap());
            cell->build(tf, params);
            cell_ms.push_back(cell->last_times().total);
            occupied_share.push_back(double(occupied) / double(tree.grid_dims[0] * tree.grid_dims[1] * tree.grid_dims[2]));
        }
    }
    const std::string kind = step > 0 ? "classes (value / " + std::to_string(step) + ")" : "segments";
    std::printf("%s, %s: %zu labels, %zu visible + 1 toggled, %d threads, %zu rebuilds\n", argv[1], kind.c_str(),
                present.size(), base.size(), threads, classify_ms.size());
    std::printf("label prepare %.1f ms, aux %.2f MB; occupied %.2f%% of cells (median)\n", prepare_ms,
                double(label->aux_bytes()) / 1e6, 100 * median(occupied_share));
    std::printf("label classify (bits)   median %.3f ms\n", median(classify_ms));
    std::printf("label tree from bits    median %.3f ms\n", median(tree_ms));
    std::printf("cell-mode fast rebuild  median %.3f ms (same TFs as ranges)\n", median(cell_ms));
    return 0;
}
