// SPDX-License-Identifier: Apache-2.0
// The fast builder's prepare and classify phases (fast_classify.hpp),
// compiled once per SIMD target by hwy/foreach_target.h and dispatched once
// per phase.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "builders/fast_classify.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <algorithm>
#include <functional>
#include <optional>
#include <type_traits>
#include <utility>

#include "builders/fast_classify.hpp"
#include "occupancy/bounds.hpp"
#include "occupancy/cell_bit_grid-inl.h"
#include "occupancy/row_kernels-inl.h"
#include "util/parallel.hpp"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

using detail::BlockRanges;
using detail::BlockState;
using detail::CellBitGrid;
using detail::Classified;

// Value range (NaNs skipped, noted) of the voxels each block's cells touch.
template <class T>
void prepare_ranges(const Volume& volume, Mode mode, const CellBitGrid& grid, int threads, BlockRanges& r) {
    constexpr std::int64_t kBlockX = CellBitGrid::kBlockX, kBlockY = CellBitGrid::kBlockY, kBlockZ = CellBitGrid::kBlockZ;
    const T* v = volume.as<T>();
    const Dims& d = volume.dims();
    const auto& blocks = grid.blocks();
    const std::int64_t overlap = mode == Mode::Voxel ? 0 : 1;
    T* lo = reinterpret_cast<T*>(r.lo.data());
    T* hi = reinterpret_cast<T*>(r.hi.data());
    par::parallel_for(
        0, grid.columns(), threads, [&](std::int64_t column) {
        const std::int64_t by = column % blocks[1], bz = column / blocks[1];
        const std::int64_t first = column * blocks[0];
        for (std::int64_t bx = 0; bx < blocks[0]; ++bx) {
            lo[first + bx] = detail::range_init_lo<T>();
            hi[first + bx] = detail::range_init_hi<T>();
        }
        const std::int64_t z1 = std::min(d[2], (bz + 1) * kBlockZ + overlap);
        const std::int64_t y1 = std::min(d[1], (by + 1) * kBlockY + overlap);
        for (std::int64_t z = bz * kBlockZ; z < z1; ++z)
            for (std::int64_t y = by * kBlockY; y < y1; ++y) {
                const T* row = v + (z * d[1] + y) * d[0];
                for (std::int64_t bx = 0; bx < blocks[0]; ++bx) {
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
                    r.has_nan[std::size_t(first + bx)] |= nan;
                }
            }
        T cl = detail::range_init_lo<T>(), ch = detail::range_init_hi<T>();
        for (std::int64_t bx = 0; bx < blocks[0]; ++bx) {
            cl = std::min(cl, lo[first + bx]);
            ch = std::max(ch, hi[first + bx]);
        }
        reinterpret_cast<T*>(r.column_lo.data())[column] = cl;
        reinterpret_cast<T*>(r.column_hi.data())[column] = ch;
        },
        par::grain_for(grid.columns(), threads));
}

// Label mode: the distinct labels of the voxels each block's cells touch (its
// range's voxels), as dense ids value - first, the smallest label. Needs the
// ranges (prepare_ranges) for the volume's span; leaves the labels inactive
// for a span over kMaxLabelSpan or over kMaxMeanLabelsPerBlock labels a block.
template <class T>
void prepare_labels(const Volume& volume, const CellBitGrid& grid, int threads, BlockRanges& r) {
    constexpr std::int64_t kBlockX = CellBitGrid::kBlockX, kBlockY = CellBitGrid::kBlockY, kBlockZ = CellBitGrid::kBlockZ;
    detail::BlockLabels& labels = r.labels;
    const T* column_lo = reinterpret_cast<const T*>(r.column_lo.data());
    const T* column_hi = reinterpret_cast<const T*>(r.column_hi.data());
    const auto columns = grid.columns();
    const auto blocks = grid.blocks();
    if (columns == 0 || blocks[0] == 0) return;
    const std::int64_t first = *std::min_element(column_lo, column_lo + columns);
    const std::int64_t span = std::int64_t(*std::max_element(column_hi, column_hi + columns)) - first + 1;
    if (span > detail::BlockLabels::kMaxLabelSpan) return;
    const T* v = volume.as<T>();
    const Dims& d = volume.dims();
    // Per column its blocks' sorted label lists, one after the other, and
    // per block their length; joined in block order below.
    std::vector<std::vector<std::uint32_t>> column_ids(std::size_t(columns), std::vector<std::uint32_t>{});
    std::vector<std::int64_t> count(std::size_t(grid.block_count()), 0);
    par::parallel_for(
        0, columns, threads, [&](std::int64_t column) {
        const std::int64_t by = column % blocks[1], bz = column / blocks[1];
        const std::int64_t z1 = std::min(d[2], (bz + 1) * kBlockZ + 1), y1 = std::min(d[1], (by + 1) * kBlockY + 1);
        auto& ids = column_ids[std::size_t(column)];
        for (std::int64_t bx = 0; bx < blocks[0]; ++bx) {
            const std::size_t start = ids.size();
            const std::int64_t x0 = bx * kBlockX, x1 = std::min(d[0], x0 + kBlockX + 1);
            for (std::int64_t z = bz * kBlockZ; z < z1; ++z)
                for (std::int64_t y = by * kBlockY; y < y1; ++y) {
                    const T* row = v + (z * d[1] + y) * d[0];
                    for (std::int64_t x = x0; x < x1; ++x) {
                        const auto id = std::uint32_t(std::int64_t(row[x]) - first);
                        if (ids.size() == start || ids.back() != id) ids.push_back(id);  // runs of a label: once
                    }
                }
            std::sort(ids.begin() + std::ptrdiff_t(start), ids.end());
            ids.erase(std::unique(ids.begin() + std::ptrdiff_t(start), ids.end()), ids.end());
            count[std::size_t(column * blocks[0] + bx)] = std::int64_t(ids.size() - start);
        }
        },
        par::grain_for(columns, threads));
    std::int64_t total = 0;
    for (const std::int64_t n : count) total += n;
    if (total > detail::BlockLabels::kMaxMeanLabelsPerBlock * grid.block_count()) return;
    labels.first = first;
    labels.offsets.assign(count.size() + 1, 0);
    for (std::size_t b = 0; b < count.size(); ++b) labels.offsets[b + 1] = labels.offsets[b] + count[b];
    labels.ids.clear();
    labels.ids.reserve(std::size_t(labels.offsets.back()));
    for (auto& ids : column_ids) {
        labels.ids.insert(labels.ids.end(), ids.begin(), ids.end());
        std::vector<std::uint32_t>().swap(ids);
    }
    labels.visible.assign(std::size_t(span), 0);
    labels.changed.assign(std::size_t(span), 0);
    for (const std::uint32_t id : labels.ids) labels.visible[id] = 1;  // for now: present
    for (std::uint32_t id = 0; id < std::uint32_t(span); ++id)
        if (labels.visible[id]) labels.present.push_back(id);
    std::fill(labels.visible.begin(), labels.visible.end(), std::uint8_t{0});
    labels.fresh = true;
    labels.active = true;
}

void PrepareRanges(const Volume& volume, Mode mode, const CellBitGrid& grid, int threads, BlockRanges& ranges) {
    dispatch_scalar(volume.type(), [&](auto t) {
        using T = decltype(t);
        prepare_ranges<T>(volume, mode, grid, threads, ranges);
        if constexpr (std::is_integral_v<T>)
            if (mode == Mode::Label) prepare_labels<T>(volume, grid, threads, ranges);
    });
}

// Label mode: the visibility of every label of the volume under the TF's
// bounds, and which changed since the last classify (all, the first time).
// One merge of the sorted labels with the sorted bounds.
template <class T>
void update_label_visibility(const detail::VisibleBounds<T>& bounds, detail::BlockLabels& labels) {
    std::vector<std::pair<std::int64_t, std::int64_t>> visible;  // the bounds' integer ranges, sorted
    for (std::size_t i = 0; i < bounds.lo.size(); ++i)
        if (!(bounds.lo[i] > bounds.hi[i])) visible.emplace_back(bounds.lo[i], bounds.hi[i]);
    std::sort(visible.begin(), visible.end());
    std::size_t k = 0;
    for (const std::uint32_t id : labels.present) {
        const std::int64_t value = labels.first + id;
        while (k < visible.size() && visible[k].second < value) ++k;
        // Ranges below value are behind k for good (labels come in
        // order); any later one starting at or before value may hold it.
        bool on = false;
        for (std::size_t j = k; j < visible.size() && visible[j].first <= value; ++j) on = on || visible[j].second >= value;
        labels.changed[id] = labels.fresh || labels.visible[id] != std::uint8_t(on);
        labels.visible[id] = std::uint8_t(on);
    }
    labels.fresh = false;
}

// What classify_columns needs to know of a block: its next state, and for a
// mixed one whether its bits are right already (label mode: none of its
// labels changed visibility); `untouched`: not decided again at all (a
// classify against the previous TF whose change the block's range misses),
// its state and bits as they are, not counted.
struct Decision {
    detail::BlockState next;
    bool keep = false;
    bool untouched = false;
};

// Blocks are decided by `decide(b)`; only mixed ones not kept read voxels, by
// `kernel(r00, n)` (the bits of the n <= 32 cells from voxel r00 on). Block
// columns (all bx of 4x4 rows) go to threads whole; `skip(column)`: nothing
// to read or write in it. `touched` (if not null): 1 for each block whose
// bits may have changed (its state did, or it was read again).
template <class T, class Skip, class Decide, class Kernel>
Classified classify_columns(const Volume& volume, int threads, BlockRanges& r, CellBitGrid& grid,
                            std::vector<std::vector<std::int32_t>>& mixed_lists, const Skip& skip, const Decide& decide,
                            const Kernel kernel, std::uint8_t* touched = nullptr) {
    constexpr std::int64_t kBlockX = CellBitGrid::kBlockX, kBlockY = CellBitGrid::kBlockY, kBlockZ = CellBitGrid::kBlockZ;
    const T* v = volume.as<T>();
    // By value, like everything the inner loops read: their stores (through
    // uint32_t pointers) could otherwise alias it and force reloads.
    const Dims d = volume.dims();
    const auto cells = grid.cells();
    const auto blocks = grid.blocks();
    return par::parallel_reduce<Classified>(
        0, grid.columns(), threads, Classified{},
        [&](std::int64_t column) {
            const std::int64_t by = column % blocks[1], bz = column / blocks[1];
            const std::int64_t y0 = by * kBlockY, y1 = std::min(cells[1], y0 + kBlockY);
            const std::int64_t z0 = bz * kBlockZ, z1 = std::min(cells[2], z0 + kBlockZ);
            if (skip(column)) return Classified{};
            std::int64_t occupied = 0;
            Box box = kEmptyBox;
            CellBitGrid::Block* out = grid.column_blocks(column);
            // 1. Decide every block of the column; zero and full blocks are
            //    written at once (unless their bits are right already), kept
            //    mixed ones only counted.
            auto& mixed = mixed_lists[std::size_t(par::this_worker())];
            mixed.clear();
            for (std::int64_t bx = 0; bx < blocks[0]; ++bx) {
                const std::size_t b = std::size_t(column * blocks[0] + bx);
                const Decision decision = decide(b);
                if (decision.untouched) continue;  // its bits as they are
                const BlockState next = decision.next;
                if (next == detail::kMixed) {
                    if (decision.keep && r.state[b] == detail::kMixed) {
                        box = box_union(box, block_box(out[bx], bx, by, bz, occupied));
                    } else {
                        mixed.push_back(std::int32_t(bx));
                        if (touched) touched[b] = 1;
                    }
                    continue;
                }
                const int n = int(std::min<std::int64_t>(kBlockX, cells[0] - bx * kBlockX));
                if (next != r.state[b]) {
                    // Every line holds its block's bits, a zero block's too
                    // (the renderer reads bits without the non-zero masks),
                    // and turning mixed rewrites every row inside the grid
                    // (rows beyond it stay zero): full and zero blocks get
                    // their line written here, only when their state changes.
                    const std::uint32_t word = next == detail::kZero ? 0u : n == 32 ? ~0u : (1u << n) - 1;
                    for (std::int64_t zz = 0; zz < kBlockZ; ++zz)
                        for (std::int64_t yy = 0; yy < kBlockY; ++yy)
                            out[bx].rows[zz * kBlockY + yy] = zz < z1 - z0 && yy < y1 - y0 ? word : 0u;
                    r.state[b] = next;
                    grid.set_nonzero(column, bx, next != detail::kZero);
                    if (touched) touched[b] = 1;
                }
                if (next == detail::kFull) {
                    occupied += std::int64_t(n) * (y1 - y0) * (z1 - z0);
                    box = box_union(box, Box{{std::int32_t(bx * kBlockX), std::int32_t(y0), std::int32_t(z0)},
                                             {std::int32_t(bx * kBlockX + n), std::int32_t(y1), std::int32_t(z1)}});
                }
            }
            if (mixed.empty()) return Classified{occupied, box};
            // 2. Mixed blocks, row by row: consecutive mixed blocks of a row
            //    are consecutive in memory.
            const std::int64_t last_width = cells[0] - (blocks[0] - 1) * kBlockX;  // of the last block
            for (std::int64_t z = z0; z < z1; ++z)
                for (std::int64_t y = y0; y < y1; ++y) {
                    const T* row = v + (z * d[1] + y) * d[0];
                    const std::int64_t row_in_block = (z - z0) * kBlockY + (y - y0);
                    for (const std::int32_t bx : mixed)
                        out[bx].rows[row_in_block] =
                            kernel(row + std::int64_t(bx) * kBlockX, int(bx + 1 < blocks[0] ? kBlockX : last_width));
                }
            // 3. Their counts and boxes, from the lines just written.
            for (const std::int32_t bx : mixed) {
                const std::size_t b = std::size_t(column * blocks[0] + bx);
                r.read[b] = 1;
                if (r.state[b] != detail::kMixed) {
                    r.state[b] = detail::kMixed;
                    grid.set_nonzero(column, bx, true);
                }
                box = box_union(box, block_box(out[bx], bx, by, bz, occupied));
            }
            return Classified{occupied, box};
        },
        std::plus<Classified>(),
        par::grain_for(grid.columns(), threads));
}

// Label mode with label sets (whose visibility update_label_visibility has
// set for this TF): a block is zero if none of its labels is visible, full
// if all are, else mixed, kept if none changed visibility; `kernel` reads
// the others.
template <class T, class Kernel>
Classified classify_labels(const Volume& volume, int threads, BlockRanges& r, CellBitGrid& grid,
                           std::vector<std::vector<std::int32_t>>& mixed_lists, const Kernel& kernel) {
    const detail::BlockLabels& labels = r.labels;
    const std::int64_t* offsets = labels.offsets.data();
    const std::uint32_t* ids = labels.ids.data();
    const std::uint8_t* visible = labels.visible.data();
    const std::uint8_t* changed = labels.changed.data();
    auto decide = [&](std::size_t b) {
        const std::int64_t n = offsets[b + 1] - offsets[b];
        std::int64_t on = 0;
        unsigned any_changed = 0;
        for (const std::uint32_t* id = ids + offsets[b]; id != ids + offsets[b + 1]; ++id) {
            on += visible[*id];
            any_changed |= changed[*id];
        }
        return Decision{on == 0 ? detail::kZero : on == n ? detail::kFull : detail::kMixed, any_changed == 0};
    };
    return classify_columns<T>(volume, threads, r, grid, mixed_lists, [](std::int64_t) { return false; }, decide,
                               kernel);
}

// Label mode: up to this many visible bounds, mixed blocks are read by the
// SIMD kernel (compares per bound); with more, one table lookup per voxel
// is faster.
constexpr std::size_t kMaxSimdLabelBounds = 8;

// Blocks decided from their ranges and the TF's bounds (label mode with
// label sets: from their labels); mixed ones read by the SIMD kernel of the
// mode.
template <class T>
Classified classify(const Volume& volume, Mode mode, const TransferFunction& tf, int threads, BlockRanges& r,
                    CellBitGrid& grid, std::vector<std::vector<std::int32_t>>& mixed_lists,
                    const TransferFunction* previous, std::uint8_t* touched) {
    constexpr std::int64_t kBlockX = CellBitGrid::kBlockX;
    const detail::VisibleBounds<T> bounds = detail::make_bounds<T>(tf);
    const T* v = volume.as<T>();
    const T* v_end = v + volume.voxel_count();
    const std::int64_t dy = volume.dims()[0], dz = dy * volume.dims()[1];
    auto simd_kernel = [&](const auto bound) {  // a copy, in registers
        return [=](const T* r00, int n) {
            // A row's last block may read on into the next row (its bits are
            // masked), only not past the volume (compared as distances: no
            // pointer past its end).
            if (mode == Mode::Voxel) return classify_voxels32(bound, r00, n, v_end - r00 >= kBlockX);
            const T* r11 = r00 + dz + dy;
            const bool readable = v_end - r11 >= kBlockX + 1;
            return mode == Mode::Cell ? classify_cells32(bound, r00, r00 + dy, r00 + dz, r11, n, readable)
                                      : classify_labels32(bound, r00, r00 + dy, r00 + dz, r11, n, readable);
        };
    };
    const bool one_bound = OneBound<T>::suits(bounds);
    if (mode == Mode::Label && r.labels.active) {
        update_label_visibility(bounds, r.labels);
        if (bounds.lo.size() > kMaxSimdLabelBounds) {
            const std::uint8_t* visible = r.labels.visible.data();
            const std::int64_t first = r.labels.first;
            return classify_labels<T>(volume, threads, r, grid, mixed_lists, [=](const T* r00, int n) {
                return classify_labels32_table(visible, first, r00, r00 + dy, r00 + dz, r00 + dz + dy, n);
            });
        }
        return one_bound ? classify_labels<T>(volume, threads, r, grid, mixed_lists, simd_kernel(OneBound<T>(bounds)))
                         : classify_labels<T>(volume, threads, r, grid, mixed_lists, simd_kernel(AnyBound<T>(bounds)));
    }
    const T* lo = reinterpret_cast<const T*>(r.lo.data());
    const T* hi = reinterpret_cast<const T*>(r.hi.data());
    const T* column_lo = reinterpret_cast<const T*>(r.column_lo.data());
    const T* column_hi = reinterpret_cast<const T*>(r.column_hi.data());
    // Against `previous` (the TF of the bits now): only blocks whose range
    // overlaps `changed` may classify otherwise.
    const std::optional<detail::VisibleBounds<T>> changed =
        previous ? detail::changed_bounds(detail::make_bounds<T>(*previous), bounds) : std::nullopt;
    // A column none of whose values is visible, and whose blocks are all
    // zero already (or one the change misses): nothing to read or write.
    auto skip = [&](std::int64_t column) {
        if (changed && !changed->overlaps(column_lo[column], column_hi[column])) return true;
        return !bounds.overlaps(column_lo[column], column_hi[column]) && !grid.is_live(column);
    };
    // Zero: no visible value in the range; full: all of them visible (a
    // cell's every corner too, in label mode).
    auto decide = [&](std::size_t b) {
        if (changed && !changed->overlaps(lo[b], hi[b])) return Decision{detail::kZero, false, true};
        if (!bounds.overlaps(lo[b], hi[b])) return Decision{detail::kZero};
        if (!r.has_nan[b] && bounds.contains(lo[b], hi[b])) return Decision{detail::kFull};
        return Decision{detail::kMixed};
    };
    return one_bound ? classify_columns<T>(volume, threads, r, grid, mixed_lists, skip, decide,
                                           simd_kernel(OneBound<T>(bounds)), touched)
                     : classify_columns<T>(volume, threads, r, grid, mixed_lists, skip, decide,
                                           simd_kernel(AnyBound<T>(bounds)), touched);
}

Classified ClassifyBlocks(const Volume& volume, Mode mode, const TransferFunction& tf, int threads, BlockRanges& ranges,
                          CellBitGrid& grid, std::vector<std::vector<std::int32_t>>& mixed_lists,
                          const TransferFunction* previous, std::uint8_t* touched) {
    return dispatch_scalar(volume.type(), [&](auto t) {
        return classify<decltype(t)>(volume, mode, tf, threads, ranges, grid, mixed_lists, previous, touched);
    });
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "util/simd.hpp"

namespace kdskip {
HWY_EXPORT(PrepareRanges);
HWY_EXPORT(ClassifyBlocks);

namespace detail {

void prepare_block_ranges(const Volume& volume, Mode mode, const CellBitGrid& grid, int threads, BlockRanges& r) {
    const std::size_t nblocks = std::size_t(grid.block_count()), ncolumns = std::size_t(grid.columns());
    const std::size_t tsize = scalar_size(volume.type());
    r.lo.assign(nblocks * tsize, std::byte{0});
    r.hi.assign(nblocks * tsize, std::byte{0});
    r.has_nan.assign(nblocks, 0);
    r.column_lo.assign(ncolumns * tsize, std::byte{0});
    r.column_hi.assign(ncolumns * tsize, std::byte{0});
    r.state.assign(nblocks, kZero);
    r.read.assign(nblocks, 0);
    r.labels = {};
    simd::init();
    HWY_DYNAMIC_DISPATCH(PrepareRanges)(volume, mode, grid, threads, r);
}

Classified classify_blocks(const Volume& volume, Mode mode, const TransferFunction& tf, int threads,
                           BlockRanges& ranges, CellBitGrid& grid, std::vector<std::vector<std::int32_t>>& mixed_lists,
                           const TransferFunction* previous, std::vector<std::uint8_t>* touched) {
    simd::init();
    std::fill(ranges.read.begin(), ranges.read.end(), std::uint8_t{0});
    if (touched) touched->assign(ranges.state.size(), 0);
    return HWY_DYNAMIC_DISPATCH(ClassifyBlocks)(volume, mode, tf, threads, ranges, grid, mixed_lists, previous,
                                                touched ? touched->data() : nullptr);
}

}  // namespace detail
}  // namespace kdskip
#endif  // HWY_ONCE
