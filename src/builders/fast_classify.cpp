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

#include "builders/fast_classify.hpp"
#include "occupancy/bounds.hpp"
#include "occupancy/cell_bit_grid-inl.h"
#include "occupancy/row_kernels-inl.h"
#include "util/parallel.hpp"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

using detail::BlockRanges;
using detail::CellBitGrid;
using detail::Classified;

// Value range (NaNs skipped, noted) of the voxels each block's cells touch.
template <class T>
void prepare_ranges(const Volume& volume, Mode mode, const CellBitGrid& grid, int threads, BlockRanges& r) {
    constexpr std::int64_t kBlockX = CellBitGrid::kBlockX, kBlockY = CellBitGrid::kBlockY, kBlockZ = CellBitGrid::kBlockZ;
    const T* v = volume.as<T>();
    const Dims& d = volume.dims();
    const auto& blocks = grid.blocks();
    const std::int64_t overlap = mode == Mode::Cell ? 1 : 0;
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

void PrepareRanges(const Volume& volume, Mode mode, const CellBitGrid& grid, int threads, BlockRanges& ranges) {
    dispatch_scalar(volume.type(), [&](auto t) { prepare_ranges<decltype(t)>(volume, mode, grid, threads, ranges); });
}

// Blocks are decided from their ranges; only mixed ones read voxels. Block
// columns (all bx of 4x4 rows) go to threads whole.
template <class T>
Classified classify(const Volume& volume, Mode mode, const TransferFunction& tf, int threads, BlockRanges& r,
                    CellBitGrid& grid, std::vector<std::vector<std::int32_t>>& mixed_lists,
                    const TransferFunction* previous, std::uint8_t* touched) {
    using detail::BlockState;
    constexpr std::int64_t kBlockX = CellBitGrid::kBlockX, kBlockY = CellBitGrid::kBlockY, kBlockZ = CellBitGrid::kBlockZ;
    const detail::VisibleBounds<T> bounds = detail::make_bounds<T>(tf);
    // Only blocks whose range overlaps `changed` may classify otherwise than under `previous`.
    const std::optional<detail::VisibleBounds<T>> changed =
        previous ? detail::changed_bounds(detail::make_bounds<T>(*previous), bounds) : std::nullopt;
    const T* v = volume.as<T>();
    const T* v_end = v + volume.voxel_count();
    // By value, like everything the inner loops read: their stores (through
    // uint32_t pointers) could otherwise alias it and force reloads.
    const Dims d = volume.dims();
    const auto cells = grid.cells();
    const auto blocks = grid.blocks();
    const T* lo = reinterpret_cast<const T*>(r.lo.data());
    const T* hi = reinterpret_cast<const T*>(r.hi.data());
    const T* column_lo = reinterpret_cast<const T*>(r.column_lo.data());
    const T* column_hi = reinterpret_cast<const T*>(r.column_hi.data());
    const bool cell = mode == Mode::Cell;
    return par::parallel_reduce<Classified>(
        0, grid.columns(), threads, Classified{},
        [&](std::int64_t column) {
            const std::int64_t by = column % blocks[1], bz = column / blocks[1];
            const std::int64_t y0 = by * kBlockY, y1 = std::min(cells[1], y0 + kBlockY);
            const std::int64_t z0 = bz * kBlockZ, z1 = std::min(cells[2], z0 + kBlockZ);
            if (changed && !changed->overlaps(column_lo[column], column_hi[column])) return Classified{};
            // A column none of whose values is visible, and whose blocks are
            // all zero already: nothing to read or write.
            if (!bounds.overlaps(column_lo[column], column_hi[column]) && !grid.is_live(column)) return Classified{};
            std::int64_t occupied = 0;
            Box box = kEmptyBox;
            CellBitGrid::Block* out = grid.column_blocks(column);
            // 1. Decide every block of the column; zero and full blocks are
            //    written at once (unless their bits are right already).
            auto& mixed = mixed_lists[std::size_t(par::this_worker())];
            mixed.clear();
            for (std::int64_t bx = 0; bx < blocks[0]; ++bx) {
                const std::size_t b = std::size_t(column * blocks[0] + bx);
                if (changed && !changed->overlaps(lo[b], hi[b])) continue;  // its bits as they are
                BlockState next = detail::kMixed;
                if (!bounds.overlaps(lo[b], hi[b]))
                    next = detail::kZero;
                else if (!r.has_nan[b] && bounds.contains(lo[b], hi[b]))
                    next = detail::kFull;
                if (next == detail::kMixed) {
                    mixed.push_back(std::int32_t(bx));
                    if (touched) touched[b] = 1;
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
            auto rows = [&](const auto bound) {  // a copy, in registers
                for (std::int64_t z = z0; z < z1; ++z)
                    for (std::int64_t y = y0; y < y1; ++y) {
                        const T* row = v + (z * d[1] + y) * d[0];
                        const std::int64_t row_in_block = (z - z0) * kBlockY + (y - y0);
                        for (const std::int32_t bx : mixed) {
                            const T* r00 = row + std::int64_t(bx) * kBlockX;
                            const int n = int(bx + 1 < blocks[0] ? kBlockX : last_width);
                            // A row's last block may read on into the next row
                            // (its bits are masked), only not past the volume
                            // (compared as distances: no pointer past its end).
                            const T* r11 = r00 + d[0] * d[1] + d[0];
                            out[bx].rows[row_in_block] =
                                cell ? classify_cells32(bound, r00, r00 + d[0], r00 + d[0] * d[1], r11, n,
                                                        v_end - r11 >= kBlockX + 1)
                                     : classify_voxels32(bound, r00, n, v_end - r00 >= kBlockX);
                        }
                    }
            };
            if (OneBound<T>::suits(bounds))
                rows(OneBound<T>(bounds));
            else
                rows(AnyBound<T>(bounds));
            // 3. Their counts and boxes, from the lines just written.
            for (const std::int32_t bx : mixed) {
                const std::size_t b = std::size_t(column * blocks[0] + bx);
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
    simd::init();
    HWY_DYNAMIC_DISPATCH(PrepareRanges)(volume, mode, grid, threads, r);
}

Classified classify_blocks(const Volume& volume, Mode mode, const TransferFunction& tf, int threads,
                           BlockRanges& ranges, CellBitGrid& grid, std::vector<std::vector<std::int32_t>>& mixed_lists,
                           const TransferFunction* previous, std::vector<std::uint8_t>* touched) {
    if (touched) touched->assign(ranges.state.size(), 0);
    simd::init();
    return HWY_DYNAMIC_DISPATCH(ClassifyBlocks)(volume, mode, tf, threads, ranges, grid, mixed_lists, previous,
                                                touched ? touched->data() : nullptr);
}

}  // namespace detail
}  // namespace kdskip
#endif  // HWY_ONCE
