// SPDX-License-Identifier: Apache-2.0
#pragma once
// Tight boxes by shrinking (Vidal et al.): given O(1)-ish occupancy counts of
// boxes, peel empty slabs off each side of the region.
#include <cstdint>

#include "kdskip/tree.hpp"

namespace kdskip::detail {

template <class CountFn>
Box shrink_to_tight(Box r, CountFn&& count) {
    if (r.empty() || count(r) == 0) return kEmptyBox;
    for (int a = 0; a < 3; ++a) {
        Box slab = r;
        for (;;) {  // lower side
            slab.lo[a] = r.lo[a];
            slab.hi[a] = r.lo[a] + 1;
            if (count(slab) != 0) break;
            ++r.lo[a];
        }
        for (;;) {  // upper side
            slab.lo[a] = r.hi[a] - 1;
            slab.hi[a] = r.hi[a];
            if (count(slab) != 0) break;
            --r.hi[a];
        }
    }
    return r;
}

}  // namespace kdskip::detail
