// SPDX-License-Identifier: Apache-2.0
// Every builder against the brute-force reference: random volumes of every
// type with random TFs and parameters, procedural volumes with known trees,
// and the real volumes of ../shared/data.
#include <cmath>
#include <cstdlib>

#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

using testing::expect_invariants;
using testing::quick;  // KDSKIP_TEST_QUICK=1 (the sanitizer run) trims the largest cases

void expect_all_builders_match(const Volume& vol, const TransferFunction& tf, Mode mode, const TreeParams& params,
                               const Tree& expected, const std::string& what) {
    for (const auto& name : builder_names())
        for (int threads : {1, 2}) {
            auto b = make_builder(name, threads);
            b->prepare(vol, mode);
            Tree t = b->build(tf, params);
            ASSERT_EQ(t, expected) << name << " with " << threads << " threads differs from the reference on " << what;
            // A second build on the same preparation must give the same again.
            ASSERT_EQ(b->build(tf, params), expected) << name << " rebuild differs on " << what;
        }
}

struct TypeRange {
    ScalarType type;
    double lo, hi;
};

TEST(Builders, MatchReferenceOnRandomVolumes) {
    const TypeRange types[] = {{ScalarType::UInt8, 0, 255},     {ScalarType::Int8, -128, 127},
                               {ScalarType::UInt16, 0, 65535},  {ScalarType::UInt16, 0, 40},
                               {ScalarType::Int16, -1000, 1000}, {ScalarType::Int32, -100000, 100000},
                               {ScalarType::Float32, -1, 1},     {ScalarType::Float64, 0, 10}};
    std::mt19937 rng(20181);
    const int cases = quick() ? 120 : 400;
    for (int c = 0; c < cases; ++c) {
        std::uniform_int_distribution<int> small(1, 20), large(20, 70);
        const bool big = c % 8 == 7;  // now and then more than one brick per axis
        Dims dims{big ? large(rng) : small(rng), big ? large(rng) : small(rng), small(rng)};
        if (c % 16 == 5) dims[2] = large(rng);
        const TypeRange tr = types[std::size_t(c) % std::size(types)];
        std::uniform_real_distribution<double> u(0, 1);
        const double density = u(rng) * u(rng);
        const double nan_rate = (tr.type == ScalarType::Float32 || tr.type == ScalarType::Float64) ? 0.05 * u(rng) : 0;
        Volume vol = procedural::random(dims, tr.type, density, tr.lo, tr.hi, tr.lo, 1000 + c, nan_rate);
        TransferFunction tf = testing::random_tf(rng, tr.lo, tr.hi);
        TreeParams params = c % 3 == 0 ? TreeParams{} : testing::random_params(rng);
        for (Mode mode : {Mode::Voxel, Mode::Cell, Mode::Label}) {
            const auto occ = reference::occupancy(vol, tf, mode);
            const auto g = grid_dims(dims, mode);
            Tree expected = reference::build(occ, g, params);
            expect_invariants(expected, occ, params);
            const std::string what = "random case " + std::to_string(c) + " (" + std::string(scalar_name(tr.type)) +
                                     " " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                                     std::to_string(dims[2]) + ", " + std::string(mode_name(mode)) + ")";
            expect_all_builders_match(vol, tf, mode, params, expected, what);
            if (::testing::Test::HasFatalFailure()) return;
        }
    }
}

TEST(Builders, MatchReferenceOnWideAndTallVolumes) {
    // Rows of many 32-cell words, many blocks along y and z, and one volume
    // large enough (over 2^17 voxels) for fast to rebuild with all threads.
    std::mt19937 rng(77);
    const Dims shapes[] = {{2100, 3, 5}, {3, 300, 20}, {40, 9, 130}, {80, 60, 41}};
    for (std::size_t i = 0; i < std::size(shapes); ++i) {
        Volume vol = procedural::random(shapes[i], ScalarType::UInt8, 0.02, 0, 255, 0, 500 + std::uint32_t(i));
        const auto tf = TransferFunction::alpha_range(100, 255);
        for (Mode mode : {Mode::Voxel, Mode::Cell}) {
            const TreeParams params = testing::random_params(rng);
            const Tree expected = reference::build(vol, tf, mode, params);
            expect_all_builders_match(vol, tf, mode, params, expected, "shape " + std::to_string(i));
        }
    }
}

// Issue 12: on thin volumes the bricked builders (ser-split, par) cut the
// grid into 32^3-cell bricks along every axis, so a 1048576x1x1 volume held
// 32768 bricks of 32^3 cells (over 4 GB of tables for 1 MiB of voxels) and
// every count summed over thousands of bricks (18-26 s for 65536x1x1).
// Bricks now follow the grid's shape: the same trees, tables of a few
// bytes per voxel. (Before the fix this test needed gigabytes and minutes.)
TEST(Builders, ThinVolumesStaySmallAndMatch) {
    const Dims shapes[] = {{40000, 1, 1}, {1, 1, 40000}, {1, 30000, 1}, {20000, 2, 2},
                           {2, 2, 20000}, {700, 500, 1}, {3, 9000, 2}};
    std::uint32_t seed = 1200;
    for (const Dims& dims : shapes)
        for (Mode mode : {Mode::Voxel, Mode::Cell}) {
            const auto g = grid_dims(dims, mode);
            if (g[0] * g[1] * g[2] == 0) continue;  // a flat grid: nothing to index
            // Slabs of mostly visible voxels across every axis, so that
            // splits pay and the trees have many nodes.
            Volume vol = Volume::zeros(dims, ScalarType::UInt8);
            std::mt19937 rng(seed++);
            std::uint8_t* v = vol.mutable_as<std::uint8_t>();
            for (std::int64_t z = 0, i = 0; z < dims[2]; ++z)
                for (std::int64_t y = 0; y < dims[1]; ++y)
                    for (std::int64_t x = 0; x < dims[0]; ++x, ++i)
                        if ((x / 37 + y / 23 + z / 29) % 5 == 0 && rng() % 10 < 7) v[i] = 200;
            const auto tf = TransferFunction::alpha_range(128, 255);
            const TreeParams params{4, 1000, 1000};  // deep trees: small gains and leaves accepted
            const std::string what = std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                                     std::to_string(dims[2]) + " " + std::string(mode_name(mode));
            auto ser = make_builder("ser", 1);  // O(1) counts from one full table: the expected tree
            ser->prepare(vol, mode);
            const Tree expected = ser->build(tf, params);
            ASSERT_GT(expected.leaves.size(), 20u) << what;
            for (const char* name : {"ser-split", "par", "fast"}) {
                auto b = make_builder(name, 2);
                b->prepare(vol, mode);
                ASSERT_EQ(b->build(tf, params), expected) << name << " on " << what;
                // swizzled voxels, occupancy and a 16-bit table: 4 bytes per
                // cell, padding to a power of two on a short axis at most
                // doubling it per axis.
                EXPECT_LE(b->aux_bytes(), 32 * std::size_t(vol.voxel_count()) + (std::size_t(1) << 20))
                    << name << " on " << what;
            }
        }
}

// The fast builder keeps its bits and block states from one build to the
// next: prepared once, it must follow a TF dragged back and forth -- blocks
// turning empty, full and mixed again -- on volumes large enough for its
// parallel classification and its level-parallel split (over 2^20 cells in
// the root), and agree with the reference after every step.
TEST(Builders, FastFollowsAChangingTransferFunction) {
    std::mt19937 rng(314);
    struct Case {
        Volume vol;
        double lo, hi;
    };
    std::vector<Case> cases;
    cases.push_back({procedural::sparse_blobs({150, 120, 90}, 12, 5), 0, 255});
    cases.push_back({procedural::random({136, 100, 88}, ScalarType::Int16, 0.2, -1000, 1000, 0, 77), -1000, 1000});
    if (!quick()) cases.push_back({procedural::random({70, 64, 60}, ScalarType::Float32, 0.3, 0, 1, 0, 78, 0.01), 0, 1});
    for (const Case& c : cases)
        for (Mode mode : {Mode::Voxel, Mode::Cell})
            for (int threads : {1, 2}) {
                auto fast = make_builder("fast", threads);
                fast->prepare(c.vol, mode);
                const double span = c.hi - c.lo;
                std::vector<TransferFunction> tfs = {
                    TransferFunction::alpha_range(c.lo + 0.3 * span, c.hi), TransferFunction::alpha_range(c.lo + 0.32 * span, c.hi),
                    TransferFunction::alpha_range(c.hi + 1, c.hi + 2),  // nothing visible
                    TransferFunction::alpha_range(c.lo - 1, c.hi + 1),  // everything
                    TransferFunction::alpha_range(c.lo + 0.3 * span, c.hi), TransferFunction::alpha_range(c.lo, c.lo + 0.1 * span)};
                for (int k = 0; k < (quick() ? 2 : 4); ++k) tfs.push_back(testing::random_tf(rng, c.lo, c.hi));
                for (std::size_t i = 0; i < tfs.size(); ++i) {
                    const Tree expected = reference::build(c.vol, tfs[i], mode, TreeParams{});
                    ASSERT_EQ(fast->build(tfs[i], TreeParams{}), expected)
                        << scalar_name(c.vol.type()) << " " << mode_name(mode) << ", " << threads << " threads, TF step " << i;
                }
            }
}

// Issue 3's memory bound: at most 0.25 bytes per voxel plus a small
// per-block overhead, for every scalar type and both modes.
TEST(Builders, FastAuxiliaryMemoryStaysUnderAQuarterBytePerVoxel) {
    for (ScalarType type : {ScalarType::UInt8, ScalarType::Int16, ScalarType::Float32, ScalarType::Float64})
        for (Mode mode : {Mode::Voxel, Mode::Cell, Mode::Label}) {
            Volume vol = procedural::random({256, 128, 96}, type, 0.3, 0, 100, 0, 9);
            auto b = make_builder("fast", 2);
            b->prepare(vol, mode);
            b->build(TransferFunction::alpha_range(50, 100));
            const double per_voxel = double(b->aux_bytes()) / double(vol.voxel_count());
            EXPECT_LE(per_voxel, 0.25) << scalar_name(type) << " " << mode_name(mode);
            auto par = make_builder("par", 1);
            par->prepare(vol, mode);
            EXPECT_GT(double(par->aux_bytes()) / double(vol.voxel_count()), 2.0) << "par holds more than 2 bytes/voxel";
        }
}

TEST(Builders, EmptyVolumeHasNoNodes) {
    Volume vol = Volume::zeros({40, 33, 20}, ScalarType::UInt8);
    const auto tf = TransferFunction::alpha_range(1, 255);
    for (Mode mode : {Mode::Voxel, Mode::Cell}) {
        Tree expected;
        expected.grid_dims = grid_dims(vol.dims(), mode);
        expect_all_builders_match(vol, tf, mode, {}, expected, "an empty volume");
    }
}

TEST(Builders, FullVolumeIsOneLeaf) {
    Volume vol = Volume::zeros({37, 70, 5}, ScalarType::Int16);
    const auto tf = TransferFunction::alpha_range(-1, 1);
    for (Mode mode : {Mode::Voxel, Mode::Cell}) {
        Tree expected;
        expected.grid_dims = grid_dims(vol.dims(), mode);
        const Box all{{0, 0, 0}, {std::int32_t(expected.grid_dims[0]), std::int32_t(expected.grid_dims[1]),
                                  std::int32_t(expected.grid_dims[2])}};
        expected.occupied = all.volume();
        expected.nodes = {Node{all}};
        expected.leaves = {all};
        expect_all_builders_match(vol, tf, mode, {}, expected, "a full volume");
    }
}

TEST(Builders, TwoCornerVoxelsGiveTwoLeavesSplitAtTheFirstPlane) {
    Volume vol = Volume::zeros({64, 64, 64}, ScalarType::UInt8);
    auto* v = vol.mutable_as<std::uint8_t>();
    v[0] = 100;
    v[64 * 64 * 64 - 1] = 100;
    Tree expected;
    expected.grid_dims = {64, 64, 64};
    expected.occupied = 2;
    const Box root{{0, 0, 0}, {64, 64, 64}}, a{{0, 0, 0}, {1, 1, 1}}, b{{63, 63, 63}, {64, 64, 64}};
    // Every plane x = 4, 8, ..., 60 costs 2; among equal costs the smallest wins.
    expected.nodes = {Node{root, 0, 4, {1, 2}}, Node{a}, Node{b}};
    expected.leaves = {a, b};
    expect_all_builders_match(vol, TransferFunction::alpha_range(50, 255), Mode::Voxel, {}, expected,
                              "two corner voxels");
}

TEST(Builders, CellModeSeesTheEightCellsAroundOneVoxel) {
    Volume vol = Volume::zeros({20, 20, 20}, ScalarType::UInt8);
    vol.mutable_as<std::uint8_t>()[(5 * 20 + 5) * 20 + 5] = 200;
    const Box cells{{4, 4, 4}, {6, 6, 6}};
    Tree expected;
    expected.grid_dims = {19, 19, 19};
    expected.occupied = 8;
    expected.nodes = {Node{cells}};
    expected.leaves = {cells};
    expect_all_builders_match(vol, TransferFunction::alpha_range(150, 255), Mode::Cell, {}, expected, "one voxel");
}

TEST(Builders, CellModeSeesValuesBetweenIntegers) {
    // Visible only on (10.2, 10.8): no uint8 voxel is visible, but a cell
    // spanning 10 and 11 interpolates through the visible band.
    Volume vol = Volume::zeros({8, 8, 8}, ScalarType::UInt8);
    auto* v = vol.mutable_as<std::uint8_t>();
    for (int i = 0; i < 512; ++i) v[i] = 10;
    v[(3 * 8 + 3) * 8 + 3] = 11;
    const auto tf = TransferFunction::from_points({{10.2, 0}, {10.5, 1}, {10.8, 0}});
    Tree none;
    none.grid_dims = {8, 8, 8};
    expect_all_builders_match(vol, tf, Mode::Voxel, {}, none, "a band between integers (voxel mode)");
    const Box cells{{2, 2, 2}, {4, 4, 4}};
    Tree expected;
    expected.grid_dims = {7, 7, 7};
    expected.occupied = 8;
    expected.nodes = {Node{cells}};
    expected.leaves = {cells};
    expect_all_builders_match(vol, tf, Mode::Cell, {}, expected, "a band between integers (cell mode)");
}

TEST(Builders, NaNsAreNeverVisible) {
    Volume vol = procedural::random({30, 30, 30}, ScalarType::Float32, 1.0, 0, 1, 0, 7, 0.0);
    auto* v = vol.mutable_as<float>();
    for (std::int64_t i = 0; i < vol.voxel_count(); ++i) v[i] = std::nanf("");
    v[(10 * 30 + 10) * 30 + 10] = 0.5f;
    // A TF visible everywhere, even at -inf and +inf: NaN still is not.
    const auto tf = TransferFunction::from_points({{0, 1}});
    for (Mode mode : {Mode::Voxel, Mode::Cell}) {
        const auto occ = reference::occupancy(vol, tf, mode);
        Tree expected = reference::build(occ, grid_dims(vol.dims(), mode), {});
        EXPECT_EQ(expected.occupied, mode == Mode::Voxel ? 1 : 8);
        expect_all_builders_match(vol, tf, mode, {}, expected, "NaN volume");
    }
}

TEST(Builders, DegenerateDimsInCellModeGiveAnEmptyTree) {
    Volume vol = Volume::zeros({16, 1, 16}, ScalarType::UInt8);
    Tree expected;
    expected.grid_dims = {15, 0, 15};
    expect_all_builders_match(vol, TransferFunction::alpha_range(0, 255), Mode::Cell, {}, expected, "a flat volume");
}

TEST(Builders, RejectBadParameters) {
    auto b = make_builder("par", 1);
    Volume vol = Volume::zeros({4, 4, 4}, ScalarType::UInt8);
    b->prepare(vol, Mode::Voxel);
    const auto tf = TransferFunction::alpha_range(0, 1);
    EXPECT_THROW(b->build(tf, {0, 10, 20}), Error);
    EXPECT_THROW(b->build(tf, {4, 0, 20}), Error);
    EXPECT_THROW(b->build(tf, {4, 10, -3}), Error);
    EXPECT_THROW(make_builder("nope", 1), Error);
    EXPECT_THROW(make_builder("ser", 0), Error);
    auto fresh = make_builder("ser", 1);
    EXPECT_THROW(fresh->build(tf, {}), Error);
}

// ------------------------------------------------------------ real volumes

class RealVolume : public ::testing::TestWithParam<std::string> {};

// Three TFs per volume from its value range: a wide alpha range, a ramp with
// a zero stretch and a narrow band.
std::vector<TransferFunction> tfs_for(const Volume& vol) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::int64_t i = 0; i < vol.voxel_count(); i += 7) {
        double x = vol.value(i % vol.dims()[0], (i / vol.dims()[0]) % vol.dims()[1], i / (vol.dims()[0] * vol.dims()[1]));
        lo = std::min(lo, x);
        hi = std::max(hi, x);
    }
    const double w = hi - lo;
    return {TransferFunction::alpha_range(lo + 0.25 * w, hi),
            TransferFunction::from_points({{lo + 0.1 * w, 0}, {lo + 0.4 * w, 0.6}, {lo + 0.6 * w, 0}, {lo + 0.8 * w, 1}}),
            TransferFunction::alpha_range(lo + 0.5 * w, lo + 0.55 * w)};
}

TEST_P(RealVolume, BuildersMatchReference) {
    const auto path = testing::shared_data() / GetParam();
    KDSKIP_NEED_DATA(path);
    const Volume vol = load_volume(path);
    if (quick() && vol.voxel_count() > (1 << 22)) GTEST_SKIP() << "large volume skipped in the quick (sanitizer) run";
    std::mt19937 rng(std::hash<std::string>{}(GetParam()) & 0xffff);
    const auto tfs = tfs_for(vol);
    for (std::size_t t = 0; t < tfs.size(); ++t)
        for (Mode mode : {Mode::Voxel, Mode::Cell}) {
            const TreeParams params = t == 1 ? testing::random_params(rng) : TreeParams{};
            const auto occ = reference::occupancy(vol, tfs[t], mode);
            const Tree expected = reference::build(occ, grid_dims(vol.dims(), mode), params);
            if (vol.voxel_count() <= (1 << 21)) expect_invariants(expected, occ, params);
            const std::string what = GetParam() + " TF " + std::to_string(t) + " " + std::string(mode_name(mode));
            for (const auto& name : builder_names()) {
                auto b = make_builder(name, 2);
                b->prepare(vol, mode);
                ASSERT_EQ(b->build(tfs[t], params), expected) << name << " differs from the reference on " << what;
            }
        }
}

std::vector<std::string> real_volume_names() {
    std::vector<std::string> names;
    for (const auto& p : testing::real_volumes()) names.push_back(p.filename().string());
    if (names.empty()) names.push_back("absent.raw");  // a skipped test says the folder is missing
    return names;
}

INSTANTIATE_TEST_SUITE_P(SharedData, RealVolume, ::testing::ValuesIn(real_volume_names()),
                         [](const auto& info) {
                             std::string n = info.param.substr(0, info.param.find('_'));
                             for (char& ch : n)
                                 if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                             return n;
                         });

}  // namespace
}  // namespace kdskip
