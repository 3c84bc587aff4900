// SPDX-License-Identifier: Apache-2.0
#pragma once
// What a renderer needs of a builder beyond its tree: the per-cell occupancy
// of a TF as bits, and the tree split from those bits without classifying
// again. The fast builder implements it (Builder::cell_occupancy()); render
// and gl see only this interface, never a builder's own header.
#include <cstdint>

#include "kdskip/transfer_function.hpp"
#include "kdskip/tree.hpp"
#include "occupancy/cell_bits.hpp"

namespace kdskip::detail {

class CellOccupancy {
public:
    virtual ~CellOccupancy() = default;
    // The occupancy of `tf`, one bit per cell (the builder must have been
    // prepared in cell mode, or label mode for label volumes). Returns the
    // occupied cells.
    virtual std::int64_t classify(const TransferFunction& tf) = 0;
    // The bits of the last classify(), valid until the next classify() or
    // prepare().
    virtual CellBitsView cell_bits() const = 0;
    // The tree build(tf, params) returns, split from the bits of the last
    // classify(tf) (which must have been for this tf); the bits stay.
    virtual Tree tree_from_bits(const TransferFunction& tf, const TreeParams& params) = 0;

protected:
    CellOccupancy() = default;
    CellOccupancy(const CellOccupancy&) = default;
    CellOccupancy& operator=(const CellOccupancy&) = default;
};

}  // namespace kdskip::detail
