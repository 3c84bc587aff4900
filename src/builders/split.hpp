#pragma once
// The recursion of spec section 3, written once for every builder. A builder
// supplies `tight(region) -> Box`, the tight box of the occupied cells of a
// region (the empty box if there are none); how it answers is its business.
#include <cstdint>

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
        const std::int64_t v = b.volume();
        const int a = split_axis(b);
        const std::int32_t len = b.extent(a);
        bool found = false;
        std::int32_t best_p = 0;
        std::int64_t best_c = 0;
        Box best_l, best_r;
        if (!is_small_leaf(v, v_root_, p_.leaf_div) && len >= p_.dl) {
            const std::int32_t planes = len / p_.dl;
            for (std::int32_t k = 1; k < planes; ++k) {
                const std::int32_t p = b.lo[a] + k * p_.dl;
                Box lower = b, upper = b;
                lower.hi[a] = p;
                upper.lo[a] = p;
                Box bl = tight_(lower), br = tight_(upper);
                const std::int64_t c = bl.volume() + br.volume();
                if (plane_rejected(v, c, p_.gain_div)) continue;
                if (!found || c < best_c) {
                    found = true;
                    best_c = c;
                    best_p = p;
                    best_l = bl;
                    best_r = br;
                }
            }
        }
        if (!found) {
            tree_.leaves.push_back(b);
            return index;
        }
        tree_.nodes[index].axis = a;
        tree_.nodes[index].split = best_p;
        if (!best_l.empty()) {
            std::int32_t c = split(best_l);
            tree_.nodes[index].child[0] = c;
        }
        if (!best_r.empty()) {
            std::int32_t c = split(best_r);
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
