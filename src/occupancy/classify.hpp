// SPDX-License-Identifier: Apache-2.0
#pragma once
// Row kernels of classification, shared by all builders whatever their
// memory layout: a builder hands in pointers to voxel rows.
#include <cstdint>

#include "kdskip/tree.hpp"
#include "occupancy/classifier.hpp"

namespace kdskip::detail {

// out[i] = voxel i of the row is occupied, for i in [0, n).
template <class T, class Out>
inline void classify_voxel_row(const Classifier<T>& c, const T* row, std::int64_t n, Out* out) {
    if constexpr (kTabulated<T>) {
        const std::uint8_t* table = c.table();
        constexpr std::int64_t offset = -std::int64_t(std::numeric_limits<T>::min());
        for (std::int64_t i = 0; i < n; ++i) out[i] = Out(table[std::int64_t(row[i]) + offset]);
    } else {
        for (std::int64_t i = 0; i < n; ++i) out[i] = Out(c.voxel(row[i]));
    }
}

// out[i] = cell i of the row is occupied: the cell spans voxels i, i+1 of the
// four rows r00 (y, z), r10 (y+1, z), r01 (y, z+1), r11 (y+1, z+1).
template <class T, class Out>
inline void classify_cell_row(const Classifier<T>& c, const T* r00, const T* r10, const T* r01, const T* r11,
                              std::int64_t n, Out* out) {
    MinMax<T> prev;
    prev.add(r00[0]);
    prev.add(r10[0]);
    prev.add(r01[0]);
    prev.add(r11[0]);
    for (std::int64_t i = 0; i < n; ++i) {
        MinMax<T> next;
        next.add(r00[i + 1]);
        next.add(r10[i + 1]);
        next.add(r01[i + 1]);
        next.add(r11[i + 1]);
        MinMax<T> cell = next;
        cell.merge(prev);
        out[i] = Out(c.range(cell.lo, cell.hi));
        prev = next;
    }
}

// out[i] = label-mode cell i of the row is occupied: one of its 8 corners
// (voxels i, i+1 of the four rows, as above) is visible. Each voxel column
// (the four rows' voxel j) is looked up once and shared by cells j-1 and j.
template <class T, class Out>
inline void classify_label_row(const Classifier<T>& c, const T* r00, const T* r10, const T* r01, const T* r11,
                               std::int64_t n, Out* out) {
    auto column = [&](std::int64_t j) { return c.voxel(r00[j]) || c.voxel(r10[j]) || c.voxel(r01[j]) || c.voxel(r11[j]); };
    bool prev = column(0);
    for (std::int64_t i = 0; i < n; ++i) {
        const bool next = column(i + 1);
        out[i] = Out(prev || next);
        prev = next;
    }
}

// A row of the grid of `mode` (voxel rows r00 .. r11 as above; voxel mode
// reads r00 only).
template <class T, class Out>
inline void classify_row(const Classifier<T>& c, Mode mode, const T* r00, const T* r10, const T* r01, const T* r11,
                         std::int64_t n, Out* out) {
    switch (mode) {
        case Mode::Voxel: classify_voxel_row(c, r00, n, out); break;
        case Mode::Cell: classify_cell_row(c, r00, r10, r01, r11, n, out); break;
        case Mode::Label: classify_label_row(c, r00, r10, r01, r11, n, out); break;
    }
}

}  // namespace kdskip::detail
