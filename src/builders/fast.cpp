#include "builders/fast.hpp"

#include <omp.h>

#include <algorithm>
#include <bit>
#include <climits>
#include <cstring>

#if defined(__SSE4_1__)
#include <immintrin.h>
#endif

#include "builders/split.hpp"
#include "occupancy/row_kernels.hpp"
#include "util/parallel.hpp"
#include "util/timer.hpp"

namespace kdskip::detail {

namespace {

// The empty box of the sweep: the identity of min / max unions (empty() is
// true for it, its volume 0, as for kEmptyBox).
constexpr Box kNoCells{{INT_MAX, INT_MAX, INT_MAX}, {INT_MIN, INT_MIN, INT_MIN}};

enum BlockState : std::uint8_t { kZero = 0, kFull = 1, kMixed = 2 };

}  // namespace

FastBuilder::FastBuilder(int threads)
    : Builder(threads), mixed_lists_(std::size_t(threads)), arenas_(std::size_t(threads)) {}

void FastBuilder::do_prepare() {
    grid_ = grid_dims(volume_->dims(), mode_);
    blocks_ = {(grid_[0] + kBlockX - 1) / kBlockX, (grid_[1] + kBlockY - 1) / kBlockY,
               (grid_[2] + kBlockZ - 1) / kBlockZ};
    const std::int64_t nblocks = blocks_[0] * blocks_[1] * blocks_[2];
    // Below about 2^18 voxels a classification takes tens of microseconds,
    // and waking a second thread costs as much as it saves (measured).
    rebuild_threads_ = volume_->voxel_count() < (std::int64_t{1} << 18) ? 1 : threads_;
    const std::size_t tsize = scalar_size(volume_->type());
    range_lo_.assign(std::size_t(nblocks) * tsize, std::byte{0});
    range_hi_.assign(std::size_t(nblocks) * tsize, std::byte{0});
    has_nan_.assign(std::size_t(nblocks), 0);
    column_lo_.assign(std::size_t(blocks_[1] * blocks_[2]) * tsize, std::byte{0});
    column_hi_.assign(std::size_t(blocks_[1] * blocks_[2]) * tsize, std::byte{0});
    state_.assign(std::size_t(nblocks), kZero);
    bits_.assign(std::size_t(nblocks), BitBlock{});
    for (auto& list : mixed_lists_) list.reserve(std::size_t(blocks_[0]));
    column_words_ = (blocks_[0] + 63) / 64;
    nonzero_.assign(std::size_t(blocks_[1] * blocks_[2] * column_words_), 0);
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
    par::parallel_for(
        0, blocks_[1] * blocks_[2], threads_, [&](std::int64_t column) {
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
        T cl = range_init_lo<T>(), ch = range_init_hi<T>();
        for (std::int64_t bx = 0; bx < blocks_[0]; ++bx) {
            cl = std::min(cl, lo[first + bx]);
            ch = std::max(ch, hi[first + bx]);
        }
        reinterpret_cast<T*>(column_lo_.data())[column] = cl;
        reinterpret_cast<T*>(column_hi_.data())[column] = ch;
        },
        par::grain_for(blocks_[1] * blocks_[2], threads_));
}

// TF -> bits. Blocks are decided from their ranges; only mixed ones read
// voxels. Block columns (all bx of 4x4 rows) go to threads whole. Returns
// the occupied cell count and the tight box of the grid (the root).
template <class T>
FastBuilder::Classified FastBuilder::classify(const TransferFunction& tf) {
    const VisibleBounds<T> bounds = make_bounds<T>(tf);
    const SimdBounds<T> simd(bounds);
    const T* v = volume_->as<T>();
    const T* v_end = v + volume_->voxel_count();
    const Dims& d = volume_->dims();
    const T* lo = reinterpret_cast<const T*>(range_lo_.data());
    const T* hi = reinterpret_cast<const T*>(range_hi_.data());
    const T* column_lo = reinterpret_cast<const T*>(column_lo_.data());
    const T* column_hi = reinterpret_cast<const T*>(column_hi_.data());
    const bool cell = mode_ == Mode::Cell;
    return par::parallel_reduce<Classified>(
        0, blocks_[1] * blocks_[2], rebuild_threads_, Classified{},
        [&](std::int64_t column) {
            const std::int64_t by = column % blocks_[1], bz = column / blocks_[1];
            const std::int64_t y0 = by * kBlockY, y1 = std::min(grid_[1], y0 + kBlockY);
            const std::int64_t z0 = bz * kBlockZ, z1 = std::min(grid_[2], z0 + kBlockZ);
            // A column none of whose values is visible, and whose blocks are
            // all zero already: nothing to read or write.
            if (!bounds.overlaps(column_lo[column], column_hi[column]) && !is_live(column)) return Classified{};
            std::int64_t occupied = 0;
            Box box = kEmptyBox;
            // 1. Decide every block of the column; zero and full blocks are
            //    written at once (unless their bits are right already).
            auto& mixed = mixed_lists_[std::size_t(omp_get_thread_num())];
            mixed.clear();
            for (std::int64_t bx = 0; bx < blocks_[0]; ++bx) {
                const std::size_t b = std::size_t(column * blocks_[0] + bx);
                BlockState next = kMixed;
                if (!bounds.overlaps(lo[b], hi[b]))
                    next = kZero;
                else if (!has_nan_[b] && bounds.contains(lo[b], hi[b]))
                    next = kFull;
                if (next == kMixed) {
                    mixed.push_back(std::int32_t(bx));
                    continue;
                }
                const int n = int(std::min<std::int64_t>(kBlockX, grid_[0] - bx * kBlockX));
                if (next != state_[b]) {
                    // A zero block's line is never read (the non-zero masks
                    // skip it), and turning full or mixed rewrites every row
                    // inside the grid (rows beyond it stay zero): only full
                    // blocks need their line written.
                    if (next == kFull) {
                        const std::uint32_t word = n == 32 ? ~0u : (1u << n) - 1;
                        for (std::int64_t zz = 0; zz < kBlockZ; ++zz)
                            for (std::int64_t yy = 0; yy < kBlockY; ++yy)
                                bits_[b].rows[zz * kBlockY + yy] = zz < z1 - z0 && yy < y1 - y0 ? word : 0u;
                    }
                    state_[b] = next;
                    set_nonzero(column, bx, next != kZero);
                }
                if (next == kFull) {
                    occupied += std::int64_t(n) * (y1 - y0) * (z1 - z0);
                    box = box_union(box, Box{{std::int32_t(bx * kBlockX), std::int32_t(y0), std::int32_t(z0)},
                                             {std::int32_t(bx * kBlockX + n), std::int32_t(y1), std::int32_t(z1)}});
                }
            }
            if (mixed.empty()) return Classified{occupied, box, 0};
            // 2. Mixed blocks, row by row: consecutive mixed blocks of a row
            //    are consecutive in memory.
            const std::int64_t last_width = grid_[0] - (blocks_[0] - 1) * kBlockX;  // of the last block
            BitBlock* out = bits_.data() + column * blocks_[0];
            auto rows = [&](const auto& sb) {
                for (std::int64_t z = z0; z < z1; ++z)
                    for (std::int64_t y = y0; y < y1; ++y) {
                        const T* row = v + (z * d[1] + y) * d[0];
                        const std::int64_t row_in_block = (z - z0) * kBlockY + (y - y0);
                        for (const std::int32_t bx : mixed) {
                            const T* r00 = row + std::int64_t(bx) * kBlockX;
                            const int n = int(bx + 1 < blocks_[0] ? kBlockX : last_width);
                            // A row's last block may read on into the next row
                            // (its bits are masked), only not past the volume
                            // (compared as distances: no pointer past its end).
                            const T* r11 = r00 + d[0] * d[1] + d[0];
                            out[bx].rows[row_in_block] =
                                cell ? classify_cells32(bounds, sb, r00, r00 + d[0], r00 + d[0] * d[1], r11, n,
                                                        v_end - r11 >= kBlockX + 1)
                                     : classify_voxels32(bounds, sb, r00, n, v_end - r00 >= kBlockX);
                        }
                    }
            };
            if (bounds.lo.size() == 1)
                rows(OneSimdBound<T>(simd));
            else
                rows(simd);
            // 3. Their counts and boxes, from the lines just written.
            for (const std::int32_t bx : mixed) {
                const std::size_t b = std::size_t(column * blocks_[0] + bx);
                if (state_[b] != kMixed) {
                    state_[b] = kMixed;
                    set_nonzero(column, bx, true);
                }
                box = box_union(box, block_box(bits_[b], bx, by, bz, occupied));
            }
            return Classified{occupied, box, std::int64_t(mixed.size())};
        },
        [](const Classified& a, const Classified& b) {
            return Classified{a.occupied + b.occupied, box_union(a.root, b.root), a.mixed + b.mixed};
        },
        par::grain_for(blocks_[1] * blocks_[2], rebuild_threads_));
}

void FastBuilder::set_nonzero(std::int64_t column, std::int64_t bx, bool on) {
    std::uint64_t& m = nonzero_[std::size_t(column * column_words_ + (bx >> 6))];
    const std::uint64_t bit = std::uint64_t{1} << (bx & 63);
    m = on ? (m | bit) : (m & ~bit);
}

#if defined(__AVX2__)
namespace {

// Bit 4 * zz + yy: row (yy, zz) of a block's line, held as r0 (z 0, 1) and
// r1 (z 2, 3), is non-empty.
inline std::uint32_t nonempty_rows(__m256i r0, __m256i r1) {
    const __m256i zero = _mm256_setzero_si256();
    const std::uint32_t empty = std::uint32_t(_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(r0, zero)))) |
                                std::uint32_t(_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(r1, zero)))) << 8;
    return ~empty & 0xffffu;
}

}  // namespace
#endif

Box FastBuilder::block_box(const BitBlock& block, std::int64_t bx, std::int64_t by, std::int64_t bz,
                           std::int64_t& count) {
    std::uint32_t x = 0, rows = 0;  // OR of the rows; bit 4 * zz + yy: row (yy, zz) non-empty
#if defined(__AVX2__)
    const auto* line = reinterpret_cast<const __m256i*>(block.rows);
    const __m256i r0 = _mm256_load_si256(line), r1 = _mm256_load_si256(line + 1);
    rows = nonempty_rows(r0, r1);
    if (!rows) return kEmptyBox;
    const __m256i v = _mm256_or_si256(r0, r1);
    __m128i h = _mm_or_si128(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    h = _mm_or_si128(h, _mm_shuffle_epi32(h, 0x4e));
    h = _mm_or_si128(h, _mm_shuffle_epi32(h, 0xb1));
    x = std::uint32_t(_mm_cvtsi128_si32(h));
    std::uint64_t pairs[8];
    std::memcpy(pairs, block.rows, sizeof pairs);
    for (const std::uint64_t p : pairs) count += std::popcount(p);
#else
    for (int r = 0; r < kBlockY * kBlockZ; ++r) {
        const std::uint32_t word = block.rows[r];
        count += std::popcount(word);
        x |= word;
        rows |= word ? 1u << r : 0u;
    }
    if (!x) return kEmptyBox;
#endif
    // y: the union of the four nibbles; z: which nibbles are non-zero.
    const std::uint32_t y = (rows | rows >> 4 | rows >> 8 | rows >> 12) & 0xfu;
    std::uint32_t z = rows | rows >> 1;
    z = (z | z >> 2) & 0x1111u;
    z = (z | z >> 3) & 0x0303u;
    z = (z | z >> 6) & 0xfu;
    auto lo = [](std::uint32_t m) { return std::countr_zero(m); };
    auto hi = [](std::uint32_t m) { return 32 - std::countl_zero(m); };
    return Box{{std::int32_t(bx * kBlockX + lo(x)), std::int32_t(by * kBlockY + lo(y)), std::int32_t(bz * kBlockZ + lo(z))},
               {std::int32_t(bx * kBlockX + hi(x)), std::int32_t(by * kBlockY + hi(y)), std::int32_t(bz * kBlockZ + hi(z))}};
}

// The heart of the split: one pass over the blocks of box b gives, for
// every slice along axis a, the rectangle of its occupied cells (an empty
// Box if none) in s.slices[0 .. extent). Three steps, so that a large node
// can spread the middle one over threads: init, accumulate over block
// layers [bz_begin, bz_end) (one scratch per node and thread, merged), slices.
void FastBuilder::sweep_init(const Box& b, int a, Scratch& s) const {
    const std::int64_t nw = ((b.hi[0] - 1) >> 5) - (b.lo[0] >> 5) + 1;
    const std::int32_t ny = b.extent(1) + 2 * kPad, nz = b.extent(2) + 2 * kPad;
    if (a != 2) s.by_y.assign(std::size_t(ny * nw), 0);
    if (a != 1) s.by_z.assign(std::size_t(nz * nw), 0);
    if (a != 0) {
        s.lo_a.assign(std::size_t(a == 1 ? ny : nz), INT_MAX);
        s.hi_a.assign(std::size_t(a == 1 ? ny : nz), INT_MIN);
    }
}

void FastBuilder::sweep_merge(const Scratch& from, Scratch& into, int a) {
    if (a != 2)
        for (std::size_t i = 0; i < into.by_y.size(); ++i) into.by_y[i] |= from.by_y[i];
    if (a != 1)
        for (std::size_t i = 0; i < into.by_z.size(); ++i) into.by_z[i] |= from.by_z[i];
    if (a != 0)
        for (std::size_t i = 0; i < into.lo_a.size(); ++i) {
            into.lo_a[i] = std::min(into.lo_a[i], from.lo_a[i]);
            into.hi_a[i] = std::max(into.hi_a[i], from.hi_a[i]);
        }
}

namespace {

#if defined(__AVX2__)
// 16 lanes of all-ones / zero from the bits of a 16-bit mask.
inline void lane_masks(std::uint32_t bits, __m256i& lo, __m256i& hi) {
    const __m256i v = _mm256_set1_epi32(static_cast<int>(bits));
    const __m256i b0 = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    const __m256i b1 = _mm256_slli_epi32(b0, 8);
    lo = _mm256_cmpeq_epi32(_mm256_and_si256(v, b0), b0);
    hi = _mm256_cmpeq_epi32(_mm256_and_si256(v, b1), b1);
}
#endif

}  // namespace

void FastBuilder::sweep_blocks(const Box& b, int a, Scratch& s, std::int32_t bz_begin, std::int32_t bz_end) const {
    static_assert(kBlockY == 4 && kBlockZ == 4, "the sweep is written for blocks of 4x4 rows");
    const std::int64_t x0 = b.lo[0], x1 = b.hi[0];
    const std::int64_t w0 = x0 >> 5, w1 = (x1 - 1) >> 5;
    const std::uint32_t first_mask = ~0u << (x0 & 31), last_mask = ~0u >> (31 - ((x1 - 1) & 31));
    const bool need_y = a != 2, need_z = a != 1;
    const std::int64_t y_stride = b.extent(1) + 2 * kPad, z_stride = b.extent(2) + 2 * kPad;
    // Everything the loops touch, in locals: the SIMD stores below may alias
    // any memory, members and vector internals included, which would
    // otherwise be reloaded after each one.
    const std::uint64_t* const nonzero = nonzero_.data();
    const std::int64_t column_words = column_words_, blocks_x = blocks_[0], blocks_y = blocks_[1];
    const BitBlock* const bits = bits_.data();
    std::uint32_t* const by_y = s.by_y.data();
    std::uint32_t* const by_z = s.by_z.data();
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
            const std::uint64_t* const mask = nonzero + column_index * column_words;
            if (!any_nonzero(mask, w0, w1)) continue;  // most columns of a sparse volume
            const std::uint32_t rows_in = z_spread & (rows_inside(by * kBlockY, b.lo[1], b.hi[1]) * 0x1111u);
            // Index of the block's first y (z) row in the scratch arrays; >= 1 thanks to the slack.
            const std::int64_t y_at = by * kBlockY - b.lo[1] + kPad, z_at = bz * kBlockZ - b.lo[2] + kPad;
            const BitBlock* column = bits + column_index * blocks_x;
            std::uint32_t column_rows = 0;  // non-empty rows of the column's blocks, masked
#if defined(__AVX2__)
            __m256i in_lo, in_hi;
            lane_masks(rows_in, in_lo, in_hi);
#endif
            for_each_nonzero(mask, w0, w1, [&](std::int64_t w) {
                std::uint32_t xmask = ~0u;
                if (w == w0) xmask &= first_mask;
                if (w == w1) xmask &= last_mask;
                const std::int64_t wi = w - w0;
#if defined(__AVX2__)
                const __m256i xm = _mm256_set1_epi32(static_cast<int>(xmask));
                const auto* line = reinterpret_cast<const __m256i*>(column[w].rows);
                const __m256i r0 = _mm256_and_si256(_mm256_load_si256(line), _mm256_and_si256(in_lo, xm));      // z 0, 1
                const __m256i r1 = _mm256_and_si256(_mm256_load_si256(line + 1), _mm256_and_si256(in_hi, xm));  // z 2, 3
                if (need_y) {
                    const __m256i v = _mm256_or_si256(r0, r1);
                    const __m128i y4 = _mm_or_si128(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
                    auto* dst = reinterpret_cast<__m128i*>(by_y + wi * y_stride + y_at);
                    _mm_storeu_si128(dst, _mm_or_si128(_mm_loadu_si128(dst), y4));
                }
                if (need_z) {
                    // OR of each group of 4 words into all four, then z0 z1 z2 z3 gathered.
                    __m256i h0 = _mm256_or_si256(r0, _mm256_shuffle_epi32(r0, 0x4e));
                    h0 = _mm256_or_si256(h0, _mm256_shuffle_epi32(h0, 0xb1));
                    __m256i h1 = _mm256_or_si256(r1, _mm256_shuffle_epi32(r1, 0x4e));
                    h1 = _mm256_or_si256(h1, _mm256_shuffle_epi32(h1, 0xb1));
                    const __m256i mixed = _mm256_blend_epi32(h0, h1, 0xcc);  // z0 z0 z2 z2 | z1 z1 z3 z3
                    const __m128i z4 = _mm256_castsi256_si128(
                        _mm256_permutevar8x32_epi32(mixed, _mm256_setr_epi32(0, 4, 2, 6, 0, 0, 0, 0)));
                    auto* dst = reinterpret_cast<__m128i*>(by_z + wi * z_stride + z_at);
                    _mm_storeu_si128(dst, _mm_or_si128(_mm_loadu_si128(dst), z4));
                }
                if (a != 0) column_rows |= nonempty_rows(r0, r1);
#else
                for (std::int32_t zz = 0; zz < kBlockZ; ++zz)
                    for (std::int32_t yy = 0; yy < kBlockY; ++yy) {
                        const int r = zz * kBlockY + yy;
                        const std::uint32_t word = (rows_in >> r & 1u) ? column[w].rows[r] & xmask : 0u;
                        if (need_y) by_y[std::size_t(wi * y_stride + y_at + yy)] |= word;
                        if (need_z) by_z[std::size_t(wi * z_stride + z_at + zz)] |= word;
                        column_rows |= word ? 1u << r : 0u;
                    }
#endif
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

void FastBuilder::sweep_slices(const Box& b, int a, Scratch& s) const {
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

FastBuilder::TmpNode* FastBuilder::new_node(const Box& b) {
    auto& arena = arenas_[std::size_t(omp_get_thread_num())];
    arena.emplace_back();
    arena.back().box = b;
    return &arena.back();
}

// The tree level by level: every node of a level is swept at once, large
// nodes cut into shares of block layers, so that both threads stay busy
// whether a level holds one large node or many small ones. Within one
// parallel region: three barriers a level, no fork or join.
void FastBuilder::split_levels(TmpNode* root, const TreeParams& params, std::int64_t v_root) {
    // Levels of a small tree hold a few microseconds of work each, less than
    // the barriers between them cost: below 2^20 cells in the root, one thread.
    const int threads = v_root < (std::int64_t{1} << 20) ? 1 : rebuild_threads_;
    level_.assign(1, root);
    // One thread runs the same code outside any parallel region (its
    // worksharing constructs then bind to a team of one): a parallel region
    // of one thread still costs a futex call or two in libgomp.
    if (threads > 1) {
#pragma omp parallel num_threads(threads)
        split_level_loop(threads, params, v_root);
    } else {
        split_level_loop(1, params, v_root);
    }
}

void FastBuilder::split_level_loop(int threads, const TreeParams& params, std::int64_t v_root) {
    while (true) {
#pragma omp single
        {
            // The sweeps of this level and their shares.
            sweeps_.clear();
            shares_.clear();
            for (TmpNode* n : level_) {
                const int a = split_axis(n->box);
                if (leaf_before_planes(n->box, a, v_root, params)) continue;
                const std::int32_t bz0 = n->box.lo[2] / kBlockZ, bz1 = (n->box.hi[2] - 1) / kBlockZ + 1;
                const std::int64_t columns = std::int64_t(bz1 - bz0) * ((n->box.hi[1] - 1) / kBlockY - n->box.lo[1] / kBlockY + 1);
                const std::int64_t cut = threads == 1 ? 1 : std::clamp<std::int64_t>(columns / kColumnsPerShare, 1, std::min<std::int64_t>(bz1 - bz0, 4 * threads));
                sweeps_.push_back(Sweep{n, a});
                for (std::int64_t k = 0; k < cut; ++k)
                    shares_.push_back(Share{std::int32_t(sweeps_.size() - 1), std::int32_t(bz0 + (bz1 - bz0) * k / cut),
                                            std::int32_t(bz0 + (bz1 - bz0) * (k + 1) / cut)});
            }
            // One scratch per (sweep, thread): a thread accumulates all its
            // shares of a sweep into one, so a sweep merges at most `threads`.
            const std::size_t slots = sweeps_.size() * std::size_t(threads);
            if (scratch_.size() < slots) scratch_.resize(slots);
            scratch_used_.assign(slots, 0);
        }
        if (sweeps_.empty()) break;  // every thread sees the same (after the single's barrier)
#pragma omp for schedule(dynamic, 1)
        for (std::size_t i = 0; i < shares_.size(); ++i) {
            const Share& sh = shares_[i];
            const Sweep& sw = sweeps_[std::size_t(sh.sweep)];
            const std::size_t slot = std::size_t(sh.sweep) * std::size_t(threads) + std::size_t(omp_get_thread_num());
            if (!scratch_used_[slot]) {
                sweep_init(sw.node->box, sw.axis, scratch_[slot]);
                scratch_used_[slot] = 1;
            }
            sweep_blocks(sw.node->box, sw.axis, scratch_[slot], sh.bz_begin, sh.bz_end);
        }
#pragma omp for schedule(dynamic, 1)
        for (std::size_t i = 0; i < sweeps_.size(); ++i) {
            const Sweep& sw = sweeps_[i];
            Scratch* s = nullptr;  // the first slot used; the others merged into it
            for (std::size_t t = 0; t < std::size_t(threads); ++t) {
                const std::size_t slot = i * std::size_t(threads) + t;
                if (!scratch_used_[slot]) continue;
                if (s)
                    sweep_merge(scratch_[slot], *s, sw.axis);
                else
                    s = &scratch_[slot];
            }
            sweep_slices(sw.node->box, sw.axis, *s);
            choose_children(sw.node, sw.axis, *s, params);
        }
#pragma omp single
        {
            level_.clear();
            for (const Sweep& sw : sweeps_)
                for (TmpNode* child : sw.node->child)
                    if (child) level_.push_back(child);
        }
    }
}

// With s.slices the sweep of n along axis a: prefix and suffix unions of the
// slices at every candidate plane, the spec's choice, the children.
void FastBuilder::choose_children(TmpNode* n, int a, Scratch& s, const TreeParams& params) {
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
    const PlaneChoice choice = choose_plane(b, a, params, [&](std::int32_t k, std::int32_t) {
        return std::pair<Box, Box>{s.lower[std::size_t(k)], s.upper[std::size_t(k)]};
    });
    if (!choice.found) return;
    n->axis = a;
    n->split = choice.plane;
    if (!choice.lower.empty()) n->child[0] = new_node(choice.lower);
    if (!choice.upper.empty()) n->child[1] = new_node(choice.upper);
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
    const Classified c = dispatch_scalar(volume_->type(), [&](auto t) { return classify<decltype(t)>(tf); });
    tree.occupied = c.occupied;
    cells_classified_ = c.mixed * kBlockX * kBlockY * kBlockZ;  // an upper bound at the grid's far border
    times_.classify = watch.lap();
    times_.index = watch.lap();  // the bit grid is the index: nothing more to build
    if (tree.occupied == 0) {
        times_.split = watch.lap();
        return tree;
    }
    for (auto& a : arenas_) a.clear();
    TmpNode* top = new_node(c.root);
    split_levels(top, params, c.root.volume());
    emit(top, tree);
    times_.split = watch.lap();
    return tree;
}

namespace {

// The read pass's work per row segment: the least a pass over those values
// can do (their maximum, compared once), with the classification's loads.
template <class T>
std::int64_t read_max(const T* p, int n) {
#ifdef KDSKIP_SIMD_ROWS
    if (n >= 32) {
        using V = Vec<T>;
        auto m = V::load(p);
        for (int j = V::lanes; j < 32; j += V::lanes) {
            const auto x = V::load(p + j);
            m = x > m ? x : m;
        }
        return std::int64_t(V::bits(m != V::splat(T(0))) != 0 || p[n - 1] != T(0));
    }
#endif
    T r = p[0];
    for (int i = 1; i < n; ++i) r = p[i] > r ? p[i] : r;
    return std::int64_t(r != T(0));
}

}  // namespace

double FastBuilder::read_pass_ms() const {
    Stopwatch watch;
    const std::int64_t overlap = mode_ == Mode::Cell ? 1 : 0;
    const std::int64_t sum = dispatch_scalar(volume_->type(), [&](auto t) {
        using T = decltype(t);
        const T* v = volume_->as<T>();
        const Dims& d = volume_->dims();
        return par::parallel_reduce<std::int64_t>(
            0, blocks_[1] * blocks_[2], rebuild_threads_, 0,
            [&](std::int64_t column) {
                const std::int64_t by = column % blocks_[1], bz = column / blocks_[1];
                std::int64_t acc = 0;
                // The classification's order: rows, then the mixed blocks of a row.
                auto& mixed = mixed_lists_[std::size_t(omp_get_thread_num())];
                mixed.clear();
                for (std::int64_t bx = 0; bx < blocks_[0]; ++bx)
                    if (state_[std::size_t(column * blocks_[0] + bx)] == kMixed) mixed.push_back(std::int32_t(bx));
                if (mixed.empty()) return acc;
                for (std::int64_t z = bz * kBlockZ; z < std::min(d[2], (bz + 1) * kBlockZ + overlap); ++z)
                    for (std::int64_t y = by * kBlockY; y < std::min(d[1], (by + 1) * kBlockY + overlap); ++y) {
                        const T* row = v + (z * d[1] + y) * d[0];
                        for (const std::int32_t bx : mixed) {
                            const std::int64_t x0 = bx * kBlockX, x1 = std::min(d[0], x0 + kBlockX + overlap);
                            acc += read_max(row + x0, int(x1 - x0));
                        }
                    }
                return acc;
            },
            [](std::int64_t a, std::int64_t b) { return a + b; }, par::grain_for(blocks_[1] * blocks_[2], rebuild_threads_));
    });
    // Use the result so the reads cannot be optimized away.
    volatile std::int64_t sink = sum;
    (void)sink;
    return watch.ms();
}

CellBitsView FastBuilder::cell_bits() const {
    static_assert(sizeof(BitBlock) == 16 * sizeof(std::uint32_t) && kBlockX == CellBitsView::kBlockX &&
                  kBlockY == CellBitsView::kBlockY && kBlockZ == CellBitsView::kBlockZ);
    CellBitsView v;
    v.grid = grid_;
    v.blocks = blocks_;
    v.rows = bits_.empty() ? nullptr : bits_.data()->rows;
    v.nonzero = nonzero_.data();
    v.column_words = column_words_;
    return v;
}

std::size_t FastBuilder::aux_bytes() const {
    return range_lo_.capacity() + range_hi_.capacity() + has_nan_.capacity() + state_.capacity() +
           column_lo_.capacity() + column_hi_.capacity() +
           bits_.capacity() * sizeof(BitBlock) + nonzero_.capacity() * sizeof(std::uint64_t);
}

}  // namespace kdskip::detail
