#pragma once
// The ray caster's inner loop, shared by every skipping mode.
//
// Why the three modes give identical images: a ray's samples are the lattice
// t_k = t0 + k * dt, and `march` is the only code that turns a k into a
// colour (one compiled copy per scalar type, never inlined, so the compiler
// cannot contract floating-point expressions differently per mode). A mode
// only chooses which k reach it, in increasing order, and may leave out a k
// only if that sample's opacity is 0, i.e. if the cell that holds the sample
// position (the cell the trilinear lookup reads) is unoccupied in `cell`
// mode: the interpolated value lies within the range of that cell's 8
// corners (each lerp is clamped to its two inputs), and an unoccupied cell's
// range holds no visible value.
//
//  - none:   every k of the ray.
//  - kdtree: for each leaf, front to back, the k whose position falls in a
//            cell of that leaf (a conservative k range from the ray/box
//            intersection, then an exact per-sample cell test). Along a ray
//            each coordinate of the sample positions is monotone in k, so
//            the cells on the near side of a split plane all come before
//            those on the far side: leaf order = sample order.
//  - grid:   a 3-D DDA walks the macrocells along the ray; each run of
//            visible ones yields its k range (rounded outwards, each k once).
//            Rounding may attribute a sample near a macrocell face, edge or
//            corner to a neighbour of its true macrocell: harmless, because
//            each macrocell's value range also covers the cells just around
//            it (see macrocells.hpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "kdskip/render.hpp"

namespace kdskip::detail {

using Vec3 = std::array<double, 3>;
using Cell = std::array<std::int64_t, 3>;

// Accumulated opacity at which a ray stops.
inline constexpr double kOpaque = 0.99;

// A ray in continuous voxel coordinates (voxel centres at integers), with
// its parameter t in world units, clipped to the volume box [0, n-1]^3.
struct RaySetup {
    Vec3 o, d, inv_d;  // origin, direction (world direction / spacing), 1/d
    Vec3 dir_world;    // unit direction in world coordinates (for shading)
    double t0 = 0, t1 = -1, dt = 1;  // entry, exit, sample spacing
    std::int64_t k_last = -1;        // samples k = 0 .. k_last
    double eps = 0;  // a length in voxels far above the rounding of positions
    bool hit() const { return k_last >= 0; }
    double t(std::int64_t k) const { return std::fma(double(k), dt, t0); }
};

// [enter, exit] of the ray in the box [lo - pad, hi + pad] (voxel
// coordinates; pad < 0 shrinks); enter > exit if it misses.
inline std::array<double, 2> slab(const RaySetup& r, const Vec3& lo, const Vec3& hi, double pad) {
    double te = -INFINITY, tx = INFINITY;
    for (int a = 0; a < 3; ++a) {
        if (r.d[a] == 0) {
            if (r.o[a] < lo[a] - pad || r.o[a] > hi[a] + pad) return {1, 0};
            continue;
        }
        double ta = (lo[a] - pad - r.o[a]) * r.inv_d[a], tb = (hi[a] + pad - r.o[a]) * r.inv_d[a];
        if (ta > tb) std::swap(ta, tb);
        te = std::max(te, ta);
        tx = std::min(tx, tb);
    }
    return {te, tx};
}

// Samples whose t lies in [te, tx], as a k range clipped to the ray
// (rounded outwards: callers test each sample exactly or pad the interval).
inline std::array<std::int64_t, 2> sample_range(const RaySetup& r, double te, double tx) {
    const double lo = std::floor((std::max(te, r.t0) - r.t0) / r.dt);
    const double hi = std::ceil((std::min(tx, r.t1) - r.t0) / r.dt);
    return {std::max<std::int64_t>(0, std::int64_t(lo)), std::min(r.k_last, std::int64_t(hi))};
}

// The volume as a trilinear field.
template <class T>
struct Field {
    const T* data;
    std::int64_t nx, ny, nz, sy, sz;  // dims, strides

    // The cell the lookup at p reads: floor, kept inside the grid.
    Cell cell(const Vec3& p) const {
        return {std::clamp<std::int64_t>(std::int64_t(std::floor(p[0])), 0, nx - 2),
                std::clamp<std::int64_t>(std::int64_t(std::floor(p[1])), 0, ny - 2),
                std::clamp<std::int64_t>(std::int64_t(std::floor(p[2])), 0, nz - 2)};
    }
    // a + f (b - a), clamped to [min(a, b), max(a, b)] so that rounding can
    // never leave the corners' range (the skipping proof needs it); NaN
    // stays NaN.
    static double lerp(double a, double b, double f) {
        const double x = std::fma(f, b - a, a);
        return std::min(std::max(x, std::min(a, b)), std::max(a, b));
    }
    double value(const Vec3& p, const Cell& c) const {
        const double fx = p[0] - double(c[0]), fy = p[1] - double(c[1]), fz = p[2] - double(c[2]);
        const T* q = data + c[0] + c[1] * sy + c[2] * sz;
        const double x00 = lerp(double(q[0]), double(q[1]), fx);
        const double x10 = lerp(double(q[sy]), double(q[sy + 1]), fx);
        const double x01 = lerp(double(q[sz]), double(q[sz + 1]), fx);
        const double x11 = lerp(double(q[sz + sy]), double(q[sz + sy + 1]), fx);
        return lerp(lerp(x00, x10, fy), lerp(x01, x11, fy), fz);
    }
    // Value at p clamped into the volume (for gradients near the border).
    double value_clamped(Vec3 p) const {
        p[0] = std::clamp(p[0], 0.0, double(nx - 1));
        p[1] = std::clamp(p[1], 0.0, double(ny - 1));
        p[2] = std::clamp(p[2], 0.0, double(nz - 1));
        return value(p, cell(p));
    }
};

// What every sample needs: the field, the TF, the shading switch.
template <class T>
struct MarchContext {
    Field<T> field;
    const TransferFunction* tf;
    double visible_lo, visible_hi;  // hull of the TF's visible set
    double opacity_exponent;        // step in units of the smallest spacing
    bool shading;
    Vec3 spacing;

    // alpha(v): the hull test is only a shortcut (alpha is 0 outside it).
    double alpha(double v) const { return v >= visible_lo && v <= visible_hi ? tf->alpha(v) : 0.0; }
};

// Integer box of cells [lo, hi) a march may sample.
struct CellBox {
    Cell lo, hi;
    bool contains(const Cell& c) const {
        return c[0] >= lo[0] && c[0] < hi[0] && c[1] >= lo[1] && c[1] < hi[1] && c[2] >= lo[2] && c[2] < hi[2];
    }
};

struct Accum {
    double r = 0, g = 0, b = 0, a = 0;  // premultiplied colour, opacity
    std::int64_t samples = 0;
    bool done = false;  // opaque: early ray termination
};

// Blinn-Phong with a headlight: the half vector is the view vector.
template <class T>
void shade(const MarchContext<T>& c, const RaySetup& r, const Vec3& p, std::array<double, 3>& rgb) {
    Vec3 g;
    double len2 = 0;
    for (int a = 0; a < 3; ++a) {
        Vec3 p1 = p, p0 = p;
        p1[a] += 1;
        p0[a] -= 1;
        g[a] = (c.field.value_clamped(p1) - c.field.value_clamped(p0)) / (2 * c.spacing[a]);
        len2 += g[a] * g[a];
    }
    if (!(len2 > 0)) return;  // flat (or NaN): unshaded
    const double inv = 1 / std::sqrt(len2);
    const double ndotv =
        std::abs((g[0] * r.dir_world[0] + g[1] * r.dir_world[1] + g[2] * r.dir_world[2]) * inv);
    constexpr double kAmbient = 0.25, kDiffuse = 0.75, kSpecular = 0.3, kShininess = 32;
    const double spec = kSpecular * std::pow(ndotv, kShininess);
    for (double& ch : rgb) ch = ch * (kAmbient + kDiffuse * ndotv) + spec;
}

// Samples k = ka .. kb whose cell lies in `box`, front to back, into acc.
template <class T>
[[gnu::noinline]] void march(const MarchContext<T>& c, const RaySetup& r, const CellBox& box, std::int64_t ka,
                             std::int64_t kb, Accum& acc) {
    for (std::int64_t k = ka; k <= kb; ++k) {
        const double t = r.t(k);
        const Vec3 p{std::fma(t, r.d[0], r.o[0]), std::fma(t, r.d[1], r.o[1]), std::fma(t, r.d[2], r.o[2])};
        const Cell cell = c.field.cell(p);
        if (!box.contains(cell)) continue;
        ++acc.samples;
        const double v = c.field.value(p, cell);
        double alpha = c.alpha(v);
        if (!(alpha > 0)) continue;
        // Opacity correction: alpha is given per voxel of the smallest spacing.
        if (c.opacity_exponent != 1) alpha = 1 - std::pow(1 - alpha, c.opacity_exponent);
        std::array<double, 3> rgb = c.tf->color(v);
        if (c.shading) shade(c, r, p, rgb);
        const double w = (1 - acc.a) * alpha;
        acc.r += w * rgb[0];
        acc.g += w * rgb[1];
        acc.b += w * rgb[2];
        acc.a += w;
        if (acc.a >= kOpaque) {
            acc.done = true;
            return;
        }
    }
}

}  // namespace kdskip::detail
