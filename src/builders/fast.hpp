#pragma once
// `fast`: the rebuild after a TF edit, done at memory speed or better.
//
//  - prepare: per block of 32x8x8 cells the value range of the voxels the
//    block's cells touch (with the one-voxel overlap in cell mode);
//  - classify: per block an O(1) decision from that range and the TF's
//    closed visible bounds -- empty, full, or mixed -- and only mixed blocks
//    read voxels, 32 cells at a time with SIMD, into a 1-bit-per-cell grid
//    (rows of 32-bit words) plus a per-row mask of its non-zero words;
//  - split: for each node one sweep over its rows gives the occupied
//    rectangle of every slice along the split axis; prefix and suffix unions
//    of those give the tight children of every candidate plane at once.
//    Subtrees are OpenMP tasks.
// Auxiliary memory: 1 bit per cell, 8 bytes per row, a few bytes per block.
#include <deque>
#include <vector>

#include "kdskip/builder.hpp"

namespace kdskip::detail {

class FastBuilder final : public Builder {
public:
    explicit FastBuilder(int threads);
    std::string_view name() const override { return "fast"; }
    std::size_t aux_bytes() const override;

    static constexpr std::int32_t kBlockX = 32, kBlockY = 8, kBlockZ = 8;

private:
    struct TmpNode {
        Box box;
        std::int32_t axis = -1, split = 0;
        TmpNode* child[2] = {nullptr, nullptr};
    };
    // Per-thread buffers of the split sweep, reused across nodes and builds.
    struct Scratch {
        std::vector<std::uint32_t> by_y, by_z, seen;  // OR of rows per y / per z, words
        std::vector<std::int32_t> lo_a, hi_a;         // per y (or z): range of the other axis
        std::vector<Box> slices, lower, upper;        // per slice; per plane
    };

    void do_prepare() override;
    Tree do_build(const TransferFunction& tf, const TreeParams& params) override;
    template <class T>
    void prepare_ranges();
    template <class T>
    std::int64_t classify(const TransferFunction& tf);

    // Occupied rectangle of every slice of b along axis a, into s.slices.
    void sweep(const Box& b, int a, Scratch& s) const;
    void split_node(TmpNode* n, const TreeParams& params, std::int64_t v_root);
    TmpNode* new_node(const Box& b);
    std::int32_t emit(const TmpNode* n, Tree& tree) const;

    std::array<std::int64_t, 3> grid_{0, 0, 0};
    std::array<std::int64_t, 3> blocks_{0, 0, 0};
    std::int64_t row_words_ = 0;  // 32-bit words per row (even, so 64-bit reads stay in the row)
    std::int64_t mask_words_ = 0; // 64-bit words of the per-row non-zero-word mask
    std::vector<std::byte> range_lo_, range_hi_;  // per block, the volume's type
    std::vector<std::uint8_t> has_nan_;           // per block
    std::vector<std::uint8_t> state_;             // per block: what its bits hold now
    std::vector<std::uint32_t> bits_;             // 1 bit per cell, rows (y, z) of row_words_
    std::vector<std::uint64_t> row_mask_;         // per row: bit w set iff word w is non-zero
    std::vector<Scratch> scratch_;
    std::vector<std::deque<TmpNode>> arenas_;
};

}  // namespace kdskip::detail
