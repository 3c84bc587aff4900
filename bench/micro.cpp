// SPDX-License-Identifier: Apache-2.0
// Micro-benchmarks of the paper's inner kernels, on procedural volumes:
//   classify a row, build a 16-bit SVT of one 32^3 brick, a tight-box query
//   (Vidal's shrinking over a full SVT), the split sweep of a whole tree; and
//   a rebuild by every registered builder (whatever builder_names() lists),
//   with the builder's own phase times; the renderer's work after a TF edit per skip mode.
// Run: build/bench/kdskip_micro [--benchmark_filter=REGEX]
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <random>

#include "builders/split.hpp"
#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/render.hpp"
#include "occupancy/bricks.hpp"
#include "occupancy/classify.hpp"
#include "occupancy/shrink.hpp"
#include "occupancy/svt.hpp"

namespace {

using namespace kdskip;

// Occupancy of a procedural sparse volume under alpha-range 40:255, through
// the library's own classifier.
std::vector<std::uint8_t> occupancy(const Volume& v) {
    const detail::Classifier<std::uint8_t> c(TransferFunction::alpha_range(40, 255));
    std::vector<std::uint8_t> occ(static_cast<std::size_t>(v.voxel_count()));
    detail::classify_voxel_row(c, v.as<std::uint8_t>(), v.voxel_count(), occ.data());
    return occ;
}

const Volume& blobs(std::int64_t n) {
    static std::map<std::int64_t, Volume> cache;
    auto it = cache.find(n);
    if (it == cache.end()) it = cache.emplace(n, procedural::sparse_blobs({n, n, n})).first;
    return it->second;
}

void BM_ClassifyRow(benchmark::State& state) {
    const Volume& v = blobs(128);
    const detail::Classifier<std::uint8_t> c(TransferFunction::alpha_range(40, 255));
    std::vector<std::uint8_t> out(128 * 128);
    for (auto _ : state) {
        detail::classify_voxel_row(c, v.as<std::uint8_t>(), std::int64_t(out.size()), out.data());
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * std::int64_t(out.size()));
}
BENCHMARK(BM_ClassifyRow);

// One brick's partial SVT with 16-bit entries (the paper's per-brick table);
// arg: percent of occupied cells.
void BM_BrickSvt(benchmark::State& state) {
    std::mt19937 rng(1);
    std::bernoulli_distribution occupied(double(state.range(0)) / 100);
    std::vector<std::uint8_t> occ(detail::kBrickCells);
    for (auto& o : occ) o = occupied(rng);
    detail::SummedVolumeTable<std::uint16_t> svt;
    for (auto _ : state) {
        svt.build(occ.data(), detail::kBrick, detail::kBrick, detail::kBrick);
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * detail::kBrickCells);
}
BENCHMARK(BM_BrickSvt)->Arg(1)->Arg(50);

// Tight box of a random region by shrinking over a full 32-bit SVT of a
// sparse volume; arg: volume edge.
void BM_TightBoxQuery(benchmark::State& state) {
    const std::int64_t n = state.range(0);
    const auto occ = occupancy(blobs(n));
    detail::SummedVolumeTable<std::uint32_t> svt;
    svt.build(occ.data(), n, n, n);
    std::mt19937 rng(2);
    std::uniform_int_distribution<std::int32_t> coord(0, std::int32_t(n));
    std::vector<Box> regions(256);
    for (auto& r : regions)
        for (int a = 0; a < 3; ++a) {
            std::int32_t p = coord(rng), q = coord(rng);
            r.lo[a] = std::min(p, q), r.hi[a] = std::max(p, q) + 1;
            r.hi[a] = std::min<std::int32_t>(r.hi[a], std::int32_t(n));
        }
    std::size_t i = 0;
    for (auto _ : state) {
        Box t = detail::shrink_to_tight(regions[i++ % regions.size()], [&](const Box& b) { return svt.count(b); });
        benchmark::DoNotOptimize(t);
    }
}
BENCHMARK(BM_TightBoxQuery)->Arg(128)->Arg(256);

// The split sweep of a whole tree (every candidate plane of every node,
// spec section 3) with O(1) tight-box counts from a full SVT.
void BM_SplitSweep(benchmark::State& state) {
    const std::int64_t n = state.range(0);
    const auto occ = occupancy(blobs(n));
    detail::SummedVolumeTable<std::uint32_t> svt;
    svt.build(occ.data(), n, n, n);
    auto tight = [&](const Box& r) { return detail::shrink_to_tight(r, [&](const Box& b) { return svt.count(b); }); };
    std::size_t leaves = 0;
    for (auto _ : state) {
        Tree tree;
        detail::split_tree(tight, {n, n, n}, TreeParams{}, tree);
        leaves = tree.leaves.size();
        benchmark::DoNotOptimize(tree.nodes.data());
    }
    state.counters["leaves"] = double(leaves);
}
BENCHMARK(BM_SplitSweep)->Arg(128)->Arg(256)->Unit(benchmark::kMillisecond);

// A whole rebuild of every registered builder on 128^3 blobs, all cores;
// the builder's own phase times as counters (mean ms per rebuild).
void BM_Rebuild(benchmark::State& state, const std::string& name) {
    auto b = make_builder(name, default_threads());
    b->prepare(blobs(128), Mode::Voxel);
    const auto tf = TransferFunction::alpha_range(40, 255);
    double classify = 0, index = 0, split = 0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(b->build(tf));
        classify += b->last_times().classify, index += b->last_times().index, split += b->last_times().split;
    }
    const double n = double(state.iterations());
    state.counters["classify_ms"] = classify / n;
    state.counters["index_ms"] = index / n;
    state.counters["split_ms"] = split / n;
}

// What a TF edit costs the renderer before its next frame, per skip mode, on
// 256^3 blobs (or the 8-bit volume KDSKIP_MICRO_VOLUME names), all cores:
// set_transfer_function alternating between two TFs (so that every call
// classifies anew), as `kdskip view` does during a drag.
void BM_RendererRebuild(benchmark::State& state) {
    const Skip skip = Skip(state.range(0));
    static const Volume named = [] {
        const char* path = std::getenv("KDSKIP_MICRO_VOLUME");
        return path && *path ? load_volume(path) : Volume();
    }();
    Renderer r(named.empty() ? blobs(256) : named, skip, default_threads());
    const TransferFunction tfs[2] = {TransferFunction::alpha_range(40, 255), TransferFunction::alpha_range(41, 255)};
    int i = 0;
    for (auto _ : state) r.set_transfer_function(tfs[i++ & 1]);
    state.SetLabel(std::string(skip_name(skip)));
}
BENCHMARK(BM_RendererRebuild)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

const bool registered = [] {
    for (const auto& name : builder_names())
        benchmark::RegisterBenchmark(("BM_Rebuild/" + name).c_str(), BM_Rebuild, name)->Unit(benchmark::kMillisecond);
    return true;
}();

}  // namespace

BENCHMARK_MAIN();
