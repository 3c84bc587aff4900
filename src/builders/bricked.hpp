// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <vector>

#include "kdskip/builder.hpp"
#include "occupancy/bricks.hpp"

namespace kdskip::detail {

// The paper's partial-SVT builders: `ser-split` (tight-box queries answered
// serially by summing over bricks) and `par` (local tight boxes of the
// overlapped bricks computed in parallel, then united).
class BrickedBuilder final : public Builder {
public:
    BrickedBuilder(int threads, bool parallel_queries) : Builder(threads), parallel_queries_(parallel_queries) {}
    std::string_view name() const override { return parallel_queries_ ? "par" : "ser-split"; }
    std::size_t aux_bytes() const override;

private:
    void do_prepare() override;
    Tree do_build(const TransferFunction& tf, const TreeParams& params) override;
    template <class T>
    void classify(const TransferFunction& tf);
    void build_tables();
    std::int64_t count(const Box& r) const;      // occupied cells of r
    Box tight_serial(const Box& r) const;        // ser-split
    Box tight_parallel(const Box& r) const;      // par

    bool parallel_queries_;
    BrickLayout layout_;
    std::vector<std::byte> swizzled_;      // prepare: span^3 voxels per brick
    std::vector<std::uint8_t> occupancy_;  // per build: 0/1 per cell, brick after brick
    std::vector<std::uint16_t> svt_;       // per build: inclusive 16-bit SVT per brick
    std::vector<std::uint16_t> brick_count_;  // occupied cells per brick (<= 32768)
};

}  // namespace kdskip::detail
