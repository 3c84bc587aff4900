// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <vector>

#include "kdskip/builder.hpp"
#include "occupancy/svt.hpp"

namespace kdskip::detail {

class SerBuilder final : public Builder {
public:
    explicit SerBuilder(int threads) : Builder(threads) {}
    std::string_view name() const override { return "ser"; }
    std::size_t aux_bytes() const override;

private:
    void do_prepare() override;
    Tree do_build(const TransferFunction& tf, const TreeParams& params) override;

    std::vector<std::uint8_t> occupancy_;
    SummedVolumeTable<std::uint32_t> svt32_;
    SummedVolumeTable<std::uint64_t> svt64_;
};

}  // namespace kdskip::detail
