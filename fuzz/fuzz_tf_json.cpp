// SPDX-License-Identifier: Apache-2.0
// ParaView transfer-function JSON: a preset parses or is a kdskip::Error; one
// that parses has a sorted, disjoint visible set that agrees with alpha() at
// every breakpoint.
#include <cmath>
#include <cstdlib>
#include <string_view>

#include "kdskip/error.hpp"
#include "kdskip/transfer_function.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    kdskip::TransferFunction tf;
    try {
        tf = kdskip::TransferFunction::parse_paraview(std::string_view(reinterpret_cast<const char*>(data), size));
    } catch (const kdskip::Error&) {
        return 0;
    }
    const auto& visible = tf.visible();
    for (std::size_t i = 0; i < visible.size(); ++i) {
        if (!(visible[i].lo <= visible[i].hi)) std::abort();
        if (i > 0 && visible[i - 1].hi > visible[i].lo) std::abort();
    }
    for (double x : tf.breakpoints()) {
        if (!std::isfinite(x)) continue;
        if (tf.visible_at(x) != (tf.alpha(x) > 0)) std::abort();
    }
    (void)tf.visible_set_hash();
    return 0;
}
