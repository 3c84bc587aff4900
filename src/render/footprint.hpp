// SPDX-License-Identifier: Apache-2.0
#pragma once
// Screen-space ray bounds for `hybrid`: before the rays are marched, the
// occupied blocks (boxes of cells, padded) are projected onto the image; per
// pixel this gives a conservative interval [t_lo, t_hi] of the ray's t (world
// distance from the ray's origin) outside which the ray meets no occupied
// cell. A pixel no box covers (t_lo > t_hi) needs no marching at all; the
// others start at their first occupied box and stop after their last.
//
// Why it is conservative: a sample the marcher would take lies, as computed
// in float, in an occupied cell; the exact ray point at the same t is within
// float rounding of it (far below the padding of a cell and more), so the
// exact ray passes through the padded box at that t. Then (1) the pixel
// centre lies in the projection of the box, which for a box entirely in
// front of the eye (perspective) is the convex hull of its projected corners,
// inside their bounding rectangle (widened by a pixel); a box with a corner
// at or behind the eye plane covers the whole image; orthographic
// projection is affine, so any box works; (2) t lies between the distance
// from the eye to the box and its farthest corner (perspective: t is the
// Euclidean distance along a unit ray from the eye) or between the corners'
// smallest and largest depths (orthographic: t is depth from the image
// plane). The bounds are rounded outwards to float.
#include <array>
#include <cstdint>
#include <vector>

#include "render/view.hpp"

namespace kdskip::detail {

// Boxes of cells [lo, hi) per axis, in voxel coordinates.
struct CellBox {
    std::int32_t lo[3], hi[3];
};

// The outline of the volume box [0, n-1]^3 in the image, to tell without
// setting up each ray whether the rays of a tile meet the box (the renderer
// counts them) where no occupied box covers them: the convex hull of the
// box's projected corners, valid only when every corner lies in front of the
// eye (perspective) or the image plane (orthographic).
struct Silhouette {
    bool valid = false;
    std::vector<std::array<double, 2>> hull;  // counter-clockwise in pixel coordinates (y down)
    double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
};
enum class TileHits : std::uint8_t { Mixed, All, None };
// Pixels [x0, x1) x [y0, y1): All when every pixel centre lies at least
// `margin` pixels inside the outline (every ray meets the box; far beyond
// rounding), None when all lie at least `margin` outside, else Mixed.
TileHits tile_hits(const Silhouette& s, int x0, int y0, int x1, int y1, double margin = 2);

struct RayBounds {
    int width = 0, height = 0;
    std::vector<float> t_lo, t_hi;  // per pixel, rows top to bottom; t_lo > t_hi: no box covers it
    std::int64_t covered = 0;       // pixels some box covers (for tests)
    Silhouette volume;              // of the volume box
    bool covers(std::size_t pixel) const { return t_lo[pixel] <= t_hi[pixel]; }
};

// Projects `boxes` (each widened by `pad` voxels on every side; world
// coordinates are voxel * spacing) onto the image of `view`; `dims`: the
// volume's, for its silhouette.
void compute_ray_bounds(const View& view, const double spacing[3], double pad, const std::vector<CellBox>& boxes,
                        int width, int height, int threads, RayBounds& out, const std::int64_t* dims = nullptr);

}  // namespace kdskip::detail
