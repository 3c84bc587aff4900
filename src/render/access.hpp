// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the GL renderer (src/gl) reads of a CPU Renderer after
// set_transfer_function: the TF tables, the per-cell occupancy bits and
// block distances, the macrocells. Read-only; valid until the next
// set_transfer_function.
#include <algorithm>
#include <cmath>

#include "builders/fast.hpp"
#include "kdskip/error.hpp"
#include "kdskip/render.hpp"
#include "render/empty_space.hpp"
#include "render/macrocells.hpp"
#include "render/march.hpp"

namespace kdskip::detail {

struct RendererAccess {
    // The TF table for `step` (the cached one, or built now into `scratch`).
    static const Classification& table(const Renderer& r, double step, Classification& scratch) {
        if (!r.table_) throw Error("renderer: set_transfer_function() must come before render()");
        if (step == r.table_->step) return *r.table_;
        scratch = make_classification(*r.tf_, r.data_lo_, r.data_hi_, step, r.threads_);
        return scratch;
    }
    // The fast builder's per-cell bits (hybrid, and int32 / float64 volumes).
    static const CellBitsView* bits(const Renderer& r, CellBitsView& out) {
        if (!r.blocks_ || !r.fast_) return nullptr;
        out = r.fast_->cell_bits();
        return &out;
    }
    static const BlockDistance* blocks(const Renderer& r) { return r.blocks_.get(); }
    static const Macrocells* grid(const Renderer& r) { return r.grid_.get(); }
    static bool gate_by_bits(const Renderer& r) { return r.gate_by_bits_; }
};

// Sample indices are exact in float up to 2^24: the check of Renderer::render.
// (dims: the whole volume's, for a brick.)
inline void check_samples_per_ray(const Dims& d, const std::array<double, 3>& sp, double step) {
    const double diagonal = std::hypot(double(d[0] - 1) * sp[0], double(d[1] - 1) * sp[1], double(d[2] - 1) * sp[2]);
    if (diagonal / (step * std::min({sp[0], sp[1], sp[2]})) > double(1 << 23))
        throw Error("step too small for this volume: more than 2^23 samples per ray");
}

}  // namespace kdskip::detail
