// SPDX-License-Identifier: Apache-2.0
#pragma once
// The fast builder's measured tuning constants, in one place. Each comes
// from rebuild timings (docs/fast-builder.md, bench/fast_targets.sh; the
// machines are named there); they change speed only, never the tree.
#include <cstdint>

namespace kdskip::detail::fast_tuning {

// Below this many voxels a classification takes tens of microseconds, and
// waking a second thread costs as much as it saves: one thread.
inline constexpr std::int64_t kMinVoxelsForThreads = std::int64_t{1} << 18;

// Below this many cells in the root the levels of the split hold a few
// microseconds of work each, less than the barriers between them cost: the
// split runs on one thread, outside any parallel region.
inline constexpr std::int64_t kMinRootCellsForThreads = std::int64_t{1} << 20;

// A large node's sweep is cut into shares of about this many block columns
// (4x4 rows each), about 10-30 us of work a share ...
inline constexpr std::int64_t kColumnsPerShare = 256;
// ... and into at most this many shares per thread.
inline constexpr std::int64_t kMaxSharesPerThread = 4;

}  // namespace kdskip::detail::fast_tuning
