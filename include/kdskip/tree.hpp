#pragma once
// The k-d tree of ../shared/spec/kdtree.md as a flat, pointer-free array of
// POD nodes in pre-order (NanoVDB style): the same bytes can be copied to a
// GPU or written to a file.
#include <array>
#include <cstdint>
#include <string_view>
#include <optional>
#include <vector>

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

// One node. Leaves have axis == -1 and no children.
struct Node {
    Box box;
    std::int32_t axis = -1;    // split axis 0..2, or -1 for a leaf
    std::int32_t split = 0;    // split plane position (valid when axis >= 0)
    std::int32_t child[2] = {-1, -1};  // indices into Tree::nodes, -1 if absent
    bool is_leaf() const { return child[0] < 0 && child[1] < 0; }
    friend bool operator==(const Node&, const Node&) = default;
};

enum class Mode : std::uint8_t { Voxel, Cell };
std::string_view mode_name(Mode m);
std::optional<Mode> parse_mode(std::string_view name);

// The member initialisers are the defaults of `kdskip build`, `bench` and
// kdskip.build (the paper's); rendering has its own (kRenderTreeParams,
// kdskip/render.hpp).
struct TreeParams {
    std::int32_t dl = 4;         // plane spacing
    std::int32_t leaf_div = 10;  // Dleaf: a node is a leaf if V(B) * Dleaf < V(root)
    std::int32_t gain_div = 20;  // Dgain: a plane is rejected if (V(B) - c) * Dgain <= V(B)
};

struct Tree {
    std::array<std::int64_t, 3> grid_dims{0, 0, 0};
    std::int64_t occupied = 0;   // occupied cells of the grid
    std::vector<Node> nodes;     // pre-order; nodes[0] is the root if any
    std::vector<Box> leaves;     // boxes of the leaf nodes, in pre-order

    bool empty() const { return nodes.empty(); }
    std::int64_t leaf_volume() const;  // sum of leaf volumes (cells)
    friend bool operator==(const Tree&, const Tree&) = default;
};

// Split axis of box b by the spec's rule (longest extent, ties -> x, y, z).
int split_axis(const Box& b);

}  // namespace kdskip
