// SPDX-License-Identifier: Apache-2.0
// Multi-channel volumes: images equal to a plain per-voxel reference written
// here (every channel interpolated, extinctions added, colours weighted by
// extinction), every skip mode byte-identical to none, the structures
// following each channel's TF edits, one channel rendering as a volume does,
// and the channels' mismatches refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/render.hpp"
#include "render/view.hpp"
#include "render_cases.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

// A channel: blobs of its own (a different seed per channel), so channels
// overlap in places and not in others.
std::vector<Volume> blob_channels(int count, Dims d, ScalarType type = ScalarType::UInt8) {
    std::vector<Volume> channels;
    for (int c = 0; c < count; ++c) {
        Volume v = procedural::sparse_blobs(d, 40, std::uint32_t(17 + 7 * c));
        if (type != ScalarType::UInt8) v = procedural::random(d, type, 0.3, 0, 255, 0, std::uint32_t(3 + c), 0.0);
        channels.push_back(std::move(v));
    }
    return channels;
}

TransferFunction channel_tf(std::mt19937& rng, int channel) {
    std::uniform_real_distribution<double> u(0, 1);
    static const double tint[4][3] = {{0.1, 1, 0.2}, {1, 0.1, 0.9}, {0.1, 0.8, 1}, {1, 0.9, 0.1}};
    const double lo = 20 + 60 * u(rng), hi = std::min(255.0, lo + 60 + 100 * u(rng));
    const double* t = tint[channel % 4];
    return TransferFunction::from_points({{lo, 0}, {hi, 0.1 + 0.8 * u(rng)}},
                                         {{lo, t[0], t[1], t[2]}, {hi, 1, 1, 1}});
}

double trilinear(const Volume& v, const double p[3]) {
    const Dims& d = v.dims();
    std::int64_t c[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        const double x = std::clamp(p[a], 0.0, double(d[std::size_t(a)] - 1));
        c[a] = std::clamp<std::int64_t>(std::int64_t(std::floor(x)), 0, d[std::size_t(a)] - 2);
        f[a] = x - double(c[a]);
    }
    double sum = 0;
    for (int corner = 0; corner < 8; ++corner) {
        double w = 1;
        for (int a = 0; a < 3; ++a) w *= (corner >> a) & 1 ? f[a] : 1 - f[a];
        sum += w * v.value(c[0] + (corner & 1), c[1] + ((corner >> 1) & 1), c[2] + ((corner >> 2) & 1));
    }
    return sum;
}

// The plain reference of the model: at each sample every channel's value
// (trilinear), its opacity corrected for the step, its extinction
// -ln(1 - alpha); the sample's opacity 1 - prod(1 - alpha_c), its colour the
// channels' colours weighted by extinction.
Image reference_render(const std::vector<Volume>& channels, const std::vector<TransferFunction>& tfs,
                       const Camera& cam, const RenderOptions& o) {
    const Volume& v0 = channels.front();
    return reference_image(v0.dims(), v0.spacing(), cam, o, [&](const std::array<double, 3>& p) {
        double transmit = 1, extinction = 0;
        std::array<double, 3> mixed{0, 0, 0};
        for (std::size_t c = 0; c < channels.size(); ++c) {
            const double value = trilinear(channels[c], p.data());
            const double alpha = 1 - std::pow(1 - tfs[c].alpha(value), o.step);
            if (!(alpha > 0)) continue;
            const double sigma = -std::log1p(-std::min(alpha, 1 - 1e-7));
            const auto col = tfs[c].color(value);
            for (std::size_t k = 0; k < 3; ++k) mixed[k] += sigma * col[k];
            extinction += sigma;
            transmit *= 1 - alpha;
        }
        if (!(extinction > 0)) return ReferenceSample{};
        for (double& m : mixed) m /= extinction;
        return ReferenceSample{1 - transmit, mixed};
    });
}

TEST(RenderChannels, EqualsThePlainReferenceAndEveryModeEqualsNone) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0, 1);
    for (int count : {2, 3, 4}) {
        const auto channels = blob_channels(count, {29, 25, 21});
        std::vector<TransferFunction> tfs;
        for (int c = 0; c < count; ++c) tfs.push_back(channel_tf(rng, c));
        const Camera cam = view_camera(360 * u(rng), 160 * u(rng) - 80);
        const RenderOptions o = view_options(48, 40, 0.3 + 0.6 * u(rng));
        std::vector<Image> got;
        for (Skip s : kModes) {
            Renderer r(channels, s, 2);
            for (int c = 0; c < count; ++c) r.set_transfer_function(c, tfs[std::size_t(c)]);
            got.push_back(r.render(cam, o));
        }
        EXPECT_GT(lit_pixels(got[0]), std::size_t(o.width * o.height) / 20) << count << " channels: the test renders something";
        EXPECT_LE(pixels_off(got[0], reference_render(channels, tfs, cam, o), 2), std::size_t(o.width * o.height) / 100)
            << count << " channels";
        for (std::size_t m = 1; m < got.size(); ++m)
            EXPECT_EQ(got[m].rgba, got[0].rgba) << skip_name(kModes[m]) << " differs from none, " << count << " channels";
    }
}

TEST(RenderChannels, EveryTypeShadedAndNot) {
    std::mt19937 rng(3);
    for (ScalarType type : {ScalarType::UInt16, ScalarType::Int16, ScalarType::Float32, ScalarType::Int32}) {
        const auto channels = blob_channels(3, {17, 15, 13}, type);
        std::vector<TransferFunction> tfs;
        for (int c = 0; c < 3; ++c) tfs.push_back(channel_tf(rng, c));
        for (bool shading : {false, true}) {
            const RenderOptions o = view_options(32, 28, 0.5, shading);
            const Camera cam = view_camera(30, 20);
            std::vector<Image> got;
            for (Skip s : kModes) {
                Renderer r(channels, s, 2);
                for (int c = 0; c < 3; ++c) r.set_transfer_function(c, tfs[std::size_t(c)]);
                got.push_back(r.render(cam, o));
            }
            EXPECT_GT(lit_pixels(got[0]), std::size_t(o.width * o.height) / 20) << scalar_name(type);
            if (!shading)
                EXPECT_LE(pixels_off(got[0], reference_render(channels, tfs, cam, o), 2), std::size_t(o.width * o.height) / 100)
                    << scalar_name(type);
            for (std::size_t m = 1; m < got.size(); ++m)
                EXPECT_EQ(got[m].rgba, got[0].rgba) << skip_name(kModes[m]) << ", " << scalar_name(type) << (shading ? " shaded" : "");
        }
    }
}

TEST(RenderChannels, StructuresFollowEachChannelsEdits) {
    std::mt19937 rng(5);
    const auto channels = blob_channels(3, {33, 27, 23});
    std::vector<TransferFunction> tfs;
    for (int c = 0; c < 3; ++c) tfs.push_back(channel_tf(rng, c));
    std::vector<std::unique_ptr<Renderer>> renderers;
    for (Skip s : kModes) {
        renderers.push_back(std::make_unique<Renderer>(channels, s, 2));
        for (int c = 0; c < 3; ++c) renderers.back()->set_transfer_function(c, tfs[std::size_t(c)]);
    }
    const Camera cam = view_camera(60, 30);
    const RenderOptions o = view_options(40, 40);
    for (int step = 0; step < 10; ++step) {
        const int c = int(rng() % 3);
        tfs[std::size_t(c)] = step % 4 == 3 ? TransferFunction::alpha_range(300, 400) : channel_tf(rng, c);
        std::vector<Image> imgs;
        for (auto& r : renderers) {
            r->set_transfer_function(c, tfs[std::size_t(c)]);
            imgs.push_back(r->render(cam, o));
        }
        Renderer fresh(channels, Skip::Hybrid, 2);
        for (int k = 0; k < 3; ++k) fresh.set_transfer_function(k, tfs[std::size_t(k)]);
        EXPECT_EQ(fresh.render(cam, o).rgba, imgs[0].rgba) << "step " << step;
        for (std::size_t m = 1; m < imgs.size(); ++m)
            EXPECT_EQ(imgs[m].rgba, imgs[0].rgba) << skip_name(kModes[m]) << " step " << step;
        EXPECT_EQ(renderers[1]->tree().occupied, fresh.tree().occupied) << "step " << step;
    }
}

TEST(RenderChannels, OneVisibleChannelRendersAsThatVolume) {
    const auto channels = blob_channels(2, {25, 21, 19});
    const auto tf = TransferFunction::from_points({{60, 0}, {255, 0.6}}, {{60, 0.2, 0.9, 0.3}, {255, 1, 1, 1}});
    const Camera cam = view_camera(20, 10);
    const RenderOptions o = view_options(40, 36);
    Renderer both(channels, Skip::Hybrid, 2);
    both.set_transfer_function(0, tf);
    both.set_transfer_function(1, TransferFunction{});  // nothing visible
    Renderer alone(channels[0], Skip::Hybrid, 2);
    alone.set_transfer_function(tf);
    // (The mixing's (1 - transmittance) / extinction * extinction rounds
    // differently from alpha itself: within a unit.)
    EXPECT_EQ(pixels_off(both.render(cam, o), alone.render(cam, o), 1), 0u);
    // A "multi-channel" volume of one channel is that volume, byte for byte.
    Renderer one(std::vector<Volume>{channels[0]}, Skip::Hybrid, 2);
    one.set_transfer_function(tf);
    EXPECT_EQ(one.render(cam, o).rgba, alone.render(cam, o).rgba);
}

TEST(RenderChannels, RefusesChannelsThatDoNotMatch) {
    const Volume a = procedural::sparse_blobs({10, 10, 10}, 2, 1), b = procedural::sparse_blobs({10, 10, 11}, 2, 2);
    EXPECT_THROW(Renderer(std::vector<Volume>{a, b}, Skip::Hybrid, 1), Error);
    EXPECT_THROW(Renderer(std::vector<Volume>{a, a, a, a, a}, Skip::Hybrid, 1), Error);
    Renderer r(std::vector<Volume>{a, a}, Skip::Hybrid, 1);
    r.set_transfer_function(0, TransferFunction::alpha_range(10, 255));
    EXPECT_THROW(r.render(Camera{}, view_options(8, 8)), Error) << "channel 1 has no TF yet";
    EXPECT_THROW(r.set_transfer_function(2, TransferFunction{}), Error);
}

}  // namespace
}  // namespace kdskip
