// SPDX-License-Identifier: Apache-2.0
#pragma once
// The camera of kdskip::Camera turned into rays: an orthonormal basis in
// world coordinates (voxel index * spacing), the eye, and the image plane.
#include <array>
#include <optional>

#include "kdskip/render.hpp"

namespace kdskip::detail {

using Vec3 = std::array<double, 3>;

struct Ray {
    Vec3 origin, dir;  // world coordinates, dir of unit length
};

// Where a world point lands in the image: pixel coordinates (x right, y
// down, pixel centres at +0.5) and depth along the view direction.
struct Projected {
    double x, y, depth;
};

class View {
public:
    View(const Camera& camera, const Volume& volume, int width, int height);
    // The view of a volume of these dims and spacing (a brick's whole volume).
    View(const Camera& camera, const Dims& dims, const std::array<double, 3>& spacing, int width, int height);

    // The ray through the centre of pixel (px, py), row 0 at the top.
    Ray ray(int px, int py) const;
    Projected project(const Vec3& world) const;
    bool ortho() const { return ortho_; }
    // The eye (perspective; orthographic: the centre of the image plane).
    const Vec3& eye() const { return eye_; }
    const Vec3& forward() const { return forward_; }
    // Points with a smaller depth are behind the eye (perspective) or the
    // image plane (orthographic).
    double near_depth() const { return near_; }
    // The eye, the basis and the image plane's half extents, for a renderer
    // that makes the rays elsewhere (the GL compute shader).
    struct Basis {
        Vec3 eye, forward, right, up;
        double half_w, half_h;
    };
    Basis basis() const { return {eye_, forward_, right_, up_, half_w_, half_h_}; }

private:
    Vec3 eye_{}, forward_{}, right_{}, up_{};
    // Half extents of the image plane: tangents of the half angles
    // (perspective) or world lengths (orthographic).
    double half_w_ = 1, half_h_ = 1, near_ = 0;
    int width_ = 1, height_ = 1;
    bool ortho_ = false;
};

}  // namespace kdskip::detail
