// SPDX-License-Identifier: Apache-2.0
// What a TF edit of one channel of a 3-channel 512x512x100 uint16 volume
// costs: the union's bits (ChannelOccupancy::classify: the channel's
// changed blocks and their OR), the tree from them on top, against
// classifying that channel alone and all three from scratch (a FastBuilder
// per channel; the OR of the three grids not counted). Two scenes:
// procedural microscopy-like blobs, and three z-shifted crops of vs_t1_mr
// (0..1826, noise straddling the TF everywhere: fast's slowest kind of
// volume). Channel 1's opacity point is dragged 3 values a frame, or two
// TFs alternate; every frame runs every variant once, side by side;
// medians over the frames.
//
//   build/bench/kdskip_channels [vs_t1_mr_512x512x120_uint16.raw] [frames] [threads]
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "builders/fast.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "occupancy/channel_occupancy.hpp"
#include "tools/report.hpp"
#include "util/timer.hpp"

using namespace kdskip;

namespace {

// Channel 1's TF: a ramp whose lower opacity point sits at `x` (the point
// dragged), opaque from x + span up to `top`.
TransferFunction ramp_at(double x, double span, double top) {
    return TransferFunction::from_points({{x, 0.0}, {x + span, 0.5}, {top, 0.5}});
}

// Channel c of three: procedural::sparse_blobs (uint8, soft spheres on a
// faint noise floor) as 16-bit camera counts, 100 + 16 v.
Volume microscopy_channel(const Dims& dims, int c) {
    const Volume blobs = procedural::sparse_blobs(dims, 60, std::uint32_t(100 + c));
    std::vector<std::byte> bytes(std::size_t(blobs.voxel_count()) * 2);
    auto* out = reinterpret_cast<std::uint16_t*>(bytes.data());
    for (std::int64_t i = 0; i < blobs.voxel_count(); ++i) out[i] = std::uint16_t(100 + 16 * blobs.as<std::uint8_t>()[i]);
    return Volume(dims, ScalarType::UInt16, std::move(bytes));
}

struct Scene {
    const char* name;
    std::vector<Volume> channels;          // 3
    std::vector<TransferFunction> fixed;   // channels 0 and 2's TFs (1's is dragged)
    double drag_lo, drag_hi, span, top;    // the dragged point's range; the ramp
};

// Every frame: channel 1's TF moved, then each variant once, side by side.
void run(const Scene& scene, int frames, int threads) {
    const auto& ch = scene.channels;
    auto o = detail::make_channel_occupancy({&ch[0], &ch[1], &ch[2]}, Mode::Cell, threads);
    std::vector<std::unique_ptr<detail::FastBuilder>> alone;  // one per channel: the per-channel baselines
    for (const Volume& v : ch) {
        alone.push_back(std::make_unique<detail::FastBuilder>(threads));
        alone.back()->prepare(v, Mode::Cell);
    }
    const auto tf_of = [&](int c, double x) { return c == 1 ? ramp_at(x, scene.span, scene.top) : scene.fixed[std::size_t(c)]; };
    for (int c = 0; c < 3; ++c) o->classify(c, tf_of(c, scene.drag_lo));
    std::printf("%s: 3 channels %lldx%lldx%lld uint16, %d threads, %d frames, aux %.1f MiB\n", scene.name,
                (long long)ch[0].dims()[0], (long long)ch[0].dims()[1], (long long)ch[0].dims()[2], threads, frames,
                double(o->aux_bytes()) / (1 << 20));
    for (const char* scenario : {"drag", "alternate", "window"}) {
        std::vector<double> update, classify, merge, tree, one, all;
        const std::string name = scenario;
        const int steps = int((scene.drag_hi - scene.drag_lo) / 3);
        for (int i = 0; i < frames; ++i) {
            // drag: the ramp's lower point 3 values a frame, back and forth;
            // alternate: two TFs 5 apart (as `kdskip build --alternate`);
            // window: the upper end of a window [drag_lo, x] dragged, x from
            // drag_hi on (its lower end's blocks stay as they are).
            const int k = i % (2 * steps);
            const double back_and_forth = 3 * (k < steps ? k : 2 * steps - k);
            const TransferFunction tf = name == "drag"        ? tf_of(1, scene.drag_lo + back_and_forth)
                                        : name == "alternate" ? tf_of(1, scene.drag_lo + 5 * (i & 1))
                                                              : TransferFunction::alpha_range(scene.drag_lo, scene.drag_hi + back_and_forth);
            Stopwatch watch;
            o->classify(1, tf);
            update.push_back(watch.lap());
            classify.push_back(o->last_times().classify);
            merge.push_back(o->last_times().index);
            o->tree_from_bits({});
            tree.push_back(watch.lap());
            alone[1]->classify(tf);
            one.push_back(watch.lap());
            for (int c = 0; c < 3; ++c) alone[std::size_t(c)]->classify(c == 1 ? tf : scene.fixed[std::size_t(c)]);
            all.push_back(watch.lap());
        }
        std::printf("  %-9s  union bits %.3f ms (channel %.3f + union %.3f), tree from bits +%.3f ms | "
                    "that channel alone %.3f ms | all 3 channels %.3f ms\n",
                    scenario, report::median(update), report::median(classify), report::median(merge),
                    report::median(tree), report::median(one), report::median(all));
    }
}

}  // namespace

int main(int argc, char** argv) {
    const std::string path = argc > 1 ? argv[1] : KDSKIP_DATA_DIR_DEFAULT "/vs_t1_mr_512x512x120_uint16.raw";
    const int frames = argc > 2 ? std::atoi(argv[2]) : 200;
    const int threads = argc > 3 ? std::atoi(argv[3]) : 2;
    try {
        const Dims dims{512, 512, 100};
        Scene blobs{"microscopy-like blobs", {}, {TransferFunction::alpha_range(400, 4200), {}, TransferFunction::alpha_range(900, 4200)},
                    300, 900, 200, 4200};
        for (int c = 0; c < 3; ++c) blobs.channels.push_back(microscopy_channel(dims, c));
        run(blobs, frames, threads);
        const Volume mr = load_volume(path);
        if (mr.dims() != Dims{512, 512, 120} || mr.type() != ScalarType::UInt16)
            throw Error(path + ": expected vs_t1_mr, 512x512x120 uint16");
        // Three z-shifted crops (z 0-99, 10-109, 20-119), viewed in place.
        Scene shifted{"vs_t1_mr z-shifted crops", {},
                      {TransferFunction::from_points({{250, 0}, {400, 0.3}, {1826, 0.3}}), {}, TransferFunction::alpha_range(1100, 1826)},
                      300, 900, 60, 1826};
        for (int c = 0; c < 3; ++c)
            shifted.channels.push_back(Volume::view(mr.as<std::uint16_t>() + 10 * c * dims[0] * dims[1], dims, ScalarType::UInt16));
        run(shifted, frames, threads);
    } catch (const Error& e) {
        std::fprintf(stderr, "kdskip_channels: %s\n", e.what());
        return 1;
    }
    return 0;
}
