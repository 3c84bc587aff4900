// SPDX-License-Identifier: Apache-2.0
#pragma once
// The k-d tree of docs/kdtree-spec.md as a flat, pointer-free array of
// POD nodes in pre-order (NanoVDB style): the same bytes go to a GPU buffer
// and, after a fixed header, into a tree file (docs/tree-format.md gives the
// byte layout; Tree::save / Tree::load write and read it).
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string_view>
#include <type_traits>
#include <vector>

#include "kdskip/volume.hpp"

namespace kdskip {

// Half-open integer box [lo, hi) in grid index space.
struct Box {
    std::array<std::int32_t, 3> lo{0, 0, 0};
    std::array<std::int32_t, 3> hi{0, 0, 0};

    bool empty() const { return !(lo[0] < hi[0] && lo[1] < hi[1] && lo[2] < hi[2]); }
    std::int64_t volume() const {
        if (empty()) return 0;
        return std::int64_t(hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
    }
    std::int32_t extent(int axis) const { return hi[axis] - lo[axis]; }
    bool contains(std::int32_t x, std::int32_t y, std::int32_t z) const {
        return x >= lo[0] && x < hi[0] && y >= lo[1] && y < hi[1] && z >= lo[2] && z < hi[2];
    }
    friend bool operator==(const Box&, const Box&) = default;
};

// The empty box, canonical form (all zero).
inline constexpr Box kEmptyBox{};
// Smallest box containing both (empty boxes are ignored). Inline: the
// builders call it per block and per slice.
inline Box box_union(const Box& a, const Box& b) {
    if (a.empty()) return b.empty() ? kEmptyBox : b;
    if (b.empty()) return a;
    Box u;
    for (int i = 0; i < 3; ++i) {
        u.lo[i] = a.lo[i] < b.lo[i] ? a.lo[i] : b.lo[i];
        u.hi[i] = a.hi[i] > b.hi[i] ? a.hi[i] : b.hi[i];
    }
    return u;
}
Box box_intersection(const Box& a, const Box& b);

// One node, 40 bytes of int32 (the layout a GPU buffer and a tree file hold).
// A leaf has axis -1, split 0 and no children; an inner node has a split
// axis 0..2, a plane lo[axis] < split < hi[axis] and at least one child (its
// box is tight, so some cell on one side is occupied).
struct Node {
    Box box;
    std::int32_t axis = -1;    // split axis 0..2, or -1 for a leaf
    std::int32_t split = 0;    // split plane position (0 for a leaf)
    std::int32_t child[2] = {-1, -1};  // indices into Tree::nodes, -1 if absent
    // The one definition of a leaf: a node without a split axis.
    bool is_leaf() const { return axis < 0; }
    friend bool operator==(const Node&, const Node&) = default;
};

// The layout guarantees that let nodes be copied as bytes (memcpy, a GPU
// upload, a file) and read by other programs (docs/tree-format.md).
static_assert(sizeof(Box) == 24 && alignof(Box) == 4);
static_assert(offsetof(Box, lo) == 0 && offsetof(Box, hi) == 12);
static_assert(sizeof(Node) == 40 && alignof(Node) == 4);
static_assert(offsetof(Node, box) == 0 && offsetof(Node, axis) == 24 && offsetof(Node, split) == 28 &&
              offsetof(Node, child) == 32);
static_assert(std::is_trivially_copyable_v<Box> && std::is_standard_layout_v<Box>);
static_assert(std::is_trivially_copyable_v<Node> && std::is_standard_layout_v<Node>);

// How cells are occupied (docs/kdtree-spec.md section 1): `voxel` (the
// paper's), `cell` (trilinear sampling: a TF-visible value between a cell's
// corners) and `label` (nearest-voxel sampling of label volumes: a
// TF-visible corner; cell mode's grid).
enum class Mode : std::uint8_t { Voxel, Cell, Label };
std::string_view mode_name(Mode m);
std::optional<Mode> parse_mode(std::string_view name);

// The member initialisers are the defaults of `kdskip build`, `bench` and
// kdskip.build (the paper's); rendering has its own (kRenderTreeParams,
// kdskip/render.hpp).
struct TreeParams {
    std::int32_t dl = 4;         // plane spacing
    std::int32_t leaf_div = 10;  // Dleaf: a node is a leaf if V(B) * Dleaf < V(root)
    std::int32_t gain_div = 20;  // Dgain: a plane is rejected if (V(B) - c) * Dgain <= V(B)
    friend bool operator==(const TreeParams&, const TreeParams&) = default;
};

// Throws kdskip::Error unless dl, leaf_div and gain_div are all >= 1.
void check_params(const TreeParams& params);

// Grid dims of a volume in a mode (cell mode: one less per axis, >= 0).
std::array<std::int64_t, 3> grid_dims(const Dims& volume_dims, Mode mode);

// What a tree was built from, as far as it is known: the header of a tree
// file records it. Builder::build and reference::build fill it in.
struct BuiltWith {
    Mode mode = Mode::Voxel;
    TreeParams params{};
    std::uint64_t tf_hash = 0;          // TransferFunction::visible_set_hash(), 0 if unknown
    Dims volume_dims{0, 0, 0};          // the volume's dims, all 0 if unknown
    std::optional<ScalarType> volume_type;  // the volume's scalar type, if known
    friend bool operator==(const BuiltWith&, const BuiltWith&) = default;
};

struct Tree {
    std::array<std::int64_t, 3> grid_dims{0, 0, 0};
    std::int64_t occupied = 0;   // occupied cells of the grid
    std::vector<Node> nodes;     // pre-order; nodes[0] is the root if any
    // Derived from `nodes`: the boxes of the leaf nodes (is_leaf()), in
    // pre-order. Kept as a vector because renderers and reports walk it;
    // whoever edits `nodes` calls derive_leaves().
    std::vector<Box> leaves;
    BuiltWith built_with;

    bool empty() const { return nodes.empty(); }
    std::int64_t leaf_volume() const;  // sum of leaf volumes (cells)
    // Nodes on the longest root-to-leaf path (0 for an empty tree): the
    // stack a traversal needs. Requires a valid tree (check()).
    int depth() const;
    // Sets `leaves` from `nodes`.
    void derive_leaves();

    // Throws kdskip::Error("<where>: ...", ErrorCode::Format) unless the tree
    // meets every rule of docs/tree-format.md (indices in range, pre-order,
    // children inside their parent on their side of the plane, leaves inside
    // the grid, `leaves` derived from `nodes`, counts consistent).
    void check(std::string_view where = "tree") const;

    // The tree file as bytes (header then nodes; docs/tree-format.md) and
    // back. from_bytes checks everything and never reads outside `bytes`;
    // `where` names the input in its error messages (code Format, or
    // Unsupported for another format version). to_bytes and save refuse a
    // tree that fails check() (code Argument).
    std::vector<std::byte> to_bytes() const;
    static Tree from_bytes(std::span<const std::byte> bytes, std::string_view where = "tree buffer");
    // Writes a tree file through a temporary file beside `path`, renamed over
    // it at the end (so readers never see half a file). Refuses to replace an
    // existing file unless `overwrite`. File system errors: code Io.
    void save(const std::filesystem::path& path, bool overwrite = false) const;
    // from_bytes of a file; a missing file is NotFound, one that cannot be
    // read Io.
    static Tree load(const std::filesystem::path& path);

    // The same tree: grid, occupied cells and nodes (hence leaves).
    // `built_with` is not compared (the reference built from an occupancy
    // grid and every builder give the same tree); compare it apart.
    friend bool operator==(const Tree& a, const Tree& b) {
        return a.grid_dims == b.grid_dims && a.occupied == b.occupied && a.nodes == b.nodes && a.leaves == b.leaves;
    }
};

// Split axis of box b by the spec's rule (longest extent, ties -> x, y, z).
int split_axis(const Box& b);

// ------------------------------------------------------------ tree files

// The fixed header of a tree file (format version 1), little-endian, at
// offset 0; the nodes follow at offset header_size. Every field is
// described in docs/tree-format.md.
struct TreeFileHeader {
    char magic[8];               // "KDSKTREE"
    std::uint32_t version;       // kTreeFormatVersion
    std::uint32_t header_size;   // sizeof(TreeFileHeader) = 160
    std::uint32_t node_size;     // sizeof(Node) = 40
    std::uint8_t mode;           // 0 voxel, 1 cell
    std::uint8_t volume_type;    // ScalarType 0..6, or 255 if unknown
    std::uint16_t flags;         // 0
    std::int32_t dl, leaf_div, gain_div;
    std::uint32_t node_crc32;    // CRC-32 (zlib's) of the node bytes
    std::int64_t grid_dims[3];
    std::int64_t volume_dims[3];  // all 0 if unknown
    std::uint64_t node_count;
    std::uint64_t leaf_count;
    std::int64_t occupied;
    std::uint64_t tf_hash;       // 0 if unknown
    std::uint32_t depth;         // Tree::depth()
    std::uint8_t reserved[32];   // 0
    std::uint32_t header_crc32;  // CRC-32 of the 156 bytes before it
};
static_assert(sizeof(TreeFileHeader) == 160 && std::is_trivially_copyable_v<TreeFileHeader> &&
              std::is_standard_layout_v<TreeFileHeader>);
static_assert(offsetof(TreeFileHeader, mode) == 20 && offsetof(TreeFileHeader, dl) == 24 &&
              offsetof(TreeFileHeader, node_crc32) == 36 && offsetof(TreeFileHeader, grid_dims) == 40 &&
              offsetof(TreeFileHeader, volume_dims) == 64 && offsetof(TreeFileHeader, node_count) == 88 &&
              offsetof(TreeFileHeader, tf_hash) == 112 && offsetof(TreeFileHeader, depth) == 120 &&
              offsetof(TreeFileHeader, reserved) == 124 && offsetof(TreeFileHeader, header_crc32) == 156);

inline constexpr std::string_view kTreeFileMagic{"KDSKTREE", 8};
inline constexpr std::uint32_t kTreeFormatVersion = 1;
inline constexpr std::uint8_t kUnknownVolumeType = 255;

// Whether the file at `path` starts with the tree file magic (false if it
// cannot be read).
bool is_tree_file(const std::filesystem::path& path);

}  // namespace kdskip
