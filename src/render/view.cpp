// SPDX-License-Identifier: Apache-2.0
#include "render/view.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace kdskip::detail {

namespace {

// Sine and cosine of an angle in degrees, exact at multiples of 90 so that
// axis-aligned views give exactly axis-aligned rays.
std::array<double, 2> sincos_deg(double deg) {
    const double r = std::fmod(deg, 360.0);
    if (std::fmod(r, 90.0) == 0) {
        switch ((static_cast<int>(r / 90.0) + 4) % 4) {
            case 0: return {0.0, 1.0};
            case 1: return {1.0, 0.0};
            case 2: return {0.0, -1.0};
            default: return {-1.0, 0.0};
        }
    }
    const double rad = r * std::numbers::pi / 180.0;
    return {std::sin(rad), std::cos(rad)};
}

// The bounding sphere leaves this much room around the volume in the view.
constexpr double kMargin = 1.04;

}  // namespace

View::View(const Camera& camera, const Volume& volume, int width, int height)
    : View(camera, volume.dims(), volume.spacing(), width, height) {}

View::View(const Camera& camera, const Dims& dims, const std::array<double, 3>& spacing, int width, int height)
    : width_(width), height_(height), ortho_(camera.ortho) {
    Vec3 centre, extent;
    for (int a = 0; a < 3; ++a) {
        extent[a] = double(dims[std::size_t(a)] - 1) * spacing[std::size_t(a)];
        centre[a] = 0.5 * extent[a];
    }
    const double radius = 0.5 * std::hypot(extent[0], extent[1], extent[2]);
    const auto [sin_az, cos_az] = sincos_deg(camera.azimuth);
    const auto [sin_el, cos_el] = sincos_deg(camera.elevation);
    // From the centre towards the eye; right stays horizontal, so the basis
    // is well defined even looking straight down.
    const Vec3 back{sin_az * cos_el, -cos_az * cos_el, sin_el};
    forward_ = {-back[0], -back[1], -back[2]};
    right_ = {cos_az, sin_az, 0.0};
    up_ = {right_[1] * forward_[2] - right_[2] * forward_[1], right_[2] * forward_[0] - right_[0] * forward_[2],
           right_[0] * forward_[1] - right_[1] * forward_[0]};

    // The sphere fills the smaller image side; the other side shows more.
    const double tan_half = std::tan(0.5 * camera.fov * std::numbers::pi / 180.0);
    const double framing = kMargin / std::sin(std::atan(tan_half));  // distance / radius
    const double distance = radius * camera.distance.value_or(framing);
    for (int a = 0; a < 3; ++a) eye_[a] = centre[a] + distance * back[a];
    const double half_small = ortho_ ? kMargin * radius : tan_half;
    const double aspect = double(width) / double(height);
    half_w_ = aspect >= 1 ? half_small * aspect : half_small;
    half_h_ = aspect >= 1 ? half_small : half_small / aspect;
    near_ = ortho_ ? 0.0 : 1e-6 * std::max(radius, 1e-300);
}

Ray View::ray(int px, int py) const {
    const double u = ((px + 0.5) / width_ * 2.0 - 1.0) * half_w_;
    const double v = (1.0 - (py + 0.5) / height_ * 2.0) * half_h_;
    Ray r;
    if (ortho_) {
        for (int a = 0; a < 3; ++a) r.origin[a] = eye_[a] + u * right_[a] + v * up_[a];
        r.dir = forward_;
        return r;
    }
    r.origin = eye_;
    double len = 0;
    for (int a = 0; a < 3; ++a) {
        r.dir[a] = forward_[a] + u * right_[a] + v * up_[a];
        len += r.dir[a] * r.dir[a];
    }
    len = std::sqrt(len);
    for (double& c : r.dir) c /= len;
    return r;
}

Projected View::project(const Vec3& w) const {
    const Vec3 rel{w[0] - eye_[0], w[1] - eye_[1], w[2] - eye_[2]};
    auto dot = [&](const Vec3& b) { return rel[0] * b[0] + rel[1] * b[1] + rel[2] * b[2]; };
    const double depth = dot(forward_);
    double u = dot(right_), v = dot(up_);
    if (!ortho_) {
        u /= depth;
        v /= depth;
    }
    return {(u / half_w_ + 1.0) * 0.5 * width_, (1.0 - v / half_h_) * 0.5 * height_, depth};
}

}  // namespace kdskip::detail
