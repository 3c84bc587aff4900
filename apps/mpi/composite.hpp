// SPDX-License-Identifier: Apache-2.0
#pragma once
// The per-pixel arithmetic of kdskip-mpi's sort-last compositing, without
// MPI so that the tests run it in one process (docs/distributed.md):
// premultiplied RGBA "over", and the early-ray-termination fix-up.
//
// Why a fix-up: the single-process renderer stops a ray where its opacity
// reaches 0.99. A brick rendered from opacity 0 does not know the opacity in
// front of it, so where the ray turns opaque inside a brick behind others it
// would go on too long (up to 1 % of the remaining light: 2.5/255). With the
// opacity in front of every pixel (an exclusive scan of the bricks'
// opacities in visibility order), the brick where the ray turns opaque
// renders that pixel again starting from that opacity, and every brick behind
// an opaque front contributes nothing; the composite then stops where the
// single-process ray stops (up to float rounding of the opacity near 0.99).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace kdskip::mpi {

// The renderer's early ray termination (src/render/march.hpp kOpaque).
inline constexpr float kOpaque = 0.99f;

// front = front over back (premultiplied RGBA, `pixels` of them).
inline void over(float* front, const float* back, std::size_t pixels) {
    for (std::size_t i = 0; i < pixels; ++i, front += 4, back += 4) {
        const float t = 1 - front[3];
        for (int c = 0; c < 4; ++c) front[c] += t * back[c];
    }
}
// back = front over back.
inline void under(float* back, const float* front, std::size_t pixels) {
    for (std::size_t i = 0; i < pixels; ++i, front += 4, back += 4) {
        const float t = 1 - front[3];
        for (int c = 0; c < 4; ++c) back[c] = front[c] + t * back[c];
    }
}
// The opacity of `front` over `back` (the exclusive scan's operator).
inline float alpha_over(float front, float back) { return front + (1 - front) * back; }

// From a brick's partial image (rendered from opacity 0) and the opacity in
// front of each pixel: zeroes the pixels behind an opaque front, and returns
// per pixel the opacity to render again from (-1: not again), for the pixels
// whose ray turns opaque in this brick behind something (with a margin: a
// pixel rendered again needlessly gets the same value).
inline std::vector<float> plan_rerender(std::vector<float>& rgba, const std::vector<float>& front,
                                        std::int64_t& count) {
    const std::size_t pixels = front.size();
    std::vector<float> start(pixels, -1.0f);
    count = 0;
    for (std::size_t i = 0; i < pixels; ++i) {
        const float a = front[i], mine = rgba[i * 4 + 3];
        if (a >= kOpaque) {
            std::fill_n(&rgba[i * 4], 4, 0.0f);
        } else if (a > 0 && mine > 0 && alpha_over(a, mine) >= kOpaque - 1e-3f) {
            start[i] = a;
            ++count;
        }
    }
    return start;
}

// Puts the pixels rendered again (`again`: from opacity start[i], which its
// opacity includes) into `rgba` as a contribution from opacity 0, so that
// "over" composites them like the others.
inline void apply_rerender(std::vector<float>& rgba, const std::vector<float>& again, const std::vector<float>& start) {
    for (std::size_t i = 0; i < start.size(); ++i) {
        if (start[i] < 0) continue;
        const float inv = 1 / (1 - start[i]);
        for (int c = 0; c < 3; ++c) rgba[i * 4 + std::size_t(c)] = again[i * 4 + std::size_t(c)] * inv;
        rgba[i * 4 + 3] = (again[i * 4 + 3] - start[i]) * inv;
    }
}

}  // namespace kdskip::mpi
