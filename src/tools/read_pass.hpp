// SPDX-License-Identifier: Apache-2.0
#pragma once
// Benchmark tool (the tools layer, with the reports): the memory floor of a
// classification. Given the blocks a builder's last rebuild classified voxel
// by voxel (Builder::classified_blocks()), time one plain read of the voxels
// their cells touch (with the one-voxel overlap in cell mode), in the
// classification's order -- per block column, rows, then the classified
// blocks of a row -- with the same threads and vector loads, doing the least
// a pass over those values can (their maximum, compared once).
#include "kdskip/diagnostics.hpp"
#include "kdskip/tree.hpp"
#include "kdskip/volume.hpp"

namespace kdskip::tools {

// Wall-clock milliseconds of one read pass over `volume`'s voxels of
// `blocks` (which describe `volume`'s grid in `mode`).
double read_pass_ms(const Volume& volume, Mode mode, const ClassifiedBlocks& blocks);

}  // namespace kdskip::tools
