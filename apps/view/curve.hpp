// SPDX-License-Identifier: Apache-2.0
#pragma once
// The TF editor's opacity curve, thinned for drawing. A TF may hold a million
// points (`kdskip build` takes such a file); Dear ImGui's AddPolyline puts
// its points on the stack (alloca) and a circle per point costs vertices,
// so the editor draws at most a few points per pixel column instead, while
// the TF keeps every point. Plain C++ (no ImGui), so that the tests check it.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

namespace kdskip::view {

// The points to draw of a polyline of n points, at(i) = {x, y} in pixels,
// with x non-decreasing: in each pixel column (floor(x)) its first and last
// points and its lowest and highest, in their order; indices into 0..n-1,
// increasing. Drawn, the thinned polyline covers what the whole one covers
// to within the pixel: in each column the same vertical extent, and the same
// segments between columns (a column's last point and the next one's first
// are neighbours in both). At most 4 indices per column.
template <class At>
std::vector<std::size_t> thin_polyline(std::size_t n, At at) {
    std::vector<std::size_t> keep;
    std::size_t i = 0;
    while (i < n) {
        const std::array<float, 2> first = at(i);
        const float column = std::floor(first[0]);
        std::size_t low = i, high = i, last = i;
        float y_low = first[1], y_high = first[1];
        std::size_t j = i + 1;
        for (; j < n; ++j) {
            const std::array<float, 2> p = at(j);
            if (!(std::floor(p[0]) == column)) break;
            if (p[1] < y_low) y_low = p[1], low = j;
            if (p[1] > y_high) y_high = p[1], high = j;
            last = j;
        }
        std::array<std::size_t, 4> column_keep{i, low, high, last};
        std::sort(column_keep.begin(), column_keep.end());
        for (std::size_t k = 0; k < column_keep.size(); ++k)
            if (k == 0 || column_keep[k] != column_keep[k - 1]) keep.push_back(column_keep[k]);
        i = j;
    }
    return keep;
}

}  // namespace kdskip::view
