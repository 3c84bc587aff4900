// SPDX-License-Identifier: Apache-2.0
#pragma once
// What a builder's last rebuild did, for benchmarks and tools (not needed to
// build or use a tree): Builder::classified_blocks().
#include <array>
#include <cstdint>
#include <vector>

namespace kdskip {

// The cells the last rebuild classified voxel by voxel, as blocks of the
// grid: the rest it decided from per-block value ranges without reading
// voxels. A benchmark can time a plain read of those blocks' voxels (the
// memory floor of the classification) in the same order and with the same
// threads.
struct ClassifiedBlocks {
    std::array<std::int64_t, 3> block_cells{0, 0, 0};  // cells per block, per axis
    std::array<std::int64_t, 3> blocks{0, 0, 0};       // blocks per axis
    // Per block, index (bz * blocks[1] + by) * blocks[0] + bx: 1 if its
    // cells were classified voxel by voxel (rows along x, then y, then z).
    std::vector<std::uint8_t> classified;
    int threads = 1;  // threads the classification ran on

    // Cells of the classified blocks (an upper bound at the grid's far border).
    std::int64_t cells() const {
        std::int64_t n = 0;
        for (const std::uint8_t c : classified) n += c;
        return n * block_cells[0] * block_cells[1] * block_cells[2];
    }
};

}  // namespace kdskip
