// SPDX-License-Identifier: Apache-2.0
// Label mode (docs/kdtree-spec.md, extension): a cell is occupied iff one of
// its 8 corner voxels is visible. Every builder against the reference on
// random label volumes, on label volumes made from the real ones, and -- the
// fast builder's per-block label sets -- over sequences of label toggles,
// with its bits checked cell by cell.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>

#include "builders/fast.hpp"
#include "kdskip/io.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

using testing::quick;

// The TF of a label table: a spike of opacity at each visible id, zero
// elsewhere, so exactly the ids of `visible` are visible voxels.
TransferFunction label_tf(const std::set<std::int64_t>& visible) {
    std::vector<OpacityPoint> points;
    for (const std::int64_t id : visible) {
        points.push_back({double(id) - 0.25, 0});
        points.push_back({double(id), 1});
        points.push_back({double(id) + 0.25, 0});
    }
    if (points.empty()) points.push_back({0, 0});
    return TransferFunction::from_points(points);
}

// The label-mode occupancy by its definition, written out here: a cell with
// a corner whose label is in `visible`.
std::vector<std::uint8_t> corner_occupancy(const Volume& vol, const std::set<std::int64_t>& visible) {
    const auto g = grid_dims(vol.dims(), Mode::Label);
    std::vector<std::uint8_t> occ(std::size_t(g[0] * g[1] * g[2]), 0);
    for (std::int64_t z = 0; z < g[2]; ++z)
        for (std::int64_t y = 0; y < g[1]; ++y)
            for (std::int64_t x = 0; x < g[0]; ++x)
                for (int c = 0; c < 8; ++c) {
                    const double v = vol.value(x + (c & 1), y + ((c >> 1) & 1), z + (c >> 2));
                    if (!std::isnan(v) && visible.count(std::int64_t(v))) occ[std::size_t((z * g[1] + y) * g[0] + x)] = 1;
                }
    return occ;
}

// A label volume: background `background`, and `blobs` balls of random ids
// from `ids` (later balls over earlier ones), so that blocks hold one label,
// a few, or many.
template <class T>
Volume blob_volume(const Dims& dims, const std::vector<std::int64_t>& ids, std::int64_t background, int blobs,
                   std::mt19937& rng) {
    Volume vol = Volume::zeros(dims, scalar_type_of<T>());
    T* v = vol.mutable_as<T>();
    std::fill(v, v + vol.voxel_count(), T(background));
    std::uniform_real_distribution<double> u(0, 1);
    for (int b = 0; b < blobs; ++b) {
        const double cx = u(rng) * double(dims[0]), cy = u(rng) * double(dims[1]), cz = u(rng) * double(dims[2]);
        const double r = 0.5 + u(rng) * 0.3 * double(std::max({dims[0], dims[1], dims[2]}));
        const T id = T(ids[std::size_t(u(rng) * double(ids.size())) % ids.size()]);
        for (std::int64_t z = 0; z < dims[2]; ++z)
            for (std::int64_t y = 0; y < dims[1]; ++y)
                for (std::int64_t x = 0; x < dims[0]; ++x)
                    if (std::hypot(double(x) - cx, double(y) - cy, double(z) - cz) < r)
                        v[(z * dims[1] + y) * dims[0] + x] = id;
    }
    // A sprinkle of single voxels of random ids too.
    for (std::int64_t i = 0; i < vol.voxel_count() / 50; ++i)
        v[std::int64_t(u(rng) * double(vol.voxel_count())) % vol.voxel_count()] =
            T(ids[std::size_t(u(rng) * double(ids.size())) % ids.size()]);
    return vol;
}

// The distinct labels of a volume.
std::set<std::int64_t> labels_of(const Volume& vol) {
    std::set<std::int64_t> out;
    const auto& d = vol.dims();
    for (std::int64_t z = 0; z < d[2]; ++z)
        for (std::int64_t y = 0; y < d[1]; ++y)
            for (std::int64_t x = 0; x < d[0]; ++x) out.insert(std::int64_t(vol.value(x, y, z)));
    return out;
}

void expect_every_builder_matches(const Volume& vol, const TransferFunction& tf, const TreeParams& params,
                                  const std::string& what) {
    const Tree expected = reference::build(vol, tf, Mode::Label, params);
    for (const auto& name : builder_names())
        for (int threads : {1, 2}) {
            auto b = make_builder(name, threads);
            b->prepare(vol, Mode::Label);
            ASSERT_EQ(b->build(tf, params), expected) << name << " with " << threads << " threads on " << what;
            ASSERT_EQ(b->build(tf, params), expected) << name << " rebuild on " << what;
        }
}

// The fast builder's bits, cell by cell, against an occupancy grid.
void expect_bits(const detail::CellBitsView& bits, const std::vector<std::uint8_t>& occ, const std::string& what) {
    const auto& g = bits.grid;
    for (std::int64_t z = 0; z < g[2]; ++z)
        for (std::int64_t y = 0; y < g[1]; ++y)
            for (std::int64_t x = 0; x < g[0]; ++x)
                ASSERT_EQ(bits.occupied(x, y, z), occ[std::size_t((z * g[1] + y) * g[0] + x)] != 0)
                    << "cell " << x << "," << y << "," << z << " on " << what;
}

// Does block b (of 32x4x4 cells, with the voxels of its cells' corners) hold
// label id?
bool block_holds(const Volume& vol, const ClassifiedBlocks& blocks, std::size_t b, std::int64_t id) {
    const auto& n = blocks.blocks;
    const std::int64_t bx = std::int64_t(b) % n[0], by = (std::int64_t(b) / n[0]) % n[1], bz = std::int64_t(b) / (n[0] * n[1]);
    const auto& d = vol.dims();
    const auto& e = blocks.block_cells;
    for (std::int64_t z = bz * e[2]; z <= std::min(d[2] - 1, (bz + 1) * e[2]); ++z)
        for (std::int64_t y = by * e[1]; y <= std::min(d[1] - 1, (by + 1) * e[1]); ++y)
            for (std::int64_t x = bx * e[0]; x <= std::min(d[0] - 1, (bx + 1) * e[0]); ++x)
                if (std::int64_t(vol.value(x, y, z)) == id) return true;
    return false;
}

struct LabelType {
    ScalarType type;
    std::vector<std::int64_t> ids;  // the labels the volumes draw from
    std::int64_t background;
};

std::vector<LabelType> label_types() {
    return {{ScalarType::UInt8, {0, 1, 2, 3, 7, 200, 255}, 0},
            {ScalarType::Int8, {-128, -3, 0, 5, 127}, 0},
            {ScalarType::UInt16, {0, 2, 41, 1000, 14175, 65535}, 0},
            {ScalarType::Int16, {-32768, -7, 0, 3, 300, 32767}, 3},
            {ScalarType::Int32, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}, 0},
            {ScalarType::Int32, {-70000, 5, 100000}, 5},
            // A span over kMaxLabelSpan: the fast builder's exact slower path.
            {ScalarType::Int32, {-2000000000, 0, 7, 2000000000}, 0}};
}

Volume blob_volume_of(const LabelType& lt, const Dims& dims, int blobs, std::mt19937& rng) {
    switch (lt.type) {
        case ScalarType::UInt8: return blob_volume<std::uint8_t>(dims, lt.ids, lt.background, blobs, rng);
        case ScalarType::Int8: return blob_volume<std::int8_t>(dims, lt.ids, lt.background, blobs, rng);
        case ScalarType::UInt16: return blob_volume<std::uint16_t>(dims, lt.ids, lt.background, blobs, rng);
        case ScalarType::Int16: return blob_volume<std::int16_t>(dims, lt.ids, lt.background, blobs, rng);
        default: return blob_volume<std::int32_t>(dims, lt.ids, lt.background, blobs, rng);
    }
}

TEST(LabelMode, EveryBuilderMatchesTheReferenceOnRandomLabelVolumes) {
    std::mt19937 rng(28);
    const auto types = label_types();
    const int cases = quick() ? 40 : 120;
    for (int c = 0; c < cases; ++c) {
        std::uniform_int_distribution<int> small(1, 12), large(20, 70);
        Dims dims{c % 5 == 4 ? large(rng) : small(rng), small(rng), c % 7 == 3 ? large(rng) : small(rng)};
        if (c % 11 == 6) dims[std::size_t(c) % 3] = 1;  // a flat volume: no cells
        const LabelType& lt = types[std::size_t(c) % types.size()];
        const Volume vol = blob_volume_of(lt, dims, 1 + c % 6, rng);
        const std::set<std::int64_t> present = labels_of(vol);
        std::set<std::int64_t> some;
        for (const std::int64_t id : present)
            if (rng() % 3 == 0) some.insert(id);
        const std::set<std::int64_t> one{*std::next(present.begin(), std::ptrdiff_t(rng() % present.size()))};
        const TreeParams params = c % 3 == 0 ? TreeParams{} : testing::random_params(rng);
        const std::string what = "case " + std::to_string(c) + " (" + std::string(scalar_name(lt.type)) + " " +
                                 std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) + ")";
        for (const auto& visible : {present, std::set<std::int64_t>{}, one, some}) {
            expect_every_builder_matches(vol, label_tf(visible), params, what);
            if (HasFatalFailure()) return;
        }
        // An ordinary TF on a label volume: ranges of labels, partly visible.
        expect_every_builder_matches(vol, testing::random_tf(rng, double(lt.ids.front()), double(lt.ids.back())), params,
                                     what + ", random TF");
        if (HasFatalFailure()) return;
    }
}

TEST(LabelMode, FloatLabelVolumesWithNaNsMatchTheReference) {
    std::mt19937 rng(29);
    for (int c = 0; c < 12; ++c) {
        const Dims dims{int(rng() % 40) + 2, int(rng() % 9) + 2, int(rng() % 9) + 2};
        Volume vol = procedural::random(dims, c % 2 ? ScalarType::Float32 : ScalarType::Float64, 0.5, 0, 6, 0,
                                        90 + std::uint32_t(c), 0.1);
        std::set<std::int64_t> visible{int(rng() % 6)};
        expect_every_builder_matches(vol, label_tf(visible), TreeParams{}, "float case " + std::to_string(c));
        expect_every_builder_matches(vol, testing::random_tf(rng, 0, 6), TreeParams{}, "float case " + std::to_string(c));
        if (HasFatalFailure()) return;
    }
}

// Labels 1 and 3 touch; 2 is nowhere. Cell mode would see 2 between them,
// label mode must not.
TEST(LabelMode, NoPhantomShellBetweenTouchingLabels) {
    const Dims dims{37, 9, 6};
    Volume vol = Volume::zeros(dims, ScalarType::UInt8);
    std::uint8_t* v = vol.mutable_as<std::uint8_t>();
    for (std::int64_t i = 0; i < vol.voxel_count(); ++i) v[i] = (i % dims[0]) < 20 ? 1 : 3;
    for (const auto& name : builder_names()) {
        auto b = make_builder(name, 2);
        b->prepare(vol, Mode::Label);
        const Tree none = b->build(label_tf({2}), TreeParams{});
        EXPECT_EQ(none.occupied, 0) << name;
        EXPECT_TRUE(none.nodes.empty()) << name;
        // Only 1 visible: the cells with a corner 1 (x < 20), nothing else.
        const Tree ones = b->build(label_tf({1}), TreeParams{});
        EXPECT_EQ(ones.occupied, 20 * (dims[1] - 1) * (dims[2] - 1)) << name;
        ASSERT_FALSE(ones.nodes.empty()) << name;
        EXPECT_EQ(ones.nodes[0].box, (Box{{0, 0, 0}, {20, std::int32_t(dims[1] - 1), std::int32_t(dims[2] - 1)}})) << name;
    }
    auto cell = make_builder("fast", 1);
    cell->prepare(vol, Mode::Cell);
    EXPECT_GT(cell->build(label_tf({2}), TreeParams{}).occupied, 0) << "cell mode sees the 2 between 1 and 3";
}

// The fast builder prepared once, labels toggled one after another (on, then
// off again): each tree equal to a fresh reference's, and its bits (through
// classify + tree_from_bits too) equal to the definition's occupancy.
TEST(LabelMode, FastFollowsLabelTogglesExactly) {
    std::mt19937 rng(30);
    const Dims shapes[] = {{70, 21, 13}, {33, 5, 5}, {100, 30, 30}, {9, 70, 7}};
    const auto types = label_types();
    for (std::size_t s = 0; s < std::size(shapes); ++s) {
        const LabelType& lt = types[(s * 2) % types.size()];
        const Volume vol = blob_volume_of(lt, shapes[s], 12, rng);
        const std::set<std::int64_t> present = labels_of(vol);
        const bool with_sets = lt.ids.back() - lt.ids.front() < detail::BlockLabels::kMaxLabelSpan;
        for (int threads : {1, 2}) {
            auto fast = make_builder("fast", threads);
            fast->prepare(vol, Mode::Label);
            detail::CellOccupancy* occupancy = fast->cell_occupancy();
            ASSERT_NE(occupancy, nullptr);
            std::set<std::int64_t> visible;
            const TreeParams params = testing::random_params(rng);
            std::vector<std::int64_t> order(present.begin(), present.end());
            std::shuffle(order.begin(), order.end(), rng);
            for (int pass = 0; pass < 2; ++pass)
                for (const std::int64_t id : order) {
                    if (pass == 0) visible.insert(id); else visible.erase(id);
                    const TransferFunction tf = label_tf(visible);
                    const std::string what = "shape " + std::to_string(s) + ", " + std::to_string(threads) +
                                             " threads, toggled " + std::to_string(id) + " pass " + std::to_string(pass);
                    const auto occ = corner_occupancy(vol, visible);
                    const Tree expected = reference::build(occ, grid_dims(vol.dims(), Mode::Label), params);
                    EXPECT_EQ(reference::occupancy(vol, tf, Mode::Label), occ) << what;
                    if (id % 2 == 0) {
                        ASSERT_EQ(fast->build(tf, params), expected) << what;
                    } else {
                        ASSERT_EQ(occupancy->classify(tf), expected.occupied) << what;
                        ASSERT_EQ(occupancy->tree_from_bits(tf, params), expected) << what;
                    }
                    expect_bits(occupancy->cell_bits(), occ, what);
                    // With label sets (a span of labels the fast builder
                    // keeps sets for), after the first classify (which reads
                    // every mixed block), only blocks that hold the toggled
                    // label read voxels, and the same TF again reads none.
                    if (!with_sets) continue;
                    const auto read = fast->classified_blocks();
                    ASSERT_TRUE(read.has_value());
                    const bool first = pass == 0 && id == order.front();
                    for (std::size_t b = 0; b < read->classified.size(); ++b)
                        if (read->classified[b] && !first) ASSERT_TRUE(block_holds(vol, *read, b, id)) << what << ", block " << b;
                    fast->build(tf, params);
                    const auto again = fast->classified_blocks()->classified;
                    EXPECT_EQ(std::count(again.begin(), again.end(), 1), 0) << what << ": the same TF again reads voxels";
                    if (HasFatalFailure()) return;
                }
        }
    }
}

// Real volumes quantised into label volumes: value / 4 (64 classes) and
// value / 40 (a few large classes), a few classes visible at a time.
TEST(LabelMode, LabelVolumesFromRealVolumesMatchTheReference) {
    int tested = 0;
    for (const auto& path : testing::real_volumes()) {
        if (!std::filesystem::exists(path)) continue;
        const Volume real = load_volume(path);
        if (real.type() != ScalarType::UInt8 || real.voxel_count() > (quick() ? 150000 : 400000)) continue;
        for (const int step : {4, 40}) {
            Volume labels = Volume::zeros(real.dims(), ScalarType::UInt8);
            const std::uint8_t* in = real.as<std::uint8_t>();
            std::uint8_t* out = labels.mutable_as<std::uint8_t>();
            for (std::int64_t i = 0; i < real.voxel_count(); ++i) out[i] = std::uint8_t(in[i] / step);
            const std::string what = path.filename().string() + " / " + std::to_string(step);
            auto fast = make_builder("fast", 2);
            fast->prepare(labels, Mode::Label);
            // Toggles through a few classes, then a TF of every third class.
            std::set<std::int64_t> visible;
            for (const std::int64_t id : {1, 5, 2, 9, 5, 1}) {
                if (!visible.insert(id).second) visible.erase(id);
                const TransferFunction tf = label_tf(visible);
                ASSERT_EQ(fast->build(tf, TreeParams{}), reference::build(labels, tf, Mode::Label, TreeParams{}))
                    << what << " toggled " << id;
            }
            std::set<std::int64_t> thirds;
            for (std::int64_t id = 0; id < 256 / step; id += 3) thirds.insert(id);
            expect_every_builder_matches(labels, label_tf(thirds), TreeParams{}, what);
            if (HasFatalFailure()) return;
        }
        ++tested;
    }
    if (tested == 0) KDSKIP_SKIP_NO_DATA("no small uint8 volume in " << testing::shared_data());
}

// A segmentation's label sets (8 bytes of offsets a block, 4 per label of a
// block) stay under a quarter byte per voxel; a scan in label mode drops
// them (Builders.FastAuxiliaryMemoryStaysUnderAQuarterBytePerVoxel).
TEST(LabelMode, FastLabelSetsStaySmall) {
    std::mt19937 rng(32);
    std::vector<std::int64_t> ids(200);
    for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = std::int64_t(i);
    const Volume vol = blob_volume<std::uint16_t>({128, 96, 64}, ids, 0, 60, rng);
    auto voxel = make_builder("fast", 2), label = make_builder("fast", 2);
    voxel->prepare(vol, Mode::Cell);
    label->prepare(vol, Mode::Label);
    const double extra = double(label->aux_bytes()) - double(voxel->aux_bytes());
    EXPECT_GT(extra, 0) << "label mode keeps label sets for a label volume";
    EXPECT_LE(extra / double(vol.voxel_count()), 0.25) << "label sets per voxel";
}

TEST(LabelMode, TreesRoundTripThroughTreeFiles) {
    std::mt19937 rng(31);
    const Volume vol = blob_volume<std::uint16_t>({40, 30, 20}, {0, 4, 9, 600}, 0, 8, rng);
    auto fast = make_builder("fast", 2);
    fast->prepare(vol, Mode::Label);
    const Tree t = fast->build(label_tf({4, 600}), TreeParams{});
    ASSERT_FALSE(t.nodes.empty());
    const auto bytes = t.to_bytes();
    EXPECT_EQ(std::uint8_t(bytes[20]), 2) << "the mode byte of label mode (docs/tree-format.md)";
    const auto path = std::filesystem::temp_directory_path() / ("kdskip_label_" + std::to_string(::getpid()) + ".kdt");
    t.save(path, true);
    const Tree back = Tree::load(path);
    std::filesystem::remove(path);
    EXPECT_EQ(back, t);
    EXPECT_EQ(back.built_with.mode, Mode::Label);
    EXPECT_EQ(back.grid_dims, t.grid_dims);
    EXPECT_EQ(back.to_bytes(), bytes);
}

}  // namespace
}  // namespace kdskip
