// SPDX-License-Identifier: Apache-2.0
#pragma once
// Ray traversal of a kdskip::Tree: the leaves a ray meets, front to back,
// each with its parametric interval [t_enter, t_exit] -- what a renderer
// needs to sample only inside the tree's leaves (Open VKL's interval
// iterators and PNanoVDB's tree walks are the models).
//
//   kdskip::TraversalRay ray = kdskip::make_traversal_ray(origin, dir, t_min, t_max);
//   kdskip::LeafIterator it(tree.nodes.data(), std::int32_t(tree.nodes.size()), tree.grid_dims, ray);
//   kdskip::LeafInterval leaf;
//   while (it.next(leaf)) { ... tree.nodes[leaf.node].box, leaf.t_enter, leaf.t_exit ... }
//
// Header-only and allocation-free: no recursion, a fixed stack of
// kStackSize node indices. When a deeper tree fills it, the oldest deferred
// entry is dropped; once the stack runs empty with entries dropped, the walk
// restarts at the root and descends along the path to the last finished node
// (found from the pre-order node indices alone), deferring the far siblings
// again. So any depth is handled, and the leaves come out in the same order
// as with an unbounded stack. Written with plain structs, indices and
// doubles only, so that a GLSL/CUDA twin is a line-for-line copy.
//
// Coordinates: the tree's grid index space, grid element i covering [i, i+1)
// on each axis (for a cell-mode tree over a volume: voxel coordinates, voxel
// centres at integers). A ray meets a box b when
//  - on each axis with a non-zero direction, the ray's parameter interval in
//    the closed slab [lo - pad, hi + pad] overlaps the others and
//    [t_min, t_max] (pad >= 0 absorbs a caller's rounding; 0 by default);
//  - on each axis with direction exactly 0, the ray's grid element
//    clamp(floor(o), 0, grid - 1) lies in [lo, hi): a ray that runs inside a
//    split plane meets only the upper side, where its points' elements are.
// Front to back: on a split axis the near child comes first (the lower one
// when the direction on that axis is >= 0), so the leaves' intervals follow
// each other along the ray: t_exit of one <= t_enter of the next when pad is 0.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "kdskip/tree.hpp"

namespace kdskip {

struct TraversalRay {
    double o[3] = {0, 0, 0};      // origin (grid coordinates)
    double d[3] = {0, 0, 1};      // direction (any length, not all zero)
    double inv_d[3] = {0, 0, 0};  // 1 / d (infinite where d is 0; unused there)
    double t_min = 0, t_max = std::numeric_limits<double>::infinity();
    double pad = 0;
};

inline TraversalRay make_traversal_ray(const std::array<double, 3>& origin, const std::array<double, 3>& dir,
                                       double t_min, double t_max, double pad = 0) {
    TraversalRay r;
    for (int a = 0; a < 3; ++a) {
        r.o[a] = origin[a];
        r.d[a] = dir[a];
        r.inv_d[a] = 1.0 / dir[a];
    }
    r.t_min = t_min;
    r.t_max = t_max;
    r.pad = pad;
    return r;
}

struct LeafInterval {
    std::int32_t node = -1;  // index into the node array (a leaf)
    double t_enter = 0, t_exit = 0;
};

// One axis of the slab test: [te, tx] narrowed to the ray's parameters in
// [lo - pad, hi + pad] (direction not 0 on this axis).
inline void clip_to_slab(double lo, double hi, double o, double inv_d, double pad, double& te, double& tx) {
    const double t0 = (lo - pad - o) * inv_d, t1 = (hi + pad - o) * inv_d;
    const double near = t0 < t1 ? t0 : t1, far = t0 < t1 ? t1 : t0;
    te = near > te ? near : te;
    tx = far < tx ? far : tx;
}

// The grid element clamp(floor(o), 0, grid - 1) of a ray coordinate (for
// axes where the direction is 0).
inline double grid_element(double o, std::int64_t grid) {
    const double e = std::floor(o);
    return e < 0 ? 0 : (e > double(grid - 1) ? double(grid - 1) : e);
}

// [t_enter, t_exit] of the ray in box b clipped to [t_min, t_max]; returns
// false when the ray does not meet b (see the rules above).
inline bool ray_meets_box(const TraversalRay& r, const std::int64_t grid[3], const Box& b, double& t_enter,
                          double& t_exit) {
    double te = r.t_min, tx = r.t_max;
    for (int a = 0; a < 3; ++a) {
        if (r.d[a] == 0) {
            const double e = grid_element(r.o[a], grid[a]);
            if (!(e >= double(b.lo[a]) && e < double(b.hi[a]))) return false;
            continue;
        }
        clip_to_slab(double(b.lo[a]), double(b.hi[a]), r.o[a], r.inv_d[a], r.pad, te, tx);
    }
    t_enter = te;
    t_exit = tx;
    return te <= tx;
}

class LeafIterator {
public:
    static constexpr int kStackSize = 16;

    // nodes: the tree's pre-order node array (Tree::nodes), count entries.
    LeafIterator(const Node* nodes, std::int32_t count, const std::array<std::int64_t, 3>& grid,
                 const TraversalRay& ray)
        : nodes_(nodes), ray_(ray) {
        for (int a = 0; a < 3; ++a) {
            flat_[a] = ray.d[a] == 0;
            element_[a] = flat_[a] ? grid_element(ray.o[a], grid[a]) : 0;
        }
        if (count > 0) push(0);
    }

    // The next leaf the ray meets; false when there is none.
    bool next(LeafInterval& out) {
        while (true) {
            if (size_ == 0) {
                if (!dropped_ || last_done_ < 0) return false;
                restart();
                if (size_ == 0) return false;
            }
            const std::int32_t n = pop();
            const Node& node = nodes_[n];
            double te = 0, tx = 0;
            if (!meets(node.box, te, tx)) {
                last_done_ = n;
                continue;
            }
            if (node.is_leaf()) {
                last_done_ = n;
                out.node = n;
                out.t_enter = te;
                out.t_exit = tx;
                return true;
            }
            // Far child below the near one, so the near one pops first.
            const std::int32_t near = near_child(node), far = node.child[near == node.child[0] ? 1 : 0];
            if (far >= 0) push(far);
            if (near >= 0) push(near);
        }
    }

private:
    // ray_meets_box with the ray's flat axes and their elements found once.
    bool meets(const Box& b, double& te, double& tx) const {
        te = ray_.t_min;
        tx = ray_.t_max;
        for (int a = 0; a < 3; ++a) {
            if (flat_[a]) {
                if (!(element_[a] >= double(b.lo[a]) && element_[a] < double(b.hi[a]))) return false;
            } else {
                clip_to_slab(double(b.lo[a]), double(b.hi[a]), ray_.o[a], ray_.inv_d[a], ray_.pad, te, tx);
            }
        }
        return te <= tx;
    }

    std::int32_t near_child(const Node& node) const { return ray_.d[node.axis] < 0 ? node.child[1] : node.child[0]; }

    // A ring buffer: pushing onto a full stack overwrites the oldest entry.
    void push(std::int32_t n) {
        stack_[top_] = n;
        top_ = (top_ + 1) % kStackSize;
        if (size_ == kStackSize)
            dropped_ = true;
        else
            ++size_;
    }
    std::int32_t pop() {
        top_ = (top_ + kStackSize - 1) % kStackSize;
        --size_;
        return stack_[top_];
    }

    // Everything up to and including the subtree of last_done_ is finished:
    // walk down to it from the root and defer each far sibling of the path
    // that comes after it. In pre-order the subtree holding last_done_ is the
    // child with the largest index not above it.
    void restart() {
        dropped_ = false;
        std::int32_t n = 0;
        while (n != last_done_) {
            const Node& node = nodes_[n];
            const std::int32_t c0 = node.child[0], c1 = node.child[1];
            const std::int32_t lo = c0 < c1 ? c0 : c1, hi = c0 < c1 ? c1 : c0;
            const std::int32_t branch = (hi >= 0 && hi <= last_done_) ? hi : lo;
            if (branch < 0) return;  // not a node of this tree: nothing left
            const std::int32_t near = near_child(node);
            if (branch == near) {
                const std::int32_t far = node.child[near == c0 ? 1 : 0];
                if (far >= 0) push(far);
            }
            n = branch;
        }
    }

    const Node* nodes_;
    TraversalRay ray_;
    bool flat_[3] = {false, false, false};  // direction 0 on this axis
    double element_[3] = {0, 0, 0};         // the ray's grid element there
    std::int32_t stack_[kStackSize] = {};
    int top_ = 0, size_ = 0;
    bool dropped_ = false;
    std::int32_t last_done_ = -1;  // the last node whose subtree is finished
};

}  // namespace kdskip
