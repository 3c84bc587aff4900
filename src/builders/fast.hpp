#pragma once
// `fast`: the rebuild after a TF edit, done at memory speed or better.
//
//  - prepare: per block of 32x4x4 cells the value range of the voxels the
//    block's cells touch (with the one-voxel overlap in cell mode);
//  - classify: per block an O(1) decision from that range and the TF's
//    closed visible bounds -- empty, full, or mixed -- and only mixed blocks
//    read voxels, 32 cells at a time with SIMD, into a 1-bit-per-cell grid
//    stored block by block: the 16 rows of 32 cells of a block are one
//    64-byte cache line;
//  - split: for each node one sweep over its non-empty blocks gives the
//    occupied rectangle of every slice along the split axis -- each block's
//    line is masked to the node and OR-reduced per y and per z in a few
//    SIMD operations; prefix and suffix unions of the slices give the tight
//    children of every candidate plane at once. The tree is built level by
//    level, the nodes of a level swept together by all threads.
// Auxiliary memory: 1 bit per cell and about 10 bytes per 512-cell block.
#include <bit>
#include <deque>
#include <vector>

#include "kdskip/builder.hpp"
#include "occupancy/cell_bits.hpp"

namespace kdskip::detail {

class FastBuilder final : public Builder {
public:
    explicit FastBuilder(int threads);
    std::string_view name() const override { return "fast"; }
    std::size_t aux_bytes() const override;

    // Diagnostics for the benchmarks: the cells the last build classified
    // voxel by voxel (those of mixed blocks), and the wall-clock time of a
    // plain read of the voxels those cells need, same threads, same order:
    // the memory floor the classification is measured against.
    std::int64_t cells_classified() const { return cells_classified_; }
    double read_pass_ms() const;

    static constexpr std::int32_t kBlockX = 32, kBlockY = 4, kBlockZ = 4;

    // The occupancy of the last build, one bit per cell (valid until the
    // next build or prepare; in cell mode: the cells of the renderer).
    CellBitsView cell_bits() const;

private:
    // The bits of one block: row (yy, zz) of its 32x4x4 cells is the 32-bit
    // word rows[4 * zz + yy] (rows beyond the grid stay zero). One block is
    // one 64-byte cache line, so the split reads a block cut by a node's
    // faces as cheaply as one inside it.
    struct alignas(64) BitBlock {
        std::uint32_t rows[kBlockY * kBlockZ];
    };
    static constexpr std::int32_t kPad = 4;  // slack entries on both sides of the sweep's per-y / per-z arrays
    struct TmpNode {
        Box box;
        std::int32_t axis = -1, split = 0;
        TmpNode* child[2] = {nullptr, nullptr};
    };
    // Buffers of the split sweep, one per (node of a level, thread), reused
    // across levels and builds. The per-y and per-z arrays have kPad slack
    // entries before and after each run, so a whole block's 4 rows can be
    // OR-ed in at once even where the node's face cuts the block.
    struct Scratch {
        std::vector<std::uint32_t> by_y, by_z;  // OR of rows per y / per z, a run per word of x
        std::vector<std::int32_t> lo_a, hi_a;   // per y (or z): range of the other axis
        std::vector<Box> slices, lower, upper;  // per slice; per plane
    };

    void do_prepare() override;
    Tree do_build(const TransferFunction& tf, const TreeParams& params) override;
    template <class T>
    void prepare_ranges();
    struct Classified {
        std::int64_t occupied = 0;
        Box root;                 // tight box of the whole grid
        std::int64_t mixed = 0;   // blocks whose voxels were read
    };
    template <class T>
    Classified classify(const TransferFunction& tf);
    void set_nonzero(std::int64_t column, std::int64_t bx, bool on);
    // Has the block column a non-zero block at all?
    bool is_live(std::int64_t column) const {
        return any_nonzero(nonzero_.data() + column * column_words_, 0, blocks_[0] - 1);
    }
    // Word m of a block column's non-zero mask, only its bits bx in [w0, w1].
    static std::uint64_t mask_word(const std::uint64_t* mask, std::int64_t m, std::int64_t w0, std::int64_t w1) {
        std::uint64_t bits = mask[m];
        if (m == (w0 >> 6)) bits &= ~std::uint64_t{0} << (w0 & 63);
        if (m == (w1 >> 6)) bits &= ~std::uint64_t{0} >> (63 - (w1 & 63));
        return bits;
    }
    // Has the block column with non-zero mask `mask` a non-zero block bx in [w0, w1]?
    static bool any_nonzero(const std::uint64_t* mask, std::int64_t w0, std::int64_t w1) {
        for (std::int64_t m = w0 >> 6; m <= (w1 >> 6); ++m)
            if (mask_word(mask, m, w0, w1)) return true;
        return false;
    }
    // fn(bx) for the non-zero blocks bx in [w0, w1] of a block column.
    template <class Fn>
    static void for_each_nonzero(const std::uint64_t* mask, std::int64_t w0, std::int64_t w1, Fn&& fn) {
        for (std::int64_t m = w0 >> 6; m <= (w1 >> 6); ++m)
            for (std::uint64_t bits = mask_word(mask, m, w0, w1); bits; bits &= bits - 1) fn(m * 64 + std::countr_zero(bits));
    }
    // Tight box of block (bx, by, bz) in grid coordinates; adds its occupied cells to count.
    static Box block_box(const BitBlock& block, std::int64_t bx, std::int64_t by, std::int64_t bz, std::int64_t& count);
    void choose_children(TmpNode* n, int a, Scratch& s, const TreeParams& params);

    // Occupied rectangle of every slice of b along axis a, into s.slices.
    void sweep_init(const Box& b, int a, Scratch& s) const;
    void sweep_blocks(const Box& b, int a, Scratch& s, std::int32_t bz_begin, std::int32_t bz_end) const;
    void sweep_slices(const Box& b, int a, Scratch& s) const;
    static void sweep_merge(const Scratch& from, Scratch& into, int a);
    void split_levels(TmpNode* root, const TreeParams& params, std::int64_t v_root);
    void split_level_loop(int threads, const TreeParams& params, std::int64_t v_root);  // run by each thread
    TmpNode* new_node(const Box& b);
    std::int32_t emit(const TmpNode* n, Tree& tree) const;

    std::array<std::int64_t, 3> grid_{0, 0, 0};
    std::array<std::int64_t, 3> blocks_{0, 0, 0};
    std::vector<std::byte> range_lo_, range_hi_;  // per block, the volume's type
    std::vector<std::uint8_t> has_nan_;           // per block
    std::vector<std::byte> column_lo_, column_hi_;  // per block column, the volume's type: its blocks' range
    std::vector<std::uint8_t> state_;             // per block: what its bits hold now
    std::vector<BitBlock> bits_;                  // 1 bit per cell, per block (index column * blocks_[0] + bx)
    std::int64_t column_words_ = 0;               // 64-bit words per block column mask
    std::vector<std::uint64_t> nonzero_;          // per block column (by, bz): bit bx = block not zero
    std::int64_t cells_classified_ = 0;
    int rebuild_threads_ = 1;  // threads of a rebuild (1 for tiny volumes)
    // The split's bookkeeping, level by level: the nodes of a level, the
    // sweeps among them, and the shares (block layers) they are cut into.
    // Kept across builds, so a rebuild allocates little once warm.
    struct Sweep {
        TmpNode* node;
        int axis;
    };
    struct Share {
        std::int32_t sweep, bz_begin, bz_end;
    };
    static constexpr std::int64_t kColumnsPerShare = 256;  // block columns (4x4 rows) per share, about 10-30 us
    std::vector<TmpNode*> level_;
    std::vector<Sweep> sweeps_;
    std::vector<Share> shares_;
    std::vector<Scratch> scratch_;          // per (sweep, thread) of a level
    std::vector<std::uint8_t> scratch_used_;  // which of them a thread began this level
    mutable std::vector<std::vector<std::int32_t>> mixed_lists_;  // per thread: a column's mixed blocks (scratch)
    std::vector<std::deque<TmpNode>> arenas_;
};

}  // namespace kdskip::detail
