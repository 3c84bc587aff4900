// SPDX-License-Identifier: Apache-2.0
#include "render/footprint.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "util/parallel.hpp"

namespace kdskip::detail {

namespace {

// A box's footprint: pixels [x0, x1] x [y0, y1] (inclusive, inside the
// image; x0 > x1 when it covers none) and its t bounds.
struct Footprint {
    std::int32_t x0, x1, y0, y1;
    float t_lo, t_hi;
};

float round_down(double x) {
    float f = float(x);
    if (double(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
    return f;
}
float round_up(double x) {
    float f = float(x);
    if (double(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
    return f;
}

Footprint project_box(const View& view, const double spacing[3], double pad, const CellBox& b, int width, int height) {
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        lo[a] = (double(b.lo[a]) - pad) * spacing[a];
        hi[a] = (double(b.hi[a]) + pad) * spacing[a];
    }
    const Vec3& eye = view.eye();
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    double dmin = INFINITY, dmax = -INFINITY, far2 = 0;
    for (int c = 0; c < 8; ++c) {
        const Vec3 w{(c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1], (c & 4) ? hi[2] : lo[2]};
        const Projected p = view.project(w);
        xmin = std::min(xmin, p.x);
        xmax = std::max(xmax, p.x);
        ymin = std::min(ymin, p.y);
        ymax = std::max(ymax, p.y);
        dmin = std::min(dmin, p.depth);
        dmax = std::max(dmax, p.depth);
        double d2 = 0;
        for (int a = 0; a < 3; ++a) d2 += (w[a] - eye[a]) * (w[a] - eye[a]);
        far2 = std::max(far2, d2);
    }
    Footprint f{0, width - 1, 0, height - 1, 0, 0};
    double t_lo, t_hi;
    if (view.ortho()) {
        t_lo = dmin;
        t_hi = dmax;
    } else {
        double near2 = 0;  // squared distance from the eye to the box
        for (int a = 0; a < 3; ++a) {
            const double q = std::clamp(eye[a], lo[a], hi[a]) - eye[a];
            near2 += q * q;
        }
        t_lo = std::sqrt(near2);
        t_hi = std::sqrt(far2);
        // The corners' hull is the box's projection only in front of the eye.
        if (!(dmin > view.near_depth())) {
            xmin = ymin = -INFINITY;
            xmax = ymax = INFINITY;
        }
    }
    // Relative slack for the rounding of the distances (the padding covers
    // the rays' own rounding).
    t_lo -= 1e-9 * std::abs(t_lo);
    t_hi += 1e-9 * std::abs(t_hi);
    f.t_lo = round_down(t_lo);
    f.t_hi = round_up(t_hi);
    // Pixel px's centre projects to px + 0.5; one pixel of slack each side.
    auto first = [](double v, int n) {
        if (!(v > -1e9)) return 0;  // -inf or NaN: from the image's start
        return int(std::clamp(std::floor(v - 0.5) - 1, 0.0, double(n)));
    };
    auto last = [](double v, int n) {
        if (!(v < 1e9)) return n - 1;
        return int(std::clamp(std::ceil(v - 0.5) + 1, -1.0, double(n - 1)));
    };
    f.x0 = first(xmin, width);
    f.x1 = last(xmax, width);
    f.y0 = first(ymin, height);
    f.y1 = last(ymax, height);
    return f;
}

double cross(const std::array<double, 2>& o, const std::array<double, 2>& a, const std::array<double, 2>& b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

Silhouette volume_silhouette(const View& view, const std::int64_t dims[3], const double spacing[3]) {
    Silhouette s;
    std::vector<std::array<double, 2>> pts;
    for (int c = 0; c < 8; ++c) {
        Vec3 w;
        for (int a = 0; a < 3; ++a) w[a] = (c >> a & 1) ? double(dims[a] - 1) * spacing[a] : 0.0;
        const Projected p = view.project(w);
        // In front, with room: the hull is then the box's projection, and
        // every ray through it meets the box at positive t.
        if (!(p.depth > view.near_depth() + 1e-3) || !std::isfinite(p.x) || !std::isfinite(p.y)) return s;
        pts.push_back({p.x, p.y});
    }
    std::sort(pts.begin(), pts.end());
    std::vector<std::array<double, 2>> h(2 * pts.size());
    std::size_t k = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {  // Andrew's monotone chain
        while (k >= 2 && cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
        h[k++] = pts[i];
    }
    for (std::size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {
        while (k >= t && cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
        h[k++] = pts[i];
    }
    h.resize(k > 1 ? k - 1 : k);
    if (h.size() < 3) return s;
    s.hull = std::move(h);
    s.xmin = s.xmax = s.hull[0][0];
    s.ymin = s.ymax = s.hull[0][1];
    for (const auto& p : s.hull) {
        s.xmin = std::min(s.xmin, p[0]);
        s.xmax = std::max(s.xmax, p[0]);
        s.ymin = std::min(s.ymin, p[1]);
        s.ymax = std::max(s.ymax, p[1]);
    }
    s.valid = true;
    return s;
}

}  // namespace

TileHits tile_hits(const Silhouette& s, int x0, int y0, int x1, int y1, double margin) {
    if (!s.valid || x0 >= x1 || y0 >= y1) return TileHits::Mixed;
    // Pixel centres of the tile's corners.
    const double cx[2] = {x0 + 0.5, x1 - 0.5}, cy[2] = {y0 + 0.5, y1 - 0.5};
    if (cx[1] < s.xmin - margin || cx[0] > s.xmax + margin || cy[1] < s.ymin - margin || cy[0] > s.ymax + margin)
        return TileHits::None;
    bool all_inside = true;
    const std::size_t n = s.hull.size();
    for (std::size_t i = 0; i < n; ++i) {
        const auto& a = s.hull[i];
        const auto& b = s.hull[(i + 1) % n];
        const double ex = b[0] - a[0], ey = b[1] - a[1], len = std::hypot(ex, ey);
        if (!(len > 0)) return TileHits::Mixed;
        // Signed distance to the edge's line, positive on the hull's side.
        double dmin = INFINITY, dmax = -INFINITY;
        for (double x : cx)
            for (double y : cy) {
                const double d = (ex * (y - a[1]) - ey * (x - a[0])) / len;
                dmin = std::min(dmin, d);
                dmax = std::max(dmax, d);
            }
        if (dmax < -margin) return TileHits::None;  // all beyond this edge
        if (dmin < margin) all_inside = false;
    }
    return all_inside ? TileHits::All : TileHits::Mixed;
}

void compute_ray_bounds(const View& view, const double spacing[3], double pad, const std::vector<CellBox>& boxes,
                        int width, int height, int threads, RayBounds& out, const std::int64_t* dims) {
    out.width = width;
    out.height = height;
    out.volume = dims ? volume_silhouette(view, dims, spacing) : Silhouette{};
    const std::size_t pixels = std::size_t(width) * std::size_t(height);
    out.t_lo.assign(pixels, INFINITY);
    out.t_hi.assign(pixels, -INFINITY);
    std::vector<Footprint> prints(boxes.size());
    par::parallel_for(0, std::int64_t(boxes.size()), threads, [&](std::int64_t i) {
        prints[std::size_t(i)] = project_box(view, spacing, pad, boxes[std::size_t(i)], width, height);
        Footprint& f = prints[std::size_t(i)];
        if (!(f.t_lo <= f.t_hi)) f = {0, width - 1, 0, height - 1, -INFINITY, INFINITY};
    }, 256);
    // Bands of rows, each over every footprint.
    constexpr int kBand = 16;
    std::atomic<std::int64_t> covered{0};
    par::parallel_for(0, (height + kBand - 1) / kBand, threads, [&](std::int64_t band) {
        const int y_begin = int(band) * kBand, y_end = std::min(height, y_begin + kBand);
        for (const Footprint& f : prints) {
            const int y0 = std::max(f.y0, y_begin), y1 = std::min(f.y1, y_end - 1);
            if (y0 > y1 || f.x0 > f.x1) continue;
            for (int y = y0; y <= y1; ++y) {
                float* lo = out.t_lo.data() + std::size_t(y) * std::size_t(width);
                float* hi = out.t_hi.data() + std::size_t(y) * std::size_t(width);
                for (int x = f.x0; x <= f.x1; ++x) {
                    lo[x] = std::min(lo[x], f.t_lo);
                    hi[x] = std::max(hi[x], f.t_hi);
                }
            }
        }
        std::int64_t n = 0;
        for (std::size_t i = std::size_t(y_begin) * std::size_t(width); i < std::size_t(y_end) * std::size_t(width); ++i)
            n += out.t_lo[i] <= out.t_hi[i];
        covered += n;
    });
    out.covered = covered;
}

}  // namespace kdskip::detail
