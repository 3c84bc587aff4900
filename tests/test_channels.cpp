// SPDX-License-Identifier: Apache-2.0
// Multi-channel volumes (issue 28): the union occupancy (a cell occupied if
// any channel's TF makes it so) against the OR of per-channel reference
// occupancies and its tree against reference::build of that union, over
// sequences of per-channel TF edits; load_channels on files with a channel
// axis; check_channels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <random>

#include "builders/fast.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/reference.hpp"
#include "occupancy/channel_occupancy.hpp"
#include "test_util.hpp"
#include "tiff_writer.hpp"

namespace kdskip {
namespace {

using testing::error_of;

// The OR of the reference occupancies of every channel under its TF.
std::vector<std::uint8_t> union_occupancy(const std::vector<Volume>& channels, const std::vector<TransferFunction>& tfs,
                                          Mode mode) {
    std::vector<std::uint8_t> out;
    for (std::size_t c = 0; c < channels.size(); ++c) {
        const auto occ = reference::occupancy(channels[c], tfs[c], mode);
        if (out.empty()) out.assign(occ.size(), 0);
        for (std::size_t i = 0; i < occ.size(); ++i) out[i] |= occ[i];
    }
    return out;
}

// Every bit of the union as the reference says, every block's non-zero mask
// bit set exactly when the block holds an occupied cell, and the count; then
// the tree, node for node.
void expect_union(detail::ChannelOccupancy& o, std::int64_t occupied, const std::vector<std::uint8_t>& want,
                  const std::array<std::int64_t, 3>& g, const TreeParams& params) {
    const detail::CellBitsView bits = o.cell_bits();
    ASSERT_EQ(bits.grid, g);
    std::int64_t wrong_bits = 0, wrong_masks = 0, count = 0;
    for (std::int64_t bz = 0; bz < bits.blocks[2]; ++bz)
        for (std::int64_t by = 0; by < bits.blocks[1]; ++by)
            for (std::int64_t bx = 0; bx < bits.blocks[0]; ++bx) {
                bool any = false;
                for (std::int64_t z = bz * 4; z < std::min(g[2], bz * 4 + 4); ++z)
                    for (std::int64_t y = by * 4; y < std::min(g[1], by * 4 + 4); ++y)
                        for (std::int64_t x = bx * 32; x < std::min(g[0], bx * 32 + 32); ++x) {
                            const bool on = want[std::size_t((z * g[1] + y) * g[0] + x)] != 0;
                            wrong_bits += bits.occupied(x, y, z) != on;
                            any |= on;
                            count += on;
                        }
                wrong_masks += bits.block_nonzero(bx, by, bz) != any;
            }
    EXPECT_EQ(wrong_bits, 0);
    EXPECT_EQ(wrong_masks, 0);
    EXPECT_EQ(occupied, count);
    const Tree tree = o.tree_from_bits(params);
    EXPECT_EQ(tree, reference::build(want, g, params));
}

const ScalarType kAllTypes[] = {ScalarType::UInt8, ScalarType::Int8,    ScalarType::UInt16, ScalarType::Int16,
                                ScalarType::Int32, ScalarType::Float32, ScalarType::Float64};

TEST(Channels, UnionIsTheOrOfEveryChannelsReferenceOverRandomEdits) {
    std::mt19937 rng(28);
    std::int64_t steps = 0, occupied = 0, cells = 0;
    for (const ScalarType type : kAllTypes)
        for (int n = 2; n <= kMaxChannels; ++n)
            for (const Mode mode : {Mode::Cell, Mode::Voxel}) {
                SCOPED_TRACE(std::string(scalar_name(type)) + ", " + std::to_string(n) + " channels, " +
                             std::string(mode_name(mode)));
                // Odd dims: partial blocks on every axis, two block columns along x.
                const Dims dims{45 + int(type) % 3, 11 + n, 9};
                const bool is_float = type == ScalarType::Float32 || type == ScalarType::Float64;
                std::vector<Volume> channels;
                for (int c = 0; c < n; ++c)
                    channels.push_back(procedural::random(dims, type, 0.2 + 0.2 * c, 0, 100, 0, std::uint32_t(rng()),
                                                          is_float ? 0.01 : 0.0));
                std::vector<const Volume*> pointers;
                for (const Volume& v : channels) pointers.push_back(&v);
                const auto o = detail::make_channel_occupancy(pointers, mode, 2);
                ASSERT_EQ(o->channels(), n);
                const auto g = grid_dims(dims, mode);
                std::vector<TransferFunction> tfs(static_cast<std::size_t>(n));  // (nothing visible: unclassified)
                // Every channel once in order, then edits of channels in random order.
                for (int step = 0; step < n + 10; ++step) {
                    const int c = step < n ? step : int(rng() % unsigned(n));
                    tfs[std::size_t(c)] = testing::random_tf(rng, -5, 105);
                    const std::int64_t got = o->classify(c, tfs[std::size_t(c)]);
                    const auto want = union_occupancy(channels, tfs, mode);
                    SCOPED_TRACE("step " + std::to_string(step) + ", channel " + std::to_string(c));
                    expect_union(*o, got, want, g, testing::random_params(rng));
                    if (::testing::Test::HasFailure()) return;
                    ++steps;
                    occupied += got;
                    cells += std::int64_t(want.size());
                }
            }
    EXPECT_GT(steps, 0);
    EXPECT_GT(occupied, cells / 20);  // neither all empty nor all full
    EXPECT_LT(occupied, cells - cells / 20);
}

// A TF drag: one opacity point of one channel moved by a value per step, the
// way the union's block-by-block update is meant to be used.
TEST(Channels, DraggingOneChannelsPointKeepsTheUnionExact) {
    const Dims dims{70, 21, 13};
    std::vector<Volume> channels;
    for (int c = 0; c < 3; ++c) channels.push_back(procedural::random(dims, ScalarType::UInt16, 0.5, 0, 200, 0, 7u + c));
    const auto o = detail::make_channel_occupancy({&channels[0], &channels[1], &channels[2]}, Mode::Cell, 2);
    std::vector<TransferFunction> tfs = {TransferFunction::alpha_range(150, 200), TransferFunction::alpha_range(190, 200),
                                         TransferFunction::alpha_range(100, 120)};
    for (int c = 0; c < 3; ++c) o->classify(c, tfs[std::size_t(c)]);
    for (int x = 60; x < 200; x += 7) {
        tfs[1] = TransferFunction::from_points({{double(x), 0.0}, {double(x) + 3, 0.8}, {200, 0.8}});
        const std::int64_t got = o->classify(1, tfs[1]);
        SCOPED_TRACE("point at " + std::to_string(x));
        expect_union(*o, got, union_occupancy(channels, tfs, Mode::Cell), grid_dims(dims, Mode::Cell), {});
        if (::testing::Test::HasFailure()) return;
    }
}

// Edits that keep the TF's number of visible intervals (those a channel
// reclassifies incrementally, only the blocks whose range holds a value
// where the bounds moved): one end of one of two windows moved a little at
// a time, to fractional positions too (slivers between two integers), for
// every type and both modes.
TEST(Channels, MovingOneEndOfTwoWindowsReclassifiesExactly) {
    std::mt19937 rng(11);
    for (const ScalarType type : kAllTypes)
        for (const Mode mode : {Mode::Cell, Mode::Voxel}) {
            SCOPED_TRACE(std::string(scalar_name(type)) + ", " + std::string(mode_name(mode)));
            const Dims dims{39, 10, 9};
            const bool is_float = type == ScalarType::Float32 || type == ScalarType::Float64;
            std::vector<Volume> channels;
            for (int c = 0; c < 2; ++c)
                channels.push_back(procedural::random(dims, type, 0.7, 0, 100, 0, std::uint32_t(rng()), is_float ? 0.01 : 0.0));
            const auto o = detail::make_channel_occupancy({&channels[0], &channels[1]}, mode, 2);
            std::vector<double> ends{10, 30, 60, 80};  // channel 1's windows [ends 0, 1] and [ends 2, 3]
            const auto windows = [&] {
                return TransferFunction::from_points({{ends[0], 0}, {ends[0], 1}, {ends[1], 1}, {ends[1], 0},
                                                      {ends[2], 0}, {ends[2], 1}, {ends[3], 1}, {ends[3], 0}});
            };
            std::vector<TransferFunction> tfs = {TransferFunction::alpha_range(45, 55), windows()};
            o->classify(0, tfs[0]);
            o->classify(1, tfs[1]);
            std::uniform_real_distribution<double> move(-4, 4);
            for (int step = 0; step < 16; ++step) {
                const std::size_t e = rng() % 4;
                const double lo = e == 0 ? -5 : ends[e - 1] + 0.25, hi = e == 3 ? 105 : ends[e + 1] - 0.25;
                ends[e] = std::clamp(ends[e] + (step % 3 ? std::round(move(rng)) : move(rng)), lo, hi);
                tfs[1] = windows();
                const std::int64_t got = o->classify(1, tfs[1]);
                SCOPED_TRACE("step " + std::to_string(step));
                expect_union(*o, got, union_occupancy(channels, tfs, mode), grid_dims(dims, mode), {});
                if (::testing::Test::HasFailure()) return;
            }
        }
}

TEST(Channels, EmptyAndUnclassifiedChannelsAddNothing) {
    const Dims dims{40, 9, 7};
    std::vector<Volume> channels;
    for (int c = 0; c < 3; ++c) channels.push_back(procedural::random(dims, ScalarType::UInt8, 0.3, 1, 255, 0, 40u + c));
    const auto o = detail::make_channel_occupancy({&channels[0], &channels[1], &channels[2]}, Mode::Cell, 1);
    const auto g = grid_dims(dims, Mode::Cell);
    // Only channel 2 classified: the union is its occupancy alone.
    const auto tf = TransferFunction::alpha_range(100, 255);
    const std::int64_t alone = o->classify(2, tf);
    const auto want = reference::occupancy(channels[2], tf, Mode::Cell);
    expect_union(*o, alone, want, g, {});
    // Channel 0 classified empty (nothing visible), then everything empty.
    EXPECT_EQ(o->classify(0, TransferFunction()), alone);
    expect_union(*o, alone, want, g, {});
    EXPECT_EQ(o->classify(2, TransferFunction::alpha_range(300, 400)), 0);
    expect_union(*o, 0, std::vector<std::uint8_t>(want.size(), 0), g, {});
    EXPECT_TRUE(o->tree_from_bits({}).empty());
    // A volume one voxel thin has no cells at all.
    const Volume thin = procedural::random({1, 6, 5}, ScalarType::UInt8, 1, 1, 255, 0, 2);
    const auto none = detail::make_channel_occupancy({&thin, &thin}, Mode::Cell, 2);
    EXPECT_EQ(none->classify(1, tf), 0);
    const Tree empty = none->tree_from_bits({});
    EXPECT_TRUE(empty.empty());
    EXPECT_EQ(empty.grid_dims, (std::array<std::int64_t, 3>{0, 5, 4}));
}

TEST(Channels, IdenticalChannelsGiveTheOneChannelsBitsAndTree) {
    const Dims dims{50, 17, 11};
    const Volume v = procedural::sparse_blobs(dims, 6, 3);
    detail::FastBuilder one(2);
    one.prepare(v, Mode::Cell);
    const auto o = detail::make_channel_occupancy({&v, &v, &v, &v}, Mode::Cell, 2);
    std::mt19937 rng(5);
    for (int step = 0; step < 6; ++step) {
        const TransferFunction tf = testing::random_tf(rng, 0, 255);
        for (int c = 0; c < 4; ++c) o->classify(c, tf);  // every channel alike
        const std::int64_t want = one.classify(tf);
        const TreeParams params = testing::random_params(rng);
        EXPECT_EQ(o->classify(step % 4, tf), want);
        EXPECT_EQ(o->tree_from_bits(params), one.tree_from_bits(tf, params));
        const auto a = o->cell_bits(), b = one.cell_bits();
        ASSERT_EQ(a.blocks, b.blocks);
        EXPECT_EQ(std::memcmp(a.rows, b.rows, std::size_t(a.blocks[0] * a.blocks[1] * a.blocks[2]) * 64), 0);
    }
    EXPECT_GT(o->aux_bytes(), one.aux_bytes() * 4);  // four channels' state and the union's
}

TEST(Channels, MismatchedChannelsAndBadArgumentsAreOneLineErrors) {
    const Volume a = procedural::random({8, 8, 8}, ScalarType::UInt8, 0.5, 0, 9, 0, 1);
    const Volume taller = procedural::random({8, 9, 8}, ScalarType::UInt8, 0.5, 0, 9, 0, 1);
    const Volume wider = procedural::random({8, 8, 8}, ScalarType::UInt16, 0.5, 0, 9, 0, 1);
    Volume spaced = procedural::random({8, 8, 8}, ScalarType::UInt8, 0.5, 0, 9, 0, 1);
    spaced.set_spacing({1, 1, 2.5});
    EXPECT_EQ(error_of([&] { check_channels(std::vector<const Volume*>{&a, &a, &taller}); }),
              "channels: channel 2 is 8x9x8 uint8, channel 0 8x8x8 uint8");
    EXPECT_EQ(error_of([&] { check_channels(std::vector<const Volume*>{&a, &wider}); }),
              "channels: channel 1 is 8x8x8 uint16, channel 0 8x8x8 uint8");
    EXPECT_EQ(error_of([&] { check_channels(std::vector<const Volume*>{&a, &spaced}); }),
              "channels: channel 1 has spacing 1 1 2.5, channel 0 1 1 1");
    EXPECT_EQ(error_of([&] { check_channels(std::vector<const Volume*>{&a, &a, &a, &a, &a}); }),
              "channels: 5 channels, more than kdskip's 4");
    EXPECT_EQ(error_of([&] { check_channels(std::vector<Volume>{}); }), "channels: no channels");
    EXPECT_EQ(error_of([&] { check_channels(std::vector<Volume>{a, a, a, a}); }), "(no error)");
    EXPECT_EQ(error_of([&] { detail::make_channel_occupancy({&a, &taller}, Mode::Cell, 1); }),
              "channels: channel 1 is 8x9x8 uint8, channel 0 8x8x8 uint8");
    EXPECT_EQ(error_of([&] { detail::make_channel_occupancy({&a}, Mode::Cell, 0); }).find("threads"), 0u);
    EXPECT_EQ(error_of([&] { detail::make_channel_occupancy({&a, &a}, Mode::Label, 1); }),
              "channels: label mode is not supported (cell or voxel)");
    const auto o = detail::make_channel_occupancy({&a, &a}, Mode::Voxel, 1);
    EXPECT_EQ(error_of([&] { o->classify(2, TransferFunction()); }), "channels: channel 2 of 2 (0 to 1)");
}

class LoadChannels : public testing::TempDirTest {};

// uint16 values 3, 10, 17, ...: every element of a file tells where it lay.
std::vector<std::uint16_t> counting(std::size_t n) {
    std::vector<std::uint16_t> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = std::uint16_t(i * 7 + 3);
    return v;
}

TEST_F(LoadChannels, NrrdWithAChannelAxisGivesEveryChannelOrThoseAsked) {
    // Channels fastest (interleaved): element c + 3 * (x + 6 * (y + 5 * z)).
    const Dims dims{6, 5, 4};
    const auto all = counting(3 * 6 * 5 * 4);
    std::string file = "NRRD0004\ntype: uint16\ndimension: 4\nsizes: 3 6 5 4\nkinds: vector domain domain domain\n"
                       "spacings: nan 0.5 0.5 2\nendian: little\nencoding: raw\n\n";
    for (const std::uint16_t x : all) file += char(x & 0xff), file += char(x >> 8);
    const std::string p = write("three.nrrd", file);
    const auto expect_channel = [&](const Volume& v, std::int64_t c) {
        ASSERT_EQ(v.dims(), dims);
        ASSERT_EQ(v.type(), ScalarType::UInt16);
        EXPECT_EQ(v.spacing(), (std::array<double, 3>{0.5, 0.5, 2}));
        std::int64_t wrong = 0;
        for (std::int64_t i = 0; i < v.voxel_count(); ++i) wrong += v.as<std::uint16_t>()[i] != all[std::size_t(c + 3 * i)];
        EXPECT_EQ(wrong, 0) << "channel " << c;
    };
    const std::vector<Volume> every = load_channels(p);
    ASSERT_EQ(every.size(), 3u);
    for (std::int64_t c = 0; c < 3; ++c) expect_channel(every[std::size_t(c)], c);
    const std::vector<Volume> two = load_channels(p, {}, {2, 0});
    ASSERT_EQ(two.size(), 2u);
    expect_channel(two[0], 2);
    expect_channel(two[1], 0);
    check_channels(every);  // (loaded from one file: alike)

    const auto expect_error = [&](const std::string& want, const std::function<void()>& f) {
        const std::string e = error_of(f);
        EXPECT_NE(e.find(want), std::string::npos) << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    };
    expect_error(p + ": channel 5 of 3 (0 to 2) (axes z 4, y 5, x 6, c 3, slowest first)",
                 [&] { load_channels(p, {}, {0, 5}); });
    expect_error(p + ": channel -1 of 3", [&] { load_channels(p, {}, {-1}); });
    expect_error(p + ": channel 1 asked for twice", [&] { load_channels(p, {}, {1, 0, 1}); });
    expect_error(p + ": 3 channels needs", [&] { load_channels(p, LoadOptions{.max_memory = 400}); });
    // A raw file: one volume, and no channels to pick.
    const std::string raw = blobs({8, 7, 6}, 2, 1);
    ASSERT_EQ(load_channels(raw).size(), 1u);
    EXPECT_EQ(load_channels(raw)[0].dims(), (Dims{8, 7, 6}));
    expect_error(raw + ": raw volume without a channel axis: no channels to pick (axes z 6, y 7, x 8, slowest first)",
                 [&] { load_channels(raw, {}, {0}); });
    // Five channels: more than kMaxChannels, unless at most four are picked.
    std::string five = "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 2 2 2 5\nkinds: domain domain domain list\n"
                       "encoding: raw\n\n" + std::string(40, '\x07');
    const std::string p5 = write("five.nrrd", five);
    expect_error(p5 + ": 5 channels, more than kdskip's 4: pick at most 4", [&] { load_channels(p5); });
    EXPECT_EQ(load_channels(p5, {}, {4, 3, 2, 1}).size(), 4u);
}

TEST_F(LoadChannels, ImageJHyperstackGivesItsChannelsPages) {
    // 12 pages of 6 x 5, ImageJ's order: c fastest, then z.
    const Volume pages = testing::full_range_volume(ScalarType::UInt16, {6, 5, 12});
    testing::write_tiff(dir_ / "cells.tif", pages, 0, 12, {},
                        "ImageJ=1.53t\nimages=12\nchannels=3\nslices=4\nhyperstack=true\nunit=micron\nspacing=1.5\n");
    const std::vector<Volume> channels = load_channels(dir_ / "cells.tif");
    ASSERT_EQ(channels.size(), 3u);
    check_channels(channels);
    for (std::size_t c = 0; c < 3; ++c) {
        ASSERT_EQ(channels[c].dims(), (Dims{6, 5, 4}));
        EXPECT_EQ(channels[c].spacing()[2], 1.5);
        for (std::size_t z = 0; z < 4; ++z)
            EXPECT_EQ(std::memcmp(channels[c].as<std::uint16_t>() + z * 30, pages.as<std::uint16_t>() + (z * 3 + c) * 30, 60),
                      0) << "channel " << c << ", slice " << z;
    }
    // They make a union whose bits are the OR of each one's.
    const auto o = detail::make_channel_occupancy({&channels[0], &channels[1], &channels[2]}, Mode::Cell, 1);
    std::vector<TransferFunction> tfs;
    for (int c = 0; c < 3; ++c) {
        tfs.push_back(TransferFunction::alpha_range(10000.0 * c, 10000.0 * c + 15000));
        o->classify(c, tfs.back());
    }
    const auto want = union_occupancy(channels, tfs, Mode::Cell);
    expect_union(*o, o->classify(0, tfs[0]), want, grid_dims(channels[0].dims(), Mode::Cell), {});
}

}  // namespace
}  // namespace kdskip
