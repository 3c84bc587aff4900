// SPDX-License-Identifier: Apache-2.0
// The fast builder's level-by-level split (fast_split.hpp), compiled once
// per SIMD target by hwy/foreach_target.h and dispatched once per build.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "builders/fast_split.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <algorithm>
#include <bit>
#include <climits>

#include "builders/fast_split.hpp"
#include "builders/fast_tuning.hpp"
#include "builders/split.hpp"
#include "occupancy/cell_bit_grid-inl.h"
#include "util/parallel.hpp"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

using detail::CellBitGrid;
using Splitter = detail::LevelSplitter;
using TmpNode = Splitter::TmpNode;
using Scratch = Splitter::Scratch;
constexpr std::int32_t kPad = Splitter::kPad;
constexpr std::int32_t kBlockY = CellBitGrid::kBlockY, kBlockZ = CellBitGrid::kBlockZ;

// The empty box of the sweep: the identity of min / max unions (empty() is
// true for it, its volume 0, as for kEmptyBox).
constexpr Box kNoCells{{INT_MAX, INT_MAX, INT_MAX}, {INT_MIN, INT_MIN, INT_MIN}};

// The heart of the split: one pass over the blocks of box b gives, for
// every slice along axis a, the rectangle of its occupied cells (an empty
// Box if none) in s.slices[0 .. extent). Three steps, so that a large node
// can spread the middle one over threads: init, accumulate over block
// layers [bz_begin, bz_end) (one scratch per node and thread, merged), slices.
void sweep_init(const Box& b, int a, Scratch& s) {
    const std::int64_t nw = ((b.hi[0] - 1) >> 5) - (b.lo[0] >> 5) + 1;
    const std::int32_t ny = b.extent(1) + 2 * kPad, nz = b.extent(2) + 2 * kPad;
    if (a != 2) s.by_y.assign(std::size_t(ny * nw), 0);
    if (a != 1) s.z_rows.assign(std::size_t(4 * nz * nw), 0);
    if (a != 0) {
        s.lo_a.assign(std::size_t(a == 1 ? ny : nz), INT_MAX);
        s.hi_a.assign(std::size_t(a == 1 ? ny : nz), INT_MIN);
    }
}

void sweep_merge(const Scratch& from, Scratch& into, int a) {
    if (a != 2)
        for (std::size_t i = 0; i < into.by_y.size(); ++i) into.by_y[i] |= from.by_y[i];
    if (a != 1)
        for (std::size_t i = 0; i < into.z_rows.size(); ++i) into.z_rows[i] |= from.z_rows[i];
    if (a != 0)
        for (std::size_t i = 0; i < into.lo_a.size(); ++i) {
            into.lo_a[i] = std::min(into.lo_a[i], from.lo_a[i]);
            into.hi_a[i] = std::max(into.hi_a[i], from.hi_a[i]);
        }
}

void sweep_blocks(const CellBitGrid& grid, const Box& b, int a, Scratch& s, std::int32_t bz_begin, std::int32_t bz_end) {
    static_assert(kBlockY == 4 && kBlockZ == 4, "the sweep is written for blocks of 4x4 rows");
    const std::int64_t x0 = b.lo[0], x1 = b.hi[0];
    const std::int64_t w0 = x0 >> 5, w1 = (x1 - 1) >> 5;
    const std::uint32_t first_mask = ~0u << (x0 & 31), last_mask = ~0u >> (31 - ((x1 - 1) & 31));
    const bool need_y = a != 2, need_z = a != 1;
    const std::int64_t y_stride = b.extent(1) + 2 * kPad, z_stride = b.extent(2) + 2 * kPad;
    // Everything the loops touch, in locals: the SIMD stores below may alias
    // any memory, members and vector internals included, which would
    // otherwise be reloaded after each one.
    const std::int64_t blocks_y = grid.blocks()[1];
    std::uint32_t* const by_y = s.by_y.data();
    std::uint32_t* const z_rows = s.z_rows.data();
    std::int32_t* const lo_a = s.lo_a.data();
    std::int32_t* const hi_a = s.hi_a.data();
    // Which of a block's rows (bit 4 * zz + yy) lie inside the node: the
    // product of its y rows and its z rows inside.
    auto rows_inside = [](std::int32_t first, std::int32_t lo, std::int32_t hi) {  // bits of rows first + 0..3 in [lo, hi)
        std::uint32_t m = 0;
        for (std::int32_t i = 0; i < 4; ++i) m |= (first + i >= lo && first + i < hi) ? 1u << i : 0u;
        return m;
    };
    for (std::int32_t bz = bz_begin; bz < bz_end; ++bz) {
        const std::uint32_t z_in = rows_inside(bz * kBlockZ, b.lo[2], b.hi[2]);
        std::uint32_t z_spread = 0;  // z_in with each bit widened to a nibble
        for (std::int32_t zz = 0; zz < kBlockZ; ++zz) z_spread |= (z_in >> zz & 1u) ? 0xfu << (4 * zz) : 0u;
        for (std::int32_t by = b.lo[1] / kBlockY; by <= (b.hi[1] - 1) / kBlockY; ++by) {
            const std::int64_t column_index = std::int64_t(bz) * blocks_y + by;
            const std::uint64_t* const mask = grid.column_mask(column_index);
            if (!CellBitGrid::any_nonzero(mask, w0, w1)) continue;  // most columns of a sparse volume
            const std::uint32_t rows_in = z_spread & (rows_inside(by * kBlockY, b.lo[1], b.hi[1]) * 0x1111u);
            const RowsInside inside(rows_in);
            // Index of the block's first y (z) row in the scratch runs; >= 1 thanks to the slack.
            const std::int64_t y_at = by * kBlockY - b.lo[1] + kPad, z_at = bz * kBlockZ - b.lo[2] + kPad;
            const CellBitGrid::Block* column = grid.column_blocks(column_index);
            std::uint32_t column_rows = 0;  // non-empty rows of the column's blocks, masked
            CellBitGrid::for_each_nonzero(mask, w0, w1, [&](std::int64_t w) {
                std::uint32_t xmask = ~0u;
                if (w == w0) xmask &= first_mask;
                if (w == w1) xmask &= last_mask;
                const std::int64_t wi = w - w0;
                column_rows |= sweep_block(column[w], inside, xmask, need_y, need_z, a != 0,
                                           need_y ? by_y + wi * y_stride + y_at : nullptr,
                                           need_z ? z_rows + 4 * (wi * z_stride + z_at) : nullptr);
            });
            // Ranges of the other axis per slice: independent of x, so once per column.
            if (a == 1) {
                for (std::int32_t yy = 0; yy < kBlockY; ++yy) {
                    // z bits of the non-empty rows (yy, *): bits yy, yy + 4, yy + 8, yy + 12.
                    std::uint32_t g = (column_rows >> yy) & 0x1111u;
                    g = (g | g >> 3) & 0x0303u;
                    g = (g | g >> 6) & 0xfu;
                    if (!g) continue;
                    const std::size_t i = std::size_t(y_at + yy);
                    lo_a[i] = std::min(lo_a[i], bz * kBlockZ + std::countr_zero(g));
                    hi_a[i] = std::max(hi_a[i], bz * kBlockZ + 32 - std::countl_zero(g));
                }
            } else if (a == 2) {
                for (std::int32_t zz = 0; zz < kBlockZ; ++zz) {
                    const std::uint32_t g = (column_rows >> (zz * kBlockY)) & 0xfu;
                    if (!g) continue;
                    const std::size_t i = std::size_t(z_at + zz);
                    lo_a[i] = std::min(lo_a[i], by * kBlockY + std::countr_zero(g));
                    hi_a[i] = std::max(hi_a[i], by * kBlockY + 32 - std::countl_zero(g));
                }
            }
        }
    }
}

// by_z from z_rows: the OR of each entry's 4 words.
void reduce_z_rows(Scratch& s) {
    const QuadTag q;
    s.by_z.resize(s.z_rows.size() / 4);
    std::size_t i = 0;
    for (; i + hn::MaxLanes(q) <= s.by_z.size(); i += hn::MaxLanes(q)) {
        hn::Vec<QuadTag> r0, r1, r2, r3;  // lane k of r_j: word j of entry i + k
        hn::LoadInterleaved4(q, s.z_rows.data() + 4 * i, r0, r1, r2, r3);
        hn::StoreU(hn::Or(hn::Or(r0, r1), hn::Or(r2, r3)), q, s.by_z.data() + i);
    }
    for (; i < s.by_z.size(); ++i) {
        const std::uint32_t* w = s.z_rows.data() + 4 * i;
        s.by_z[i] = w[0] | w[1] | w[2] | w[3];
    }
}

void sweep_slices(const Box& b, int a, Scratch& s) {
    if (a != 1) reduce_z_rows(s);
    const std::int64_t x0 = b.lo[0];
    const std::int64_t w0 = x0 >> 5, nw = ((b.hi[0] - 1) >> 5) - w0 + 1;
    const std::int32_t ny = b.extent(1), nz = b.extent(2);
    const std::int32_t len = b.extent(a);
    s.slices.assign(std::size_t(len), kNoCells);
    // x extent of one OR-ed row of words (word k at words[k * stride]), or
    // false if empty.
    auto x_extent = [&](const std::uint32_t* words, std::int64_t stride, std::int32_t& xl, std::int32_t& xh) {
        std::int64_t i = 0;
        while (i < nw && !words[i * stride]) ++i;
        if (i == nw) return false;
        std::int64_t j = nw - 1;
        while (!words[j * stride]) --j;
        xl = std::int32_t((w0 + i) * 32 + std::countr_zero(words[i * stride]));
        xh = std::int32_t((w0 + j) * 32 + 31 - std::countl_zero(words[j * stride]) + 1);
        return true;
    };
    if (a == 1 || a == 2) {
        const std::vector<std::uint32_t>& ors = a == 1 ? s.by_y : s.by_z;
        const int other = a == 1 ? 2 : 1;  // the axis lo_a / hi_a describe
        for (std::int32_t i = 0; i < len; ++i) {
            std::int32_t xl, xh;
            if (!x_extent(ors.data() + kPad + i, len + 2 * kPad, xl, xh)) continue;
            Box& sl = s.slices[std::size_t(i)];
            sl.lo[0] = xl;
            sl.hi[0] = xh;
            sl.lo[a] = b.lo[a] + i;
            sl.hi[a] = b.lo[a] + i + 1;
            sl.lo[other] = s.lo_a[std::size_t(kPad + i)];
            sl.hi[other] = s.hi_a[std::size_t(kPad + i)];
        }
        return;
    }
    // a == 0: per x slice, the first and last y (and z) whose OR-ed row has
    // bit x. Per word of x, walk its rows from either end and note bits not
    // seen before, stopping once every bit the word has at all is found.
    auto first_last = [&](const std::vector<std::uint32_t>& ors, std::int32_t n, std::int32_t base, int axis) {
        for (std::int64_t w = 0; w < nw; ++w) {
            const std::uint32_t* run = ors.data() + w * (n + 2 * kPad) + kPad;
            std::uint32_t all = 0;
            for (std::int32_t i = 0; i < n; ++i) all |= run[i];
            std::uint32_t seen = 0;
            for (std::int32_t i = 0; seen != all; ++i)
                for (std::uint32_t fresh = run[i] & ~seen; fresh; fresh &= fresh - 1) {
                    seen |= fresh & -fresh;
                    const std::int64_t x = (w0 + w) * 32 + std::countr_zero(fresh) - x0;
                    s.slices[std::size_t(x)].lo[axis] = base + i;
                }
            seen = 0;
            for (std::int32_t i = n - 1; seen != all; --i)
                for (std::uint32_t fresh = run[i] & ~seen; fresh; fresh &= fresh - 1) {
                    seen |= fresh & -fresh;
                    const std::int64_t x = (w0 + w) * 32 + std::countr_zero(fresh) - x0;
                    Box& sl = s.slices[std::size_t(x)];
                    sl.hi[axis] = base + i + 1;
                    sl.lo[0] = std::int32_t(x0 + x);
                    sl.hi[0] = std::int32_t(x0 + x + 1);
                }
        }
    };
    first_last(s.by_y, ny, b.lo[1], 1);
    first_last(s.by_z, nz, b.lo[2], 2);
}

// With s.slices the sweep of n along axis a: prefix and suffix unions of the
// slices at every candidate plane, the spec's choice, the children.
// New nodes come from the arena of participant `worker`.
void choose_children(Splitter& sp, TmpNode* n, int a, Scratch& s, const TreeParams& params, int worker) {
    const Box& b = n->box;
    const std::int32_t len = b.extent(a), planes = len / params.dl;
    s.lower.assign(std::size_t(std::max(planes, 1)), kNoCells);
    s.upper.assign(std::size_t(std::max(planes, 1)), kNoCells);
    // Empty slices are kNoCells, so a union is six min/max, no tests.
    auto grow = [](Box& acc, const Box& x) {
        for (int i = 0; i < 3; ++i) {
            acc.lo[i] = std::min(acc.lo[i], x.lo[i]);
            acc.hi[i] = std::max(acc.hi[i], x.hi[i]);
        }
    };
    Box acc = kNoCells;
    for (std::int32_t k = 1; k < planes; ++k) {
        for (std::int32_t i = (k - 1) * params.dl; i < k * params.dl; ++i) grow(acc, s.slices[std::size_t(i)]);
        s.lower[std::size_t(k)] = acc;
    }
    acc = kNoCells;
    std::int32_t i = len - 1;
    for (std::int32_t k = planes - 1; k >= 1; --k) {
        for (; i >= k * params.dl; --i) grow(acc, s.slices[std::size_t(i)]);
        s.upper[std::size_t(k)] = acc;
    }
    const detail::PlaneChoice choice = detail::choose_plane(b, a, params, [&](std::int32_t k, std::int32_t) {
        return std::pair<Box, Box>{s.lower[std::size_t(k)], s.upper[std::size_t(k)]};
    });
    if (!choice.found) return;
    n->axis = a;
    n->split = choice.plane;
    if (!choice.lower.empty()) n->child[0] = sp.new_node(choice.lower, worker);
    if (!choice.upper.empty()) n->child[1] = sp.new_node(choice.upper, worker);
}

// The sweeps of the level in sp.level and their shares (block layers of
// one sweep); none once every node is a leaf.
void plan_level(Splitter& sp, int threads, const TreeParams& params, std::int64_t v_root) {
    using namespace detail::fast_tuning;
    sp.sweeps.clear();
    sp.shares.clear();
    for (TmpNode* n : sp.level) {
        const int a = split_axis(n->box);
        if (detail::leaf_before_planes(n->box, a, v_root, params)) continue;
        const std::int32_t bz0 = n->box.lo[2] / kBlockZ, bz1 = (n->box.hi[2] - 1) / kBlockZ + 1;
        const std::int64_t columns = std::int64_t(bz1 - bz0) * ((n->box.hi[1] - 1) / kBlockY - n->box.lo[1] / kBlockY + 1);
        const std::int64_t cut = threads == 1 ? 1
                                              : std::clamp<std::int64_t>(columns / kColumnsPerShare, 1,
                                                                         std::min<std::int64_t>(bz1 - bz0, kMaxSharesPerThread * threads));
        sp.sweeps.push_back(Splitter::Sweep{n, a});
        for (std::int64_t k = 0; k < cut; ++k)
            sp.shares.push_back(Splitter::Share{std::int32_t(sp.sweeps.size() - 1), std::int32_t(bz0 + (bz1 - bz0) * k / cut),
                                                std::int32_t(bz0 + (bz1 - bz0) * (k + 1) / cut)});
    }
    // One scratch per (sweep, participant): a participant accumulates all
    // its shares of a sweep into one, so a sweep merges at most `threads`.
    const std::size_t slots = sp.sweeps.size() * std::size_t(threads);
    if (sp.scratch.size() < slots) sp.scratch.resize(slots);
    sp.scratch_used.assign(slots, 0);
}

// Every node of a level is swept at once, large nodes cut into shares of
// block layers, so that all threads stay busy whether a level holds one
// large node or many small ones: two parallel loops a level (the shares,
// then per sweep the merge and the choice of children), whose chunks any
// participant may claim, so that a thread the system deschedules holds up
// no level.
void SplitLevels(Splitter& sp, const CellBitGrid& grid, TmpNode* root, const TreeParams& params, int threads) {
    const std::int64_t v_root = root->box.volume();
    // Levels of a small tree hold less work than the handing out costs.
    if (v_root < detail::fast_tuning::kMinRootCellsForThreads) threads = 1;
    sp.level.assign(1, root);
    while (true) {
        plan_level(sp, threads, params, v_root);
        if (sp.sweeps.empty()) break;
        par::parallel_for(0, std::int64_t(sp.shares.size()), threads, [&](std::int64_t i) {
            const Splitter::Share& sh = sp.shares[std::size_t(i)];
            const Splitter::Sweep& sw = sp.sweeps[std::size_t(sh.sweep)];
            const std::size_t slot = std::size_t(sh.sweep) * std::size_t(threads) + std::size_t(par::this_worker());
            if (!sp.scratch_used[slot]) {
                sweep_init(sw.node->box, sw.axis, sp.scratch[slot]);
                sp.scratch_used[slot] = 1;
            }
            sweep_blocks(grid, sw.node->box, sw.axis, sp.scratch[slot], sh.bz_begin, sh.bz_end);
        });
        par::parallel_for(0, std::int64_t(sp.sweeps.size()), threads, [&](std::int64_t i) {
            const Splitter::Sweep& sw = sp.sweeps[std::size_t(i)];
            Scratch* s = nullptr;  // the first slot used; the others merged into it
            for (std::size_t t = 0; t < std::size_t(threads); ++t) {
                const std::size_t slot = std::size_t(i) * std::size_t(threads) + t;
                if (!sp.scratch_used[slot]) continue;
                if (s)
                    sweep_merge(sp.scratch[slot], *s, sw.axis);
                else
                    s = &sp.scratch[slot];
            }
            sweep_slices(sw.node->box, sw.axis, *s);
            choose_children(sp, sw.node, sw.axis, *s, params, par::this_worker());
        });
        sp.level.clear();
        for (const Splitter::Sweep& sw : sp.sweeps)
            for (TmpNode* child : sw.node->child)
                if (child) sp.level.push_back(child);
    }
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "util/simd.hpp"

namespace kdskip {
HWY_EXPORT(SplitLevels);

namespace detail {

void LevelSplitter::build(const CellBitGrid& grid, const Box& root, const TreeParams& params, int threads, Tree& tree) {
    for (auto& a : arenas_) a.clear();
    TmpNode* top = new_node(root, 0);
    simd::init();
    HWY_DYNAMIC_DISPATCH(SplitLevels)(*this, grid, top, params, threads);
    emit(top, tree);
}

std::int32_t LevelSplitter::emit(const TmpNode* n, Tree& tree) const {
    const auto index = std::int32_t(tree.nodes.size());
    tree.nodes.push_back(Node{n->box, n->axis, n->split});
    if (!n->child[0] && !n->child[1]) tree.leaves.push_back(n->box);
    for (int c = 0; c < 2; ++c)
        if (n->child[c]) {
            const std::int32_t i = emit(n->child[c], tree);
            tree.nodes[std::size_t(index)].child[c] = i;
        }
    return index;
}

}  // namespace detail
}  // namespace kdskip
#endif  // HWY_ONCE
