// SPDX-License-Identifier: Apache-2.0
#pragma once
// The occupancy of a multi-channel volume for a renderer that samples every
// channel and mixes them (issue 28): it may skip a sample only where every
// channel's TF makes its cell empty, so what it needs is the union -- a cell
// is occupied iff it is occupied (docs/kdtree-spec.md) for at least one
// channel under that channel's own TF. Dragging one channel's TF reclassifies
// that channel alone and updates the union only where that channel's bits
// may have changed. Implemented in builders/channels.cpp; render and gl see
// only this interface.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "kdskip/transfer_function.hpp"
#include "kdskip/tree.hpp"
#include "kdskip/volume.hpp"
#include "occupancy/cell_bits.hpp"

namespace kdskip {
struct PhaseTimes;  // kdskip/builder.hpp (a layer above this one)
}

namespace kdskip::detail {

class ChannelOccupancy {
public:
    virtual ~ChannelOccupancy() = default;
    virtual int channels() const = 0;
    // Reclassifies `channel` under `tf` (the others keep theirs) and updates
    // the union's bits. Returns the occupied cells of the union. A channel
    // never classified counts as empty.
    virtual std::int64_t classify(int channel, const TransferFunction& tf) = 0;
    // The union's bits, valid until the next classify().
    virtual CellBitsView cell_bits() const = 0;
    // The spec's tree of the union's occupancy (its built_with.tf_hash is 0:
    // no one TF made it); the bits stay.
    virtual Tree tree_from_bits(const TreeParams& params) = 0;
    // Of the last classify(): classify (the channel's bits), index (the
    // union's); of the last tree_from_bits(): split; total: their sum.
    virtual PhaseTimes last_times() const = 0;
    // Bytes held beside the volumes: every channel's ranges and bits, and
    // the union's.
    virtual std::size_t aux_bytes() const = 0;

protected:
    ChannelOccupancy() = default;
    ChannelOccupancy(const ChannelOccupancy&) = default;
    ChannelOccupancy& operator=(const ChannelOccupancy&) = default;
};

// Prepares every channel (once per set of channels; they must have the same
// dims, type and spacing -- check_channels, kdskip/io.hpp -- be 1 to
// kMaxChannels, and outlive the object). `mode`: Mode::Cell (the renderer's)
// or Mode::Voxel; `threads` as make_builder's.
std::unique_ptr<ChannelOccupancy> make_channel_occupancy(std::vector<const Volume*> channels, Mode mode, int threads);

}  // namespace kdskip::detail
