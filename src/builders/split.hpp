// SPDX-License-Identifier: Apache-2.0
#pragma once
// The recursion of spec section 3, written once for every builder. A builder
// supplies `tight(region) -> Box`, the tight box of the occupied cells of a
// region (the empty box if there are none); how it answers is its business.
#include <cstdint>
#include <utility>

#include "kdskip/tree.hpp"

namespace kdskip::detail {

// 128-bit products: V(B) reaches 2^36 and the divisors 2^31.
__extension__ typedef __int128 i128;

// Is the plane with children cost c rejected for a node of volume v?
inline bool plane_rejected(std::int64_t v, std::int64_t c, std::int32_t gain_div) {
    return i128(v - c) * gain_div <= i128(v);
}
inline bool is_small_leaf(std::int64_t v, std::int64_t v_root, std::int32_t leaf_div) {
    return i128(v) * leaf_div < i128(v_root);
}

// Steps 2.1 and 2.3 of the recursion: is a node with box b a leaf before
// any plane is tried?
inline bool leaf_before_planes(const Box& b, int axis, std::int64_t v_root, const TreeParams& p) {
    return is_small_leaf(b.volume(), v_root, p.leaf_div) || b.extent(axis) < p.dl;
}

struct PlaneChoice {
    bool found = false;
    std::int32_t plane = 0;
    Box lower, upper;  // tight children boxes (either may be empty)
};

// Step 2.4: candidate planes p = lo + k*dl, k = 1 .. floor(L/dl) - 1, the
// cheapest accepted one, the smallest p among equal costs. `children(k, p)`
// returns the pair {T(lower part), T(upper part)} for plane p.
template <class ChildrenFn>
PlaneChoice choose_plane(const Box& b, int axis, const TreeParams& params, ChildrenFn&& children) {
    PlaneChoice best;
    std::int64_t best_cost = 0;
    const std::int64_t v = b.volume();
    const std::int32_t planes = b.extent(axis) / params.dl;
    for (std::int32_t k = 1; k < planes; ++k) {
        const std::int32_t p = b.lo[axis] + k * params.dl;
        const auto [bl, br] = children(k, p);
        const std::int64_t c = bl.volume() + br.volume();
        if (plane_rejected(v, c, params.gain_div)) continue;
        if (!best.found || c < best_cost) {
            best = {true, p, bl, br};
            best_cost = c;
        }
    }
    return best;
}

// The recursion over a builder's tight(region) query, listing nodes in
// pre-order as it goes.
template <class TightFn>
class TreeSplitter {
public:
    TreeSplitter(TightFn& tight, const TreeParams& params, Tree& tree) : tight_(tight), p_(params), tree_(tree) {}

    void run(const Box& grid) {
        tree_.nodes.clear();
        tree_.leaves.clear();
        Box root = tight_(grid);
        if (root.empty()) return;
        v_root_ = root.volume();
        split(root);
    }

private:
    std::int32_t split(const Box& b) {
        const auto index = static_cast<std::int32_t>(tree_.nodes.size());
        tree_.nodes.push_back(Node{b});
        const int a = split_axis(b);
        PlaneChoice choice;
        if (!leaf_before_planes(b, a, v_root_, p_)) {
            choice = choose_plane(b, a, p_, [&](std::int32_t, std::int32_t p) {
                Box lower = b, upper = b;
                lower.hi[a] = p;
                upper.lo[a] = p;
                return std::pair<Box, Box>{tight_(lower), tight_(upper)};
            });
        }
        if (!choice.found) {  // a leaf: axis -1, no children (Node's defaults)
            tree_.leaves.push_back(b);
            return index;
        }
        tree_.nodes[index].axis = a;
        tree_.nodes[index].split = choice.plane;
        if (!choice.lower.empty()) {
            std::int32_t c = split(choice.lower);
            tree_.nodes[index].child[0] = c;
        }
        if (!choice.upper.empty()) {
            std::int32_t c = split(choice.upper);
            tree_.nodes[index].child[1] = c;
        }
        return index;
    }

    TightFn& tight_;
    const TreeParams& p_;
    Tree& tree_;
    std::int64_t v_root_ = 0;
};

// Builds the tree of the spec over a grid of `grid_dims` cells.
template <class TightFn>
void split_tree(TightFn&& tight, const std::array<std::int64_t, 3>& grid_dims, const TreeParams& params,
                Tree& tree) {
    tree.grid_dims = grid_dims;
    Box grid{{0, 0, 0},
             {static_cast<std::int32_t>(grid_dims[0]), static_cast<std::int32_t>(grid_dims[1]),
              static_cast<std::int32_t>(grid_dims[2])}};
    TreeSplitter<std::remove_reference_t<TightFn>> splitter(tight, params, tree);
    splitter.run(grid);
}

}  // namespace kdskip::detail
