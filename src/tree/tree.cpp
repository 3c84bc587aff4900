// SPDX-License-Identifier: Apache-2.0
#include "kdskip/tree.hpp"

#include <algorithm>
#include <string>

#include "kdskip/error.hpp"

namespace kdskip {

Box box_intersection(const Box& a, const Box& b) {
    Box r;
    for (int i = 0; i < 3; ++i) {
        r.lo[i] = std::max(a.lo[i], b.lo[i]);
        r.hi[i] = std::min(a.hi[i], b.hi[i]);
    }
    return r.empty() ? kEmptyBox : r;
}

std::string_view mode_name(Mode m) {
    switch (m) {
        case Mode::Voxel: return "voxel";
        case Mode::Cell: return "cell";
        case Mode::Label: break;
    }
    return "label";
}

std::optional<Mode> parse_mode(std::string_view name) {
    if (name == "voxel") return Mode::Voxel;
    if (name == "cell") return Mode::Cell;
    if (name == "label") return Mode::Label;
    return std::nullopt;
}

void check_params(const TreeParams& p) {
    if (p.dl < 1) throw Error("parameter dl must be at least 1");
    if (p.leaf_div < 1) throw Error("parameter leaf-div must be at least 1");
    if (p.gain_div < 1) throw Error("parameter gain-div must be at least 1");
}

std::array<std::int64_t, 3> grid_dims(const Dims& d, Mode mode) {
    if (mode == Mode::Voxel) return {d[0], d[1], d[2]};
    auto less = [](std::int64_t n) { return n > 0 ? n - 1 : 0; };
    return {less(d[0]), less(d[1]), less(d[2])};
}

int split_axis(const Box& b) {
    std::int64_t x = b.extent(0), y = b.extent(1), z = b.extent(2);
    if (y > x && y > z) return 1;
    if (z > x && z > y) return 2;
    return 0;
}

std::int64_t Tree::leaf_volume() const {
    std::int64_t v = 0;
    for (const auto& b : leaves) v += b.volume();
    return v;
}

void Tree::derive_leaves() {
    leaves.clear();
    for (const Node& n : nodes)
        if (n.is_leaf()) leaves.push_back(n.box);
}

// Children come after their parent, so one backward pass sees every child's
// depth before its parent's. Out-of-range children are ignored (check()
// reports them).
int Tree::depth() const {
    std::vector<int> below(nodes.size(), 1);
    for (std::size_t i = nodes.size(); i-- > 0;) {
        for (std::int32_t c : nodes[i].child)
            if (c > std::int32_t(i) && std::size_t(c) < nodes.size()) below[i] = std::max(below[i], below[std::size_t(c)] + 1);
    }
    return nodes.empty() ? 0 : below[0];
}

namespace {

std::string box_text(const Box& b) {
    std::string s = "[";
    for (int i = 0; i < 6; ++i) {
        if (i) s += ',';
        s += std::to_string(i < 3 ? b.lo[std::size_t(i)] : b.hi[std::size_t(i - 3)]);
    }
    s += ')';
    return s;
}

bool inside(const Box& inner, const Box& outer) {
    for (int a = 0; a < 3; ++a)
        if (inner.lo[a] < outer.lo[a] || inner.hi[a] > outer.hi[a]) return false;
    return true;
}

// The rules on one node alone and against its children's boxes (their
// indices already in range).
void check_node(const Tree& t, std::size_t i, const Box& grid, std::string_view where) {
    const Node& n = t.nodes[i];
    auto fail = [&](const std::string& what) {
        throw Error(ErrorCode::Format, std::string(where) + ": node " + std::to_string(i) + ": " + what);
    };
    if (n.box.empty()) fail("empty box " + box_text(n.box));
    if (!inside(n.box, grid)) fail("box " + box_text(n.box) + " outside the grid " + box_text(grid));
    if (n.is_leaf()) {
        if (n.axis != -1) fail("axis " + std::to_string(n.axis) + " (a leaf has axis -1)");
        if (n.split != 0 || n.child[0] != -1 || n.child[1] != -1) fail("a leaf with a split plane or children");
        return;
    }
    if (n.axis > 2) fail("axis " + std::to_string(n.axis) + " (0, 1, 2 or -1 for a leaf)");
    const int a = n.axis;
    if (a != split_axis(n.box)) fail("split axis " + std::to_string(a) + " is not the box's longest (spec rule)");
    if (!(n.box.lo[a] < n.split && n.split < n.box.hi[a]))
        fail("split plane " + std::to_string(n.split) + " outside its box " + box_text(n.box));
    if ((std::int64_t(n.split) - n.box.lo[a]) % t.built_with.params.dl != 0)
        fail("split plane " + std::to_string(n.split) + " not on the dl = " + std::to_string(t.built_with.params.dl) +
             " spacing");
    if (n.child[0] < 0 && n.child[1] < 0) fail("an inner node without children");
    Box children = kEmptyBox;
    for (int c = 0; c < 2; ++c) {
        const std::int32_t k = n.child[c];
        if (k == -1) continue;
        if (k < 0 || std::size_t(k) >= t.nodes.size())
            fail("child " + std::to_string(c) + " index " + std::to_string(k) + " out of range (" +
                 std::to_string(t.nodes.size()) + " nodes)");
        if (std::size_t(k) <= i) fail("child " + std::to_string(c) + " index " + std::to_string(k) + " not after its parent");
        const Box& b = t.nodes[std::size_t(k)].box;
        const bool side = c == 0 ? b.hi[a] <= n.split : b.lo[a] >= n.split;
        if (!inside(b, n.box) || !side)
            fail("child " + std::to_string(c) + " box " + box_text(b) + " not inside its side of the parent " +
                 box_text(n.box));
        children = box_union(children, b);
    }
    // Tight boxes: the children hold every occupied cell of the parent.
    if (children != n.box) fail("children do not fill the parent's tight box " + box_text(n.box));
}

}  // namespace

void Tree::check(std::string_view where) const {
    const std::string w(where);
    auto fail = [&](const std::string& what) { throw Error(ErrorCode::Format, w + ": " + what); };
    try {
        check_params(built_with.params);
    } catch (const Error& e) {
        fail(e.what());
    }
    std::int64_t cells = 1;
    for (int a = 0; a < 3; ++a) {
        const std::int64_t g = grid_dims[std::size_t(a)];
        if (g < 0 || g > kMaxAxisExtent) fail("grid dims " + std::to_string(g) + " on axis " + "xyz"[a] + " out of range");
        if (g > 0 && cells > kMaxVoxels / g) fail("grid of more than 2^36 cells");
        cells *= g;
    }
    const Dims& vd = built_with.volume_dims;
    const bool known = vd[0] != 0 || vd[1] != 0 || vd[2] != 0;
    if (known) {
        try {
            check_dims(vd, "volume dims");
        } catch (const Error& e) {
            fail(e.what());
        }
        if (kdskip::grid_dims(vd, built_with.mode) != grid_dims)
            fail("grid dims do not follow from the volume's dims in " + std::string(mode_name(built_with.mode)) + " mode");
    }
    if (nodes.size() > std::size_t(INT32_MAX)) fail("too many nodes for 32-bit child indices");
    if (occupied < 0 || occupied > cells) fail(std::to_string(occupied) + " occupied cells in a grid of " + std::to_string(cells));
    if (nodes.empty()) {
        if (occupied != 0) fail(std::to_string(occupied) + " occupied cells but no nodes");
        if (!leaves.empty()) fail("leaves without nodes");
        return;
    }
    const Box grid{{0, 0, 0}, {std::int32_t(grid_dims[0]), std::int32_t(grid_dims[1]), std::int32_t(grid_dims[2])}};
    for (std::size_t i = 0; i < nodes.size(); ++i) check_node(*this, i, grid, where);
    // Pre-order: a walk from the root, lower child first, meets the nodes in
    // index order, each exactly once. (Indices only grow along the walk, so
    // it ends, and its stack never exceeds the depth.)
    std::vector<std::int32_t> stack{0};
    std::size_t next = 0, leaf = 0;
    while (!stack.empty()) {
        const std::int32_t i = stack.back();
        stack.pop_back();
        if (std::size_t(i) != next)
            fail("nodes not in pre-order: node " + std::to_string(i) + " where node " + std::to_string(next) + " belongs");
        ++next;
        const Node& n = nodes[std::size_t(i)];
        if (n.is_leaf()) {
            if (leaf >= leaves.size() || leaves[leaf] != n.box) fail("leaves do not match the leaf nodes");
            ++leaf;
        }
        if (n.child[1] >= 0) stack.push_back(n.child[1]);
        if (n.child[0] >= 0) stack.push_back(n.child[0]);
    }
    if (next != nodes.size())
        fail(std::to_string(nodes.size() - next) + " of " + std::to_string(nodes.size()) + " nodes not reached from the root");
    if (leaf != leaves.size()) fail("leaves do not match the leaf nodes");
    // Tight leaves hold an occupied cell each and every occupied cell.
    if (occupied < std::int64_t(leaves.size()) || occupied > leaf_volume())
        fail(std::to_string(occupied) + " occupied cells do not fit " + std::to_string(leaves.size()) +
             " tight leaves of " + std::to_string(leaf_volume()) + " cells");
}

}  // namespace kdskip
