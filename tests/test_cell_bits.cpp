// SPDX-License-Identifier: Apache-2.0
// The fast builder's occupancy bits (src/occupancy/cell_bits.hpp), read
// through their view, against the brute-force occupancy of the reference,
// across TF changes: every cell's bit, read from its line without the
// non-zero masks (the lines of blocks that turned empty must be cleared),
// and the masks (a block marked zero holds no occupied cell).
#include <algorithm>
#include <random>

#include "builders/fast.hpp"
#include "kdskip/reference.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

TEST(CellBits, MatchTheReferenceAcrossTfChanges) {
    std::mt19937 rng(7);
    std::int64_t occupied = 0, cells = 0;  // over all rounds: the test must see both kinds
    for (const Dims dims : {Dims{70, 9, 13}, Dims{33, 40, 6}, Dims{130, 17, 9}}) {
        Volume vol = Volume::zeros(dims, ScalarType::UInt8);
        auto* v = vol.mutable_as<std::uint8_t>();
        // Smooth blobs on a noisy floor, so that blocks are empty, full and mixed.
        std::uniform_int_distribution<int> noise(0, 40);
        for (std::int64_t z = 0; z < dims[2]; ++z)
            for (std::int64_t y = 0; y < dims[1]; ++y)
                for (std::int64_t x = 0; x < dims[0]; ++x)
                    v[(z * dims[1] + y) * dims[0] + x] =
                        std::uint8_t(std::min(255, int(x * 3 % 200) * (y % 5 == 0) + noise(rng)));
        for (Mode mode : {Mode::Cell, Mode::Voxel}) {
            detail::FastBuilder b(2);
            b.prepare(vol, mode);
            for (int round = 0; round < 6; ++round) {
                const TransferFunction tf = round == 3 ? TransferFunction::alpha_range(300, 400)  // nothing
                                                       : testing::random_tf(rng, 0, 255);
                b.build(tf, {});
                const auto occ = reference::occupancy(vol, tf, mode);
                const detail::CellBitsView bits = b.cell_bits();
                const auto g = grid_dims(dims, mode);
                ASSERT_EQ(bits.grid, g);
                std::int64_t i = 0, mismatches = 0;
                for (std::int64_t z = 0; z < g[2]; ++z)
                    for (std::int64_t y = 0; y < g[1]; ++y)
                        for (std::int64_t x = 0; x < g[0]; ++x, ++i)
                            mismatches += bits.occupied(x, y, z) != (occ[std::size_t(i)] != 0) ||
                                          (occ[std::size_t(i)] != 0 && !bits.block_nonzero(x / 32, y / 4, z / 4));
                occupied += std::count(occ.begin(), occ.end(), 1);
                cells += std::int64_t(occ.size());
                ASSERT_EQ(mismatches, 0) << "round " << round << ", mode " << mode_name(mode);
            }
        }
    }
    EXPECT_GT(occupied, cells / 20);
    EXPECT_LT(occupied, cells - cells / 20);
}

}  // namespace
}  // namespace kdskip
