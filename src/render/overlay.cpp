// SPDX-License-Identifier: Apache-2.0
// The wireframe of the skipping boxes over a rendered image (--draw-boxes).
#include <algorithm>
#include <cmath>

#include "kdskip/render.hpp"
#include "render/skip_structures.hpp"
#include "render/view.hpp"

namespace kdskip {

namespace {

using detail::Projected;

// Clips the segment a-b to [x0, x1] x [y0, y1] (Liang-Barsky); false if
// nothing is left.
bool clip_2d(Projected& a, Projected& b, double x0, double y0, double x1, double y1) {
    double t_lo = 0, t_hi = 1;
    const double dx = b.x - a.x, dy = b.y - a.y;
    const double p[4] = {-dx, dx, -dy, dy};
    const double q[4] = {a.x - x0, x1 - a.x, a.y - y0, y1 - a.y};
    for (int i = 0; i < 4; ++i) {
        if (p[i] == 0) {
            if (q[i] < 0) return false;
            continue;
        }
        const double t = q[i] / p[i];
        if (p[i] < 0)
            t_lo = std::max(t_lo, t);
        else
            t_hi = std::min(t_hi, t);
    }
    if (t_lo > t_hi) return false;
    const Projected a0 = a;
    a = {a0.x + t_lo * dx, a0.y + t_lo * dy, 0};
    b = {a0.x + t_hi * dx, a0.y + t_hi * dy, 0};
    return true;
}

// Blends a one-pixel line into the image, one dot per pixel step.
void draw_line(Image& img, Projected a, Projected b, const std::array<std::uint8_t, 4>& rgba) {
    if (!clip_2d(a, b, 0, 0, img.width - 1e-9, img.height - 1e-9)) return;
    const int steps = int(std::ceil(std::max(std::abs(b.x - a.x), std::abs(b.y - a.y)))) + 1;
    const double alpha = rgba[3] / 255.0;
    for (int i = 0; i < steps; ++i) {
        const double t = steps == 1 ? 0 : double(i) / (steps - 1);
        const int x = int(a.x + t * (b.x - a.x)), y = int(a.y + t * (b.y - a.y));
        std::uint8_t* p = &img.rgba[(std::size_t(y) * std::size_t(img.width) + std::size_t(x)) * 4];
        for (int c = 0; c < 3; ++c) p[c] = std::uint8_t(std::lround(p[c] + alpha * (rgba[c] - p[c])));
        p[3] = std::max(p[3], rgba[3]);
    }
}

}  // namespace

namespace detail {

void SkipStructures::draw_boxes(Image& image, const Camera& camera, const std::array<std::uint8_t, 4>& rgba) const {
    const View view(camera, volume(), image.width, image.height);
    const auto& sp = volume().spacing();
    for (const auto& b : box_list()) {
        // Corner i has coordinate hi on axis a if bit a of i is set.
        auto corner = [&](int i) {
            return detail::Vec3{b[(i & 1) ? 3 : 0] * sp[0], b[(i & 2) ? 4 : 1] * sp[1], b[(i & 4) ? 5 : 2] * sp[2]};
        };
        for (int i = 0; i < 8; ++i)
            for (int a = 0; a < 3; ++a) {
                const int j = i | (1 << a);
                if (j == i) continue;
                detail::Vec3 p = corner(i), q = corner(j);
                // Keep the part in front of the eye.
                const double dp = view.project(p).depth - view.near_depth();
                const double dq = view.project(q).depth - view.near_depth();
                if (dp < 0 && dq < 0) continue;
                if (dp < 0 || dq < 0) {
                    const double t = dp / (dp - dq);
                    detail::Vec3& behind = dp < 0 ? p : q;
                    for (int c = 0; c < 3; ++c) behind[c] = p[c] + t * (q[c] - p[c]);
                }
                draw_line(image, view.project(p), view.project(q), rgba);
            }
    }
}

}  // namespace detail

}  // namespace kdskip
