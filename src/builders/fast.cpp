#include "builders/fast.hpp"

#include <omp.h>

#include <algorithm>
#include <bit>
#include <climits>

#include "builders/split.hpp"
#include "occupancy/row_kernels.hpp"
#include "util/parallel.hpp"
#include "util/timer.hpp"

namespace kdskip::detail {

namespace {

enum BlockState : std::uint8_t { kZero = 0, kFull = 1, kMixed = 2 };

// Calls fn(word index) for every set bit w in [w0, w1] of a row mask.
template <class Fn>
inline void for_each_word(const std::uint64_t* mask, std::int64_t w0, std::int64_t w1, Fn&& fn) {
    for (std::int64_t m = w0 >> 6; m <= (w1 >> 6); ++m) {
        std::uint64_t bits = mask[m];
        if (m == (w0 >> 6)) bits &= ~std::uint64_t{0} << (w0 & 63);
        if (m == (w1 >> 6)) bits &= ~std::uint64_t{0} >> (63 - (w1 & 63));
        while (bits) {
            fn(m * 64 + std::countr_zero(bits));
            bits &= bits - 1;
        }
    }
}

}  // namespace

FastBuilder::FastBuilder(int threads) : Builder(threads), scratch_(std::size_t(threads)), arenas_(std::size_t(threads)) {}

void FastBuilder::do_prepare() {
    grid_ = grid_dims(volume_->dims(), mode_);
    blocks_ = {(grid_[0] + kBlockX - 1) / kBlockX, (grid_[1] + kBlockY - 1) / kBlockY,
               (grid_[2] + kBlockZ - 1) / kBlockZ};
    const std::int64_t nblocks = blocks_[0] * blocks_[1] * blocks_[2];
    row_words_ = 2 * ((grid_[0] + 63) / 64);
    mask_words_ = (row_words_ + 63) / 64;
    const std::int64_t rows = grid_[1] * grid_[2];
    const std::size_t tsize = scalar_size(volume_->type());
    range_lo_.assign(std::size_t(nblocks) * tsize, std::byte{0});
    range_hi_.assign(std::size_t(nblocks) * tsize, std::byte{0});
    has_nan_.assign(std::size_t(nblocks), 0);
    state_.assign(std::size_t(nblocks), kZero);
    bits_.assign(std::size_t(rows * row_words_), 0);
    row_mask_.assign(std::size_t(rows * mask_words_), 0);
    dispatch_scalar(volume_->type(), [&](auto t) { prepare_ranges<decltype(t)>(); });
}

// Value range (NaNs skipped, noted) of the voxels each block's cells touch.
template <class T>
void FastBuilder::prepare_ranges() {
    const T* v = volume_->as<T>();
    const Dims& d = volume_->dims();
    const std::int64_t overlap = mode_ == Mode::Cell ? 1 : 0;
    T* lo = reinterpret_cast<T*>(range_lo_.data());
    T* hi = reinterpret_cast<T*>(range_hi_.data());
    par::parallel_for(0, blocks_[1] * blocks_[2], threads_, [&](std::int64_t column) {
        const std::int64_t by = column % blocks_[1], bz = column / blocks_[1];
        const std::int64_t first = column * blocks_[0];
        for (std::int64_t bx = 0; bx < blocks_[0]; ++bx) {
            lo[first + bx] = range_init_lo<T>();
            hi[first + bx] = range_init_hi<T>();
        }
        const std::int64_t z1 = std::min(d[2], (bz + 1) * kBlockZ + overlap);
        const std::int64_t y1 = std::min(d[1], (by + 1) * kBlockY + overlap);
        for (std::int64_t z = bz * kBlockZ; z < z1; ++z)
            for (std::int64_t y = by * kBlockY; y < y1; ++y) {
                const T* row = v + (z * d[1] + y) * d[0];
                for (std::int64_t bx = 0; bx < blocks_[0]; ++bx) {
                    const std::int64_t x1 = std::min(d[0], (bx + 1) * kBlockX + overlap);
                    T l = lo[first + bx], h = hi[first + bx];
                    bool nan = false;
                    for (std::int64_t x = bx * kBlockX; x < x1; ++x) {
                        const T value = row[x];
                        l = value < l ? value : l;
                        h = value > h ? value : h;
                        nan |= value != value;
                    }
                    lo[first + bx] = l;
                    hi[first + bx] = h;
                    has_nan_[std::size_t(first + bx)] |= nan;
                }
            }
    });
}

// TF -> bits. Blocks are decided from their ranges; only mixed ones read
// voxels. Block columns (all bx of 8x8 rows) go to threads whole, so a row's
// words and its mask have one writer. Returns the occupied cell count.
template <class T>
std::int64_t FastBuilder::classify(const TransferFunction& tf) {
    const VisibleBounds<T> bounds = make_bounds<T>(tf);
    const T* v = volume_->as<T>();
    const Dims& d = volume_->dims();
    const T* lo = reinterpret_cast<const T*>(range_lo_.data());
    const T* hi = reinterpret_cast<const T*>(range_hi_.data());
    const bool cell = mode_ == Mode::Cell;
    return par::parallel_reduce<std::int64_t>(
        0, blocks_[1] * blocks_[2], threads_, 0,
        [&](std::int64_t column) {
            const std::int64_t by = column % blocks_[1], bz = column / blocks_[1];
            const std::int64_t y0 = by * kBlockY, y1 = std::min(grid_[1], y0 + kBlockY);
            const std::int64_t z0 = bz * kBlockZ, z1 = std::min(grid_[2], z0 + kBlockZ);
            std::int64_t occupied = 0;
            for (std::int64_t bx = 0; bx < blocks_[0]; ++bx) {
                const std::size_t b = std::size_t(column * blocks_[0] + bx);
                const int n = int(std::min<std::int64_t>(kBlockX, grid_[0] - bx * kBlockX));
                const std::uint32_t valid = n == 32 ? ~0u : (1u << n) - 1;
                BlockState next = kMixed;
                if (!bounds.overlaps(lo[b], hi[b]))
                    next = kZero;
                else if (!has_nan_[b] && bounds.contains(lo[b], hi[b]))
                    next = kFull;
                if (next == kFull) occupied += std::int64_t(n) * (y1 - y0) * (z1 - z0);
                if (next != kMixed && next == state_[b]) continue;  // bits already right
                for (std::int64_t z = z0; z < z1; ++z)
                    for (std::int64_t y = y0; y < y1; ++y) {
                        const std::int64_t r = z * grid_[1] + y;
                        std::uint32_t word = next == kFull ? valid : 0;
                        if (next == kMixed) {
                            const T* r00 = v + (z * d[1] + y) * d[0] + bx * kBlockX;
                            word = cell ? classify_cells32(bounds, r00, r00 + d[0], r00 + d[0] * d[1],
                                                           r00 + d[0] * d[1] + d[0], n)
                                        : classify_voxels32(bounds, r00, n);
                            occupied += std::popcount(word);
                        }
                        bits_[std::size_t(r * row_words_ + bx)] = word;
                        std::uint64_t& m = row_mask_[std::size_t(r * mask_words_ + (bx >> 6))];
                        const std::uint64_t bit = std::uint64_t{1} << (bx & 63);
                        m = word ? (m | bit) : (m & ~bit);
                    }
                state_[b] = next;
            }
            return occupied;
        },
        [](std::int64_t a, std::int64_t b) { return a + b; });
}

// The heart of the split: one pass over the rows of box b gives, for every
// slice along axis a, the rectangle of its occupied cells (an empty Box if
// none) in s.slices[0 .. extent).
void FastBuilder::sweep(const Box& b, int a, Scratch& s) const {
    const std::int64_t x0 = b.lo[0], x1 = b.hi[0];
    const std::int64_t w0 = x0 >> 5, w1 = (x1 - 1) >> 5, nw = w1 - w0 + 1;
    const std::uint32_t first_mask = ~0u << (x0 & 31), last_mask = ~0u >> (31 - ((x1 - 1) & 31));
    const std::int32_t ny = b.extent(1), nz = b.extent(2);
    const bool need_y = a != 2, need_z = a != 1;
    if (need_y) s.by_y.assign(std::size_t(ny * nw), 0);
    if (need_z) s.by_z.assign(std::size_t(nz * nw), 0);
    if (a == 1) {
        s.lo_a.assign(std::size_t(ny), INT_MAX);
        s.hi_a.assign(std::size_t(ny), INT_MIN);
    } else if (a == 2) {
        s.lo_a.assign(std::size_t(nz), INT_MAX);
        s.hi_a.assign(std::size_t(nz), INT_MIN);
    }
    for (std::int32_t z = b.lo[2]; z < b.hi[2]; ++z)
        for (std::int32_t y = b.lo[1]; y < b.hi[1]; ++y) {
            const std::int64_t r = std::int64_t(z) * grid_[1] + y;
            const std::uint32_t* row = bits_.data() + r * row_words_;
            std::uint32_t any = 0;
            std::uint32_t* oy = need_y ? s.by_y.data() + std::int64_t(y - b.lo[1]) * nw - w0 : nullptr;
            std::uint32_t* oz = need_z ? s.by_z.data() + std::int64_t(z - b.lo[2]) * nw - w0 : nullptr;
            for_each_word(row_mask_.data() + r * mask_words_, w0, w1, [&](std::int64_t w) {
                std::uint32_t word = row[w];
                if (w == w0) word &= first_mask;
                if (w == w1) word &= last_mask;
                any |= word;
                if (need_y) oy[w] |= word;
                if (need_z) oz[w] |= word;
            });
            if (!any) continue;
            if (a == 1) {
                auto& l = s.lo_a[std::size_t(y - b.lo[1])];
                l = std::min(l, z);
                s.hi_a[std::size_t(y - b.lo[1])] = z + 1;
            } else if (a == 2) {
                auto& l = s.lo_a[std::size_t(z - b.lo[2])];
                l = std::min(l, y);
                s.hi_a[std::size_t(z - b.lo[2])] = y + 1;
            }
        }

    const std::int32_t len = b.extent(a);
    s.slices.assign(std::size_t(len), kEmptyBox);
    // x extent of one OR-ed row of words, or false if empty.
    auto x_extent = [&](const std::uint32_t* words, std::int32_t& xl, std::int32_t& xh) {
        std::int64_t i = 0;
        while (i < nw && !words[i]) ++i;
        if (i == nw) return false;
        std::int64_t j = nw - 1;
        while (!words[j]) --j;
        xl = std::int32_t((w0 + i) * 32 + std::countr_zero(words[i]));
        xh = std::int32_t((w0 + j) * 32 + 31 - std::countl_zero(words[j]) + 1);
        return true;
    };
    if (a == 1 || a == 2) {
        const std::vector<std::uint32_t>& ors = a == 1 ? s.by_y : s.by_z;
        const int other = a == 1 ? 2 : 1;  // the axis lo_a / hi_a describe
        for (std::int32_t i = 0; i < len; ++i) {
            std::int32_t xl, xh;
            if (!x_extent(ors.data() + std::int64_t(i) * nw, xl, xh)) continue;
            Box& sl = s.slices[std::size_t(i)];
            sl.lo[0] = xl;
            sl.hi[0] = xh;
            sl.lo[a] = b.lo[a] + i;
            sl.hi[a] = b.lo[a] + i + 1;
            sl.lo[other] = s.lo_a[std::size_t(i)];
            sl.hi[other] = s.hi_a[std::size_t(i)];
        }
        return;
    }
    // a == 0: per x slice, the first and last y (and z) whose OR-ed row has
    // bit x: walk the rows in order and note bits not seen before.
    auto first_last = [&](const std::vector<std::uint32_t>& ors, std::int32_t n, std::int32_t base, int axis) {
        s.seen.assign(std::size_t(nw), 0);
        for (std::int32_t i = 0; i < n; ++i)
            for (std::int64_t w = 0; w < nw; ++w) {
                std::uint32_t fresh = ors[std::size_t(i * nw + w)] & ~s.seen[std::size_t(w)];
                s.seen[std::size_t(w)] |= fresh;
                while (fresh) {
                    const std::int64_t x = (w0 + w) * 32 + std::countr_zero(fresh) - x0;
                    s.slices[std::size_t(x)].lo[axis] = base + i;
                    fresh &= fresh - 1;
                }
            }
        s.seen.assign(std::size_t(nw), 0);
        for (std::int32_t i = n - 1; i >= 0; --i)
            for (std::int64_t w = 0; w < nw; ++w) {
                std::uint32_t fresh = ors[std::size_t(i * nw + w)] & ~s.seen[std::size_t(w)];
                s.seen[std::size_t(w)] |= fresh;
                while (fresh) {
                    const std::int64_t x = (w0 + w) * 32 + std::countr_zero(fresh) - x0;
                    Box& sl = s.slices[std::size_t(x)];
                    sl.hi[axis] = base + i + 1;
                    sl.lo[0] = std::int32_t(x0 + x);
                    sl.hi[0] = std::int32_t(x0 + x + 1);
                    fresh &= fresh - 1;
                }
            }
    };
    first_last(s.by_y, ny, b.lo[1], 1);
    first_last(s.by_z, nz, b.lo[2], 2);
}

FastBuilder::TmpNode* FastBuilder::new_node(const Box& b) {
    auto& arena = arenas_[std::size_t(omp_get_thread_num())];
    arena.emplace_back();
    arena.back().box = b;
    return &arena.back();
}

void FastBuilder::split_node(TmpNode* n, const TreeParams& params, std::int64_t v_root) {
    const Box b = n->box;
    const int a = split_axis(b);
    if (leaf_before_planes(b, a, v_root, params)) return;
    Scratch& s = scratch_[std::size_t(omp_get_thread_num())];
    sweep(b, a, s);
    // Prefix and suffix unions of the slices at every candidate plane.
    const std::int32_t len = b.extent(a), planes = len / params.dl;
    s.lower.assign(std::size_t(std::max(planes, 1)), kEmptyBox);
    s.upper.assign(std::size_t(std::max(planes, 1)), kEmptyBox);
    Box acc = kEmptyBox;
    for (std::int32_t k = 1; k < planes; ++k) {
        for (std::int32_t i = (k - 1) * params.dl; i < k * params.dl; ++i) acc = box_union(acc, s.slices[std::size_t(i)]);
        s.lower[std::size_t(k)] = acc;
    }
    acc = kEmptyBox;
    std::int32_t i = len - 1;
    for (std::int32_t k = planes - 1; k >= 1; --k) {
        for (; i >= k * params.dl; --i) acc = box_union(acc, s.slices[std::size_t(i)]);
        s.upper[std::size_t(k)] = acc;
    }
    const PlaneChoice choice = choose_plane(b, a, params, [&](std::int32_t k, std::int32_t) {
        return std::pair<Box, Box>{s.lower[std::size_t(k)], s.upper[std::size_t(k)]};
    });
    if (!choice.found) return;
    n->axis = a;
    n->split = choice.plane;
    const Box kids[2] = {choice.lower, choice.upper};
    for (int c = 0; c < 2; ++c) {
        if (kids[c].empty()) continue;
        TmpNode* child = n->child[c] = new_node(kids[c]);
        // Subtrees over many rows are worth a task; small ones run inline.
        const bool big = std::int64_t(kids[c].extent(1)) * kids[c].extent(2) >= 4096;
        if (threads_ > 1 && big) {
#pragma omp task firstprivate(child) default(shared)
            split_node(child, params, v_root);
        } else {
            split_node(child, params, v_root);
        }
    }
}

std::int32_t FastBuilder::emit(const TmpNode* n, Tree& tree) const {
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

Tree FastBuilder::do_build(const TransferFunction& tf, const TreeParams& params) {
    Tree tree;
    tree.grid_dims = grid_;
    Stopwatch watch;
    if (grid_[0] == 0 || grid_[1] == 0 || grid_[2] == 0) {
        times_.classify = watch.lap();
        return tree;
    }
    tree.occupied = dispatch_scalar(volume_->type(), [&](auto t) { return classify<decltype(t)>(tf); });
    times_.classify = watch.lap();
    times_.index = watch.lap();  // the bit grid and its row masks are the index
    if (tree.occupied == 0) {
        times_.split = watch.lap();
        return tree;
    }
    for (auto& a : arenas_) a.clear();
    // Root: the union of all slices of the grid.
    const Box grid{{0, 0, 0}, {std::int32_t(grid_[0]), std::int32_t(grid_[1]), std::int32_t(grid_[2])}};
    Scratch& s = scratch_[0];
    sweep(grid, 1, s);
    Box root = kEmptyBox;
    for (const Box& sl : s.slices) root = box_union(root, sl);
    TmpNode* top = nullptr;
    if (threads_ > 1) {
#pragma omp parallel num_threads(threads_)
#pragma omp single
        {
            top = new_node(root);
            split_node(top, params, root.volume());
        }
    } else {
        top = new_node(root);
        split_node(top, params, root.volume());
    }
    emit(top, tree);
    times_.split = watch.lap();
    return tree;
}

std::size_t FastBuilder::aux_bytes() const {
    return range_lo_.capacity() + range_hi_.capacity() + has_nan_.capacity() + state_.capacity() +
           bits_.capacity() * sizeof(std::uint32_t) + row_mask_.capacity() * sizeof(std::uint64_t);
}

}  // namespace kdskip::detail
