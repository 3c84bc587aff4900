// SPDX-License-Identifier: Apache-2.0
#pragma once
// How kdskip-mpi splits a volume among P processes (docs/distributed.md),
// without MPI so that the tests use the same code: recursive bisection of
// the longest axis of a grid of cells, P need not be a power of two; the
// bisection tree gives every camera a front-to-back order of the bricks.
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "kdskip/error.hpp"
#include "kdskip/tree.hpp"

namespace kdskip::mpi {

// A node of the bisection tree: a brick (ranks == 1) or a plane splitting
// ranks [rank_lo, rank_hi) into [rank_lo, rank_lo + (n / 2)) below it and
// the rest above.
struct BrickNode {
    Box box;  // cells
    int rank_lo = 0, rank_hi = 1;
    int axis = -1;  // -1: a brick
    std::int32_t plane = 0;
    int child[2] = {-1, -1};
};

struct Bricks {
    std::vector<BrickNode> nodes;  // nodes[0] is the root
    std::vector<Box> boxes;        // per rank: the cells it owns
};

// Splits a grid of `grid` cells among `ranks` bricks: each node's longest
// axis (ties: x, then y, then z), at the cell that gives each side cells in
// proportion to its ranks. Throws when some brick would get no cell.
inline Bricks bisect(const std::array<std::int64_t, 3>& grid, int ranks) {
    Bricks b;
    b.boxes.resize(std::size_t(ranks));
    Box root;
    for (int a = 0; a < 3; ++a) root.hi[std::size_t(a)] = std::int32_t(grid[std::size_t(a)]);
    struct Rec {
        Bricks& b;
        int split(const Box& box, int lo, int hi) {
            const int at = int(b.nodes.size());
            b.nodes.push_back(BrickNode{box, lo, hi});
            if (hi - lo == 1) {
                b.boxes[std::size_t(lo)] = box;
                return at;
            }
            int axis = 0;
            for (int a = 1; a < 3; ++a)
                if (box.extent(a) > box.extent(axis)) axis = a;
            const int n = hi - lo, below = n / 2;
            const std::int64_t len = box.extent(axis);
            if (len < n)
                throw Error("cannot split " + std::to_string(len) + " cells among " + std::to_string(n) +
                            " processes: the volume is too small for this many");
            const std::int32_t plane =
                box.lo[std::size_t(axis)] + std::int32_t(std::llround(double(len) * below / n));
            Box l = box, r = box;
            l.hi[std::size_t(axis)] = plane;
            r.lo[std::size_t(axis)] = plane;
            b.nodes[std::size_t(at)].axis = axis;
            b.nodes[std::size_t(at)].plane = plane;
            const int c0 = split(l, lo, lo + below);
            const int c1 = split(r, lo + below, hi);
            b.nodes[std::size_t(at)].child[0] = c0;
            b.nodes[std::size_t(at)].child[1] = c1;
            return at;
        }
    } rec{b};
    for (int a = 0; a < 3; ++a)
        if (grid[std::size_t(a)] < 1) throw Error("the volume has no cells to split");
    rec.split(root, 0, ranks);
    return b;
}

// The bricks front to back for rays that cross each plane from the side
// `eye` is on (a perspective eye, in cell coordinates), or, with `ortho`,
// for rays of direction `dir`: one order for every ray of the frame, since
// a ray crosses a plane once, from the eye's side (or along dir).
inline std::vector<int> visibility_order(const Bricks& b, const std::array<double, 3>& eye,
                                         const std::array<double, 3>& dir, bool ortho) {
    std::vector<int> order;
    std::vector<int> stack{0};
    while (!stack.empty()) {
        const BrickNode& n = b.nodes[std::size_t(stack.back())];
        stack.pop_back();
        if (n.axis < 0) {
            order.push_back(n.rank_lo);
            continue;
        }
        const std::size_t a = std::size_t(n.axis);
        const bool low_first = ortho ? dir[a] >= 0 : eye[a] < double(n.plane);
        // (pushed back to front: the front child is popped first)
        stack.push_back(n.child[low_first ? 1 : 0]);
        stack.push_back(n.child[low_first ? 0 : 1]);
    }
    return order;
}

}  // namespace kdskip::mpi
