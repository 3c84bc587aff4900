// SPDX-License-Identifier: Apache-2.0
// Tree files (docs/tree-format.md): the node layout and the one definition of
// a leaf, trees that load back equal, node for node, for every builder and
// mode, one clear error for each way a file can be broken, and the CLI's
// `build --save` and `info` on tree files.
#include <zlib.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <random>

#include "test_util.hpp"

namespace kdskip {
namespace {

using testing::CliRun;
using testing::run_cli;

using Bytes = std::vector<std::byte>;

// --- little-endian access to a file's bytes, written from the doc's table,
// not from TreeFileHeader, so that the layout is checked independently.
template <class T>
T get(const Bytes& b, std::size_t offset) {
    T v{};
    std::memcpy(&v, b.data() + offset, sizeof v);  // the tests run on little-endian hosts
    return v;
}
template <class T>
void put(Bytes& b, std::size_t offset, T v) {
    std::memcpy(b.data() + offset, &v, sizeof v);
}
std::uint32_t crc(const Bytes& b, std::size_t offset, std::size_t size) {
    return std::uint32_t(crc32_z(0, reinterpret_cast<const Bytef*>(b.data() + offset), size));
}
// Recomputes both checksums, so that a deliberate edit reaches the checks
// behind them.
void reseal(Bytes& b) {
    if (b.size() >= 160) put<std::uint32_t>(b, 36, crc(b, 160, b.size() - 160));
    put<std::uint32_t>(b, 156, crc(b, 0, 156));
}

// Runs `f` and returns the kdskip::Error message it throws ("" if none).
template <class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

void expect_same(const Tree& got, const Tree& want, const std::string& what) {
    EXPECT_EQ(got, want) << what;
    EXPECT_EQ(got.built_with, want.built_with) << what;
    EXPECT_EQ(got.nodes.size(), want.nodes.size()) << what;
}

// A tree of a few dozen nodes from a random volume: the corruption tests edit it.
Tree sample_tree() {
    Volume vol = procedural::sparse_blobs({40, 36, 30}, 8, 4);
    auto b = make_builder("fast", 1);
    b->prepare(vol, Mode::Voxel);
    Tree t = b->build(TransferFunction::alpha_range(40, 255), TreeParams{2, 200, 20});
    EXPECT_GT(t.nodes.size(), 20u);
    return t;
}

TEST(TreeLayout, NodeBytesAreTheDocumentedRecord) {
    Node n{Box{{1, 2, 3}, {4, 5, 6}}, 2, 5, {7, -1}};
    std::int32_t words[10];
    std::memcpy(words, &n, sizeof n);
    const std::int32_t want[10] = {1, 2, 3, 4, 5, 6, 2, 5, 7, -1};
    for (int i = 0; i < 10; ++i) EXPECT_EQ(words[i], want[i]) << "word " << i;
    EXPECT_TRUE(Node{}.is_leaf());
    EXPECT_FALSE(n.is_leaf());
}

// The one definition of a leaf (axis < 0) is the spec's (no children), for
// every builder and the reference; leaves are derived from the nodes; and
// Builder::build says what the tree was built from.
TEST(TreeLayout, EveryBuilderEmitsLeavesAsAxisMinusOneWithoutChildren) {
    std::mt19937 rng(10);
    for (int c = 0; c < (testing::quick() ? 6 : 16); ++c) {
        const Dims dims{12 + c, 20 - c / 2, 9 + 2 * c};
        Volume vol = procedural::random(dims, ScalarType::Int16, 0.2, -100, 100, 0, 300 + std::uint32_t(c));
        const TransferFunction tf = testing::random_tf(rng, -100, 100);
        const TreeParams params = testing::random_params(rng);
        for (Mode mode : {Mode::Voxel, Mode::Cell}) {
            std::vector<Tree> trees{reference::build(vol, tf, mode, params)};
            for (const auto& name : builder_names()) {
                auto b = make_builder(name, 2);
                b->prepare(vol, mode);
                trees.push_back(b->build(tf, params));
            }
            for (const Tree& t : trees) {
                for (const Node& n : t.nodes) {
                    const bool childless = n.child[0] < 0 && n.child[1] < 0;
                    ASSERT_EQ(n.is_leaf(), childless) << "case " << c;
                    if (n.is_leaf()) {
                        EXPECT_EQ(n.axis, -1);
                        EXPECT_EQ(n.split, 0);
                    }
                }
                Tree derived = t;
                derived.derive_leaves();
                EXPECT_EQ(derived.leaves, t.leaves);
                EXPECT_NO_THROW(t.check());
                EXPECT_EQ(t.built_with.mode, mode);
                EXPECT_EQ(t.built_with.params, params);
                EXPECT_EQ(t.built_with.tf_hash, tf.visible_set_hash());
                EXPECT_EQ(t.built_with.volume_dims, dims);
                EXPECT_EQ(t.built_with.volume_type, ScalarType::Int16);
            }
        }
    }
}

TEST(TreeLayout, DepthCountsNodesOnTheLongestPath) {
    Tree t;
    EXPECT_EQ(t.depth(), 0);
    t.grid_dims = {64, 64, 64};
    const Box root{{0, 0, 0}, {64, 64, 64}}, a{{0, 0, 0}, {1, 1, 1}}, b{{63, 63, 63}, {64, 64, 64}};
    t.nodes = {Node{a}};
    EXPECT_EQ(t.depth(), 1);
    t.nodes = {Node{root, 0, 4, {1, 2}}, Node{a}, Node{b}};
    EXPECT_EQ(t.depth(), 2);
}

TEST(TransferFunctionHash, DependsOnTheVisibleSetOnly) {
    const auto a = TransferFunction::from_points({{10, 0}, {20, 0.5}, {30, 0}});
    const auto same_set = TransferFunction::from_points({{10, 0}, {20, 1.0}, {30, 0}}, {{0, 1, 0, 0}});
    const auto wider = TransferFunction::from_points({{10, 0}, {20, 0.5}, {31, 0}});
    EXPECT_EQ(a.visible_set_hash(), same_set.visible_set_hash());
    EXPECT_NE(a.visible_set_hash(), wider.visible_set_hash());
    // [lo, hi] closed (alpha range) differs from the open interval of points.
    EXPECT_NE(TransferFunction::alpha_range(10, 30).visible_set_hash(), a.visible_set_hash());
    EXPECT_EQ(TransferFunction::alpha_range(-0.0, 1).visible_set_hash(), TransferFunction::alpha_range(0.0, 1).visible_set_hash());
    EXPECT_NE(TransferFunction().visible_set_hash(), 0u);
}

// ---------------------------------------------------------------- round trips

class TreeFile : public testing::TempDirTest {
protected:
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    Bytes read_bytes(const std::string& p) const {
        std::ifstream in(p, std::ios::binary);
        std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        Bytes b(s.size());
        std::memcpy(b.data(), s.data(), s.size());
        return b;
    }
    std::string write_bytes(const std::string& name, const Bytes& b) const {
        std::ofstream(dir_ / name, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
        return path(name);
    }
    // Tree::load's message on these bytes, written to a file.
    std::string load_error(const Bytes& b) const {
        const std::string p = write_bytes("broken.kdt", b);
        return error_of([&] { Tree::load(p); });
    }
};

TEST_F(TreeFile, RandomTreesOfEveryBuilderAndModeLoadBackEqual) {
    std::mt19937 rng(2024);
    const ScalarType types[] = {ScalarType::UInt8, ScalarType::UInt16, ScalarType::Float32, ScalarType::Int8};
    int nonempty = 0;
    for (int c = 0; c < (testing::quick() ? 8 : 24); ++c) {
        std::uniform_int_distribution<int> extent(1, 40);
        const Dims dims{extent(rng), extent(rng), extent(rng)};
        const ScalarType type = types[std::size_t(c) % std::size(types)];
        Volume vol = procedural::random(dims, type, 0.3 * (c % 4), 0, 100, 0, 700 + std::uint32_t(c));
        const TransferFunction tf = testing::random_tf(rng, 0, 100);
        const TreeParams params = c % 3 ? testing::random_params(rng) : TreeParams{};
        for (Mode mode : {Mode::Voxel, Mode::Cell, Mode::Label})
            for (const auto& name : builder_names()) {
                auto b = make_builder(name, 2);
                b->prepare(vol, mode);
                const Tree t = b->build(tf, params);
                nonempty += !t.empty();
                const std::string what = name + " " + std::string(mode_name(mode)) + " case " + std::to_string(c);
                const Bytes bytes = t.to_bytes();
                ASSERT_EQ(bytes.size(), 160 + 40 * t.nodes.size()) << what;
                expect_same(Tree::from_bytes(bytes), t, what);
                const std::string p = path("t.kdt");
                t.save(p, true);
                EXPECT_EQ(read_bytes(p), bytes) << what;
                expect_same(Tree::load(p), t, what);
            }
    }
    EXPECT_GT(nonempty, 10) << "the cases must hold real trees";
}

TEST_F(TreeFile, EmptyTreesAndSingleLeavesLoadBackEqual) {
    const auto tf = TransferFunction::alpha_range(50, 60);
    std::vector<std::pair<std::string, Volume>> cases;
    cases.emplace_back("nothing visible", Volume::zeros({9, 8, 7}, ScalarType::UInt8));
    Volume one = Volume::zeros({9, 8, 7}, ScalarType::UInt8);
    one.mutable_as<std::uint8_t>()[100] = 55;
    cases.emplace_back("one voxel", std::move(one));
    Volume full = Volume::zeros({5, 6, 7}, ScalarType::UInt8);
    for (int i = 0; i < 5 * 6 * 7; ++i) full.mutable_as<std::uint8_t>()[i] = 55;
    cases.emplace_back("all visible", std::move(full));
    cases.emplace_back("a flat volume (empty grid in cell mode)", Volume::zeros({6, 1, 4}, ScalarType::UInt8));
    for (const auto& [what, vol] : cases)
        for (Mode mode : {Mode::Voxel, Mode::Cell}) {
            auto b = make_builder("fast", 1);
            b->prepare(vol, mode);
            const Tree t = b->build(tf);
            EXPECT_LE(t.nodes.size(), 1u) << what;
            const std::string p = path("t.kdt");
            t.save(p, true);
            expect_same(Tree::load(p), t, what + " " + std::string(mode_name(mode)));
        }
    // A tree made by hand, with nothing known of its volume or TF.
    Tree bare;
    bare.grid_dims = {4, 4, 4};
    bare.occupied = 3;
    bare.nodes = {Node{Box{{1, 1, 1}, {2, 2, 4}}}};
    bare.derive_leaves();
    const Tree back = Tree::from_bytes(bare.to_bytes());
    expect_same(back, bare, "a bare tree");
    EXPECT_FALSE(back.built_with.volume_type.has_value());
}

TEST_F(TreeFile, HeaderFieldsLieAtTheDocumentedOffsets) {
    const Tree t = sample_tree();
    const Bytes b = t.to_bytes();
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(b.data()), 8), "KDSKTREE");
    EXPECT_EQ(get<std::uint32_t>(b, 8), 1u);
    EXPECT_EQ(get<std::uint32_t>(b, 12), 160u);
    EXPECT_EQ(get<std::uint32_t>(b, 16), 40u);
    EXPECT_EQ(get<std::uint8_t>(b, 20), 0);  // voxel
    EXPECT_EQ(get<std::uint8_t>(b, 21), std::uint8_t(ScalarType::UInt8));
    EXPECT_EQ(get<std::uint16_t>(b, 22), 0);
    EXPECT_EQ(get<std::int32_t>(b, 24), t.built_with.params.dl);
    EXPECT_EQ(get<std::int32_t>(b, 28), t.built_with.params.leaf_div);
    EXPECT_EQ(get<std::int32_t>(b, 32), t.built_with.params.gain_div);
    EXPECT_EQ(get<std::uint32_t>(b, 36), crc(b, 160, b.size() - 160));
    for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(get<std::int64_t>(b, 40 + 8 * std::size_t(a)), t.grid_dims[std::size_t(a)]);
        EXPECT_EQ(get<std::int64_t>(b, 64 + 8 * std::size_t(a)), t.built_with.volume_dims[std::size_t(a)]);
    }
    EXPECT_EQ(get<std::uint64_t>(b, 88), t.nodes.size());
    EXPECT_EQ(get<std::uint64_t>(b, 96), t.leaves.size());
    EXPECT_EQ(get<std::int64_t>(b, 104), t.occupied);
    EXPECT_EQ(get<std::uint64_t>(b, 112), TransferFunction::alpha_range(40, 255).visible_set_hash());
    EXPECT_EQ(get<std::uint32_t>(b, 120), std::uint32_t(t.depth()));
    for (std::size_t i = 124; i < 156; ++i) EXPECT_EQ(get<std::uint8_t>(b, i), 0) << "reserved byte " << i;
    EXPECT_EQ(get<std::uint32_t>(b, 156), crc(b, 0, 156));
    EXPECT_EQ(std::memcmp(b.data() + 160, t.nodes.data(), t.nodes.size() * sizeof(Node)), 0)
        << "the nodes follow as they lie in memory";
}

// ---------------------------------------------------------------- bad files

TEST_F(TreeFile, EveryCorruptionGetsItsOwnClearError) {
    const Tree t = sample_tree();
    const Bytes good = t.to_bytes();
    const std::size_t n = t.nodes.size();
    struct Case {
        std::string what, expect;
        Bytes bytes;
    };
    std::vector<Case> cases;
    auto edited = [&](auto edit, bool seal = true) {
        Bytes b = good;
        edit(b);
        if (seal) reseal(b);
        return b;
    };
    cases.push_back({"empty file", "empty, not a kdskip tree file", {}});
    for (std::size_t size : {std::size_t(3), std::size_t(10), std::size_t(40), std::size_t(159)})
        cases.push_back({"truncated to " + std::to_string(size), "truncated", Bytes(good.begin(), good.begin() + std::ptrdiff_t(size))});
    for (std::size_t size : {std::size_t(160), std::size_t(181), good.size() - 1})
        cases.push_back({"truncated to " + std::to_string(size), "nodes need", Bytes(good.begin(), good.begin() + std::ptrdiff_t(size))});
    cases.push_back({"wrong magic", "not a kdskip tree file", edited([](Bytes& b) { b[3] = std::byte{'x'}; })});
    Bytes text(200, std::byte{'a'});
    cases.push_back({"a text file", "not a kdskip tree file", text});
    cases.push_back({"wrong version", "version 2 is not supported", edited([](Bytes& b) { put<std::uint32_t>(b, 8, 2); })});
    cases.push_back({"other header size", "header size 200", edited([](Bytes& b) { put<std::uint32_t>(b, 12, 200); })});
    cases.push_back({"flipped header byte", "header checksum mismatch",
                     edited([](Bytes& b) { b[105] ^= std::byte{1}; }, false)});
    cases.push_back({"flipped node byte", "node checksum mismatch",
                     edited([&](Bytes& b) { b[160 + 40 * (n / 2) + 5] ^= std::byte{4}; }, false)});
    cases.push_back({"trailing bytes", "3 trailing bytes", edited([](Bytes& b) { b.resize(b.size() + 3); }, false)});
    cases.push_back({"node count too small", "trailing bytes", edited([&](Bytes& b) { put<std::uint64_t>(b, 88, n - 1); })});
    cases.push_back({"node count too large", "nodes need", edited([&](Bytes& b) { put<std::uint64_t>(b, 88, n + 1); })});
    cases.push_back({"node count absurd", "node count", edited([](Bytes& b) { put<std::uint64_t>(b, 88, ~0ull / 2); })});
    cases.push_back({"node size", "node size 48", edited([](Bytes& b) { put<std::uint32_t>(b, 16, 48); })});
    cases.push_back({"mode", "mode 7", edited([](Bytes& b) { put<std::uint8_t>(b, 20, 7); })});
    cases.push_back({"volume type", "volume type 9", edited([](Bytes& b) { put<std::uint8_t>(b, 21, 9); })});
    cases.push_back({"flags", "unknown flags", edited([](Bytes& b) { put<std::uint16_t>(b, 22, 1); })});
    cases.push_back({"reserved", "reserved bytes", edited([](Bytes& b) { put<std::uint8_t>(b, 140, 1); })});
    cases.push_back({"dl", "dl must be at least 1", edited([](Bytes& b) { put<std::int32_t>(b, 24, 0); })});
    cases.push_back({"leaf count", "header says", edited([&](Bytes& b) { put<std::uint64_t>(b, 96, get<std::uint64_t>(b, 96) - 1); })});
    cases.push_back({"depth", "depth", edited([](Bytes& b) { put<std::uint32_t>(b, 120, 1); })});
    cases.push_back({"occupied", "occupied cells", edited([](Bytes& b) { put<std::int64_t>(b, 104, 0); })});
    cases.push_back({"grid dims", "grid dims do not follow", edited([](Bytes& b) { put<std::int64_t>(b, 40, 41); })});
    // Node records: word w of node i lies at 160 + 40 i + 4 w.
    auto node_word = [&](std::size_t i, std::size_t w, std::int32_t v) {
        return edited([=](Bytes& b) { put<std::int32_t>(b, 160 + 40 * i + 4 * w, v); });
    };
    std::size_t inner = 0;
    while (t.nodes[inner].is_leaf() || t.nodes[inner].child[1] < 0) ++inner;
    const std::size_t leaf = std::size_t(std::find_if(t.nodes.begin(), t.nodes.end(), [](const Node& x) { return x.is_leaf(); }) - t.nodes.begin());
    cases.push_back({"child out of range", "index 99999 out of range", node_word(inner, 9, 99999)});
    cases.push_back({"negative child", "out of range", node_word(inner, 9, -7)});
    cases.push_back({"child before parent", "not after its parent", node_word(inner, 9, std::int32_t(inner))});
    cases.push_back({"upper child points into the lower subtree", "not inside its side", node_word(inner, 9, std::int32_t(inner) + 1)});
    // (Nodes are checked in order, so a parent sees a broken child first: the root's own box.)
    cases.push_back({"box outside the grid", "outside the grid", node_word(0, 3, 1000)});
    cases.push_back({"empty box", "empty box", node_word(0, 3, t.nodes[0].box.lo[0])});
    cases.push_back({"leaf with a child", "a leaf with", node_word(leaf, 8, std::int32_t(leaf) + 1)});
    cases.push_back({"axis", "axis 5", node_word(inner, 6, 5)});
    cases.push_back({"split plane", "split plane", node_word(inner, 7, t.nodes[inner].box.hi[std::size_t(t.nodes[inner].axis)])});
    const Node& in = t.nodes[inner];
    cases.push_back({"lower child across the plane", "not inside its side",
                     node_word(std::size_t(in.child[0]), 3 + std::size_t(in.axis), in.box.hi[std::size_t(in.axis)])});
    for (const auto& c : cases) {
        const std::string m = load_error(c.bytes);
        EXPECT_NE(m.find(c.expect), std::string::npos) << c.what << ": " << m;
        EXPECT_EQ(m.rfind(path("broken.kdt") + ": ", 0), 0u) << c.what << ": the message names the file: " << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << c.what << ": one line";
        // The same from memory, naming the buffer.
        const std::string mem = error_of([&] { Tree::from_bytes(c.bytes, "buf"); });
        EXPECT_EQ(mem.rfind("buf: ", 0), 0u) << c.what << ": " << mem;
    }
    EXPECT_NO_THROW(Tree::from_bytes(good)) << "the untouched bytes load";
}

// Nodes out of pre-order but otherwise sound: only the walk sees it.
TEST(TreeCheck, NodesOutOfPreOrderAreRefused) {
    Tree t;
    t.grid_dims = {8, 8, 8};
    t.occupied = 2;
    const Box root{{0, 0, 0}, {8, 1, 1}}, lower{{0, 0, 0}, {1, 1, 1}}, upper{{7, 0, 0}, {8, 1, 1}};
    t.nodes = {Node{root, 0, 4, {2, 1}}, Node{upper}, Node{lower}};
    t.derive_leaves();
    EXPECT_NE(error_of([&] { t.check("t"); }).find("t: nodes not in pre-order: node 2 where node 1 belongs"), std::string::npos);
    t.nodes = {Node{root, 0, 4, {1, 2}}, Node{lower}, Node{upper}};
    t.derive_leaves();
    EXPECT_NO_THROW(t.check());
    t.nodes[0].split = 3;  // not on the dl = 4 spacing from the box's lo
    EXPECT_NE(error_of([&] { t.check(); }).find("not on the dl = 4 spacing"), std::string::npos);
}

TEST_F(TreeFile, FileSystemProblemsAreNamed) {
    EXPECT_NE(error_of([&] { Tree::load(path("missing.kdt")); }).find("missing.kdt: no such file"), std::string::npos);
    EXPECT_NE(error_of([&] { Tree::load(dir_); }).find(": is a directory"), std::string::npos);
    const Tree t = sample_tree();
    EXPECT_NE(error_of([&] { t.save(dir_); }).find(": is a directory"), std::string::npos);
    EXPECT_NE(error_of([&] { t.save(path("no/such/dir/t.kdt")); }).find("cannot create"), std::string::npos);
    EXPECT_FALSE(is_tree_file(path("missing.kdt")));
    EXPECT_FALSE(is_tree_file(dir_));
}

// The codes of the errors (what Python turns into its exception types).
TEST_F(TreeFile, ErrorsCarryTheirCodes) {
    auto code_of = [](auto&& f) {
        try {
            f();
        } catch (const Error& e) {
            return std::optional<ErrorCode>(e.code());
        }
        return std::optional<ErrorCode>();
    };
    const Tree t = sample_tree();
    Bytes future = t.to_bytes();
    put<std::uint32_t>(future, 8, 2);
    Bytes cut = t.to_bytes();
    cut.pop_back();
    const std::string p = path("t.kdt");
    t.save(p);
    Tree bad = t;
    bad.nodes[0].axis = 7;
    EXPECT_EQ(code_of([&] { Tree::load(path("missing.kdt")); }), ErrorCode::NotFound);
    EXPECT_EQ(code_of([&] { Tree::load(dir_); }), ErrorCode::Io);
    EXPECT_EQ(code_of([&] { Tree::from_bytes(future); }), ErrorCode::Unsupported);
    EXPECT_EQ(code_of([&] { Tree::from_bytes(cut); }), ErrorCode::Format);
    EXPECT_EQ(code_of([&] { t.save(p); }), ErrorCode::Io);
    EXPECT_EQ(code_of([&] { bad.save(path("bad.kdt")); }), ErrorCode::Argument);
    EXPECT_EQ(code_of([&] { bad.check(); }), ErrorCode::Format);
}

TEST_F(TreeFile, SavingRefusesToOverwriteAndLeavesNoTemporaryFiles) {
    const Tree t = sample_tree();
    const std::string p = path("t.kdt");
    t.save(p);
    EXPECT_TRUE(is_tree_file(p));
    Tree other = t;
    other.built_with.tf_hash = 42;
    EXPECT_NE(error_of([&] { other.save(p); }).find("already exists"), std::string::npos);
    EXPECT_EQ(Tree::load(p).built_with.tf_hash, t.built_with.tf_hash) << "the refused save left the file alone";
    other.save(p, true);
    EXPECT_EQ(Tree::load(p).built_with.tf_hash, 42u);
    // An invalid tree is refused before anything is written.
    Tree bad = t;
    bad.nodes[0].child[0] = 12345;
    EXPECT_NE(error_of([&] { bad.save(path("bad.kdt")); }).find("cannot save an invalid tree"), std::string::npos);
    EXPECT_NE(error_of([&] { bad.to_bytes(); }).find("out of range"), std::string::npos);
    Tree stale = t;
    stale.leaves.pop_back();
    EXPECT_NE(error_of([&] { stale.to_bytes(); }).find("leaves do not match"), std::string::npos);
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    EXPECT_EQ(names, std::vector<std::string>{"t.kdt"}) << "no temporary or partial files";
}

// The loader as a fuzzer sees it: random flips, truncations and (with
// the checksums mended, so that the structural checks are reached) random
// node words. Every input either loads as a valid tree or throws
// kdskip::Error; under ASan (make test-asan) nothing is read out of bounds.
TEST_F(TreeFile, MangledBytesNeverCrashTheLoader) {
    const Bytes good = sample_tree().to_bytes();
    std::mt19937 rng(99);
    int loaded = 0, refused = 0;
    for (int i = 0; i < (testing::quick() ? 4000 : 20000); ++i) {
        Bytes b = good;
        const int kind = i % 5;
        std::uniform_int_distribution<std::size_t> at(0, b.size() - 1);
        if (kind == 0) {
            b.resize(at(rng));
        } else if (kind == 1) {
            b[at(rng)] ^= std::byte(1u << (rng() % 8));
        } else if (kind == 4) {
            // A header word past the magic, version and size, checksum mended.
            const std::size_t word = 4 + rng() % 35;
            put<std::uint32_t>(b, 4 * word, rng() % 2 ? std::uint32_t(rng()) : get<std::uint32_t>(b, 4 * word) ^ (1u << (rng() % 32)));
            reseal(b);
        } else {
            // A node word set to a nearby or a wild value, checksums mended.
            const std::size_t word = 40 + rng() % ((b.size() - 160) / 4);
            const std::int32_t old = get<std::int32_t>(b, 4 * word);
            const std::int32_t v = kind == 2 ? old + std::int32_t(rng() % 5) - 2 : std::int32_t(rng());
            put<std::int32_t>(b, 4 * word, v);
            reseal(b);
        }
        try {
            const Tree t = Tree::from_bytes(b);
            EXPECT_NO_THROW(t.check());
            EXPECT_EQ(Tree::from_bytes(t.to_bytes()), t);
            ++loaded;
        } catch (const Error&) {
            ++refused;
        }
    }
    EXPECT_GT(refused, 0);
    EXPECT_GT(loaded, 0) << "some mended edits (e.g. a split plane moved within its spacing) are still valid trees";
}

// ---------------------------------------------------------------- the CLI

class TreeCli : public TreeFile {
protected:
    void SetUp() override {
        TreeFile::SetUp();
        volume_ = blobs({44, 38, 30}, 6, 9);
    }
    std::string volume_;
};

TEST_F(TreeCli, BuildSaveWritesTheTreeTheLibraryBuilds) {
    const Volume vol = load_volume(volume_);
    for (const char* mode : {"voxel", "cell"}) {
        const std::string p = path(std::string(mode) + ".kdt");
        CliRun r = run_cli("build " + volume_ + " --alpha-range 40:255 --dl 3 --leaf-div 30 --mode " + std::string(mode) + " --save " + p);
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_NE(r.out.find("saved to " + p), std::string::npos) << r.out;
        const auto tf = TransferFunction::alpha_range(40, 255);
        const Tree want = reference::build(vol, tf, *parse_mode(mode), {3, 30, 20});
        const Tree got = Tree::load(p);
        expect_same(got, want, mode);
        // --json prints just the JSON; the file is written all the same.
        const std::string q = path(std::string(mode) + "-json.kdt");
        CliRun j = run_cli("build " + volume_ + " --alpha-range 40:255 --dl 3 --leaf-div 30 --json --mode " + std::string(mode) + " --save " + q);
        ASSERT_EQ(j.status, 0) << j.err;
        EXPECT_EQ(nlohmann::json::parse(j.out)["nodes"].size(), want.nodes.size());
        expect_same(Tree::load(q), want, mode);
    }
}

TEST_F(TreeCli, SaveRefusesToOverwriteWithoutForce) {
    const std::string p = path("t.kdt");
    ASSERT_EQ(run_cli("build " + volume_ + " --alpha-range 40:255 --save " + p).status, 0);
    CliRun again = run_cli("build " + volume_ + " --alpha-range 90:255 --save " + p);
    EXPECT_EQ(again.status, 2);
    EXPECT_EQ(again.err, "kdskip: error: --save: " + p + " already exists; pass --force to overwrite it\n");
    const std::uint64_t before = Tree::load(p).built_with.tf_hash;
    EXPECT_EQ(before, TransferFunction::alpha_range(40, 255).visible_set_hash());
    ASSERT_EQ(run_cli("build " + volume_ + " --alpha-range 90:255 --save " + p + " --force").status, 0);
    EXPECT_EQ(Tree::load(p).built_with.tf_hash, TransferFunction::alpha_range(90, 255).visible_set_hash());
}

TEST_F(TreeCli, InfoKnowsATreeFileByItsMagic) {
    const std::string p = path("tree.bin");  // not the usual extension
    ASSERT_EQ(run_cli("build " + volume_ + " --alpha-range 40:255 --mode cell --save " + p).status, 0);
    const Tree t = Tree::load(p);
    CliRun r = run_cli("info " + p);
    ASSERT_EQ(r.status, 0) << r.err;
    for (const std::string& s : {std::string("kdskip tree file, format version 1"), std::string("cell mode, grid 43 x 37 x 29"),
                                 std::string("dl 4, leaf-div 10, gain-div 20"), std::string("volume 44 x 38 x 30 uint8"),
                                 std::to_string(t.nodes.size()) + " nodes, " + std::to_string(t.leaves.size()) +
                                     " leaves, depth " + std::to_string(t.depth())})
        EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
    CliRun j = run_cli("info " + p + " --json");
    ASSERT_EQ(j.status, 0) << j.err;
    const auto info = nlohmann::json::parse(j.out);
    EXPECT_EQ(info["mode"], "cell");
    EXPECT_EQ(info["format_version"], 1);
    EXPECT_EQ(info["bytes"], 160 + 40 * t.nodes.size());
    EXPECT_EQ(info["grid_dims"], nlohmann::json(t.grid_dims));
    EXPECT_EQ(info["volume_dims"], nlohmann::json({44, 38, 30}));
    EXPECT_EQ(info["type"], "uint8");
    EXPECT_EQ(info["params"], nlohmann::json({{"dl", 4}, {"leaf_div", 10}, {"gain_div", 20}}));
    EXPECT_EQ(info["node_count"], t.nodes.size());
    EXPECT_EQ(info["leaf_count"], t.leaves.size());
    EXPECT_EQ(info["depth"], t.depth());
    EXPECT_EQ(info["occupied"], t.occupied);
    EXPECT_EQ(info["leaf_volume"], t.leaf_volume());
    char hash[19];
    std::snprintf(hash, sizeof hash, "0x%016llx", (unsigned long long)t.built_with.tf_hash);
    EXPECT_EQ(info["tf_hash"], hash);
    // A volume is still a volume.
    CliRun v = run_cli("info " + volume_);
    ASSERT_EQ(v.status, 0) << v.err;
    EXPECT_NE(v.out.find("histogram"), std::string::npos);
}

TEST_F(TreeCli, BadTreeFilesAndSaveTargetsGiveOneLineAndStatusTwo) {
    const std::string good = path("good.kdt");
    ASSERT_EQ(run_cli("build " + volume_ + " --alpha-range 40:255 --save " + good).status, 0);
    const Bytes bytes = read_bytes(good);
    const std::string truncated = write_bytes("truncated.kdt", Bytes(bytes.begin(), bytes.end() - 7));
    Bytes flipped = bytes;
    flipped[170] ^= std::byte{2};
    const std::string corrupt = write_bytes("corrupt.kdt", flipped);
    Bytes v2 = bytes;
    put<std::uint32_t>(v2, 8, 2);
    const std::string future = write_bytes("future.kdt", v2);
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"info " + truncated, truncated + ": truncated"},
        {"info " + corrupt, corrupt + ": node checksum mismatch"},
        {"info " + future, future + ": tree format version 2 is not supported"},
        {"info " + good + " --dims 1,2,3 --type uint8", "--dims and --type are for raw volumes"},
        {"info " + volume_ + " --json", "info --json is for tree files"},
        {"build " + volume_ + " --alpha-range 40:255 --save " + good, "already exists"},
        {"build " + volume_ + " --alpha-range 40:255 --save " + dir_.string(), "is a directory"},
        {"build " + volume_ + " --alpha-range 40:255 --save " + path("none/t.kdt"), "cannot create"},
        {"build " + volume_ + " --alpha-range 40:255 --force", "--force"},
    };
    for (const auto& [args, expect] : cases) {
        CliRun r = run_cli(args);
        EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
        EXPECT_EQ(r.out, "") << args;
        EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << args << "\n" << r.err;
        EXPECT_NE(r.err.find(expect), std::string::npos) << args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
    }
}

}  // namespace
}  // namespace kdskip
