// SPDX-License-Identifier: Apache-2.0
// The ray caster's inner loop, compiled for every SIMD target (Highway
// foreach_target) and dispatched at run time: SIMD over the consecutive
// samples of a ray, then front-to-back compositing of the visible lanes in
// order. See march.hpp for why every mode and target gives the same image.
//
//  - none:   every k of the ray;
//  - kdtree: for each leaf (include/kdskip/traversal.hpp), front to back,
//            the k whose cell lies in the leaf, from a conservative k range
//            of the padded ray/leaf interval;
//  - grid:   a 3-D DDA over the macrocells; each run of visible ones yields
//            its k range rounded outwards, each k once (macrocells.hpp);
//  - hybrid: the ray clipped to its pixel's screen-space bounds (the
//            occupied blocks projected onto the image, footprint.hpp; without
//            them, to the box of the occupied 4^3 blocks), and
//            there only the k whose cell's occupancy bit is set; where a
//            vector would start in an empty block the ray leaps over the
//            empty cube around it (empty_space.hpp: 4^3 blocks, or coarse
//            16^3 ones farther from anything occupied): from k to the last k2
//            whose cell still lies in the cube, checked on the computed
//            positions, so by monotonicity every k between is in it.
//
// Monotonicity: along a ray each coordinate of float(k) * sv + p0 is
// monotone in k (exact products and sums are, rounding is monotone), and so
// is the clamped cell index.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "render/march_kernel.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "kdskip/traversal.hpp"
#include "render/empty_space.hpp"
#include "render/footprint.hpp"
#include "render/macrocells.hpp"
#include "render/march.hpp"
#include "util/simd.hpp"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {
namespace {

namespace hn = hwy::HWY_NAMESPACE;
using detail::FrameContext;
using detail::Lattice;
using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using DU = hn::RebindToUnsigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;
using MI = hn::Mask<DI>;
constexpr std::size_t kMaxLanes = HWY_MAX_BYTES / sizeof(float);

struct Accum {
    // Premultiplied colour and the transmittance (1 - opacity) in front: the
    // transmittance, not the opacity, is carried from sample to sample, so
    // that a sample's step of the chain is one multiply (t *= 1 - alpha)
    // rather than a subtract, a multiply and an add.
    // (t apart from r, g and b: kept next to them, the compiler packs all
    // four into one vector register and lengthens the chain with shuffles.)
    float t = 1;
    bool done = false;  // opaque: early ray termination
    std::int64_t samples = 0, steps = 0;
    std::int64_t k_end = -1;  // the last k the ray needs (its end, or where it turned opaque)
    float r = 0, g = 0, b = 0;
    float opacity() const { return 1 - t; }
    // The ray turned opaque at lane `lane` of the vector of samples k ..
    // k + n - 1 (`taken`: the lanes taken, as bits): the lanes after it were
    // not needed.
    void stop(int lane, std::uint64_t taken, std::size_t n, std::int64_t k) {
        const std::size_t i = std::size_t(lane);
        done = true;
        samples -= std::int64_t(hwy::PopCount(i + 1 < 64 ? taken >> (i + 1) : 0));
        steps -= std::int64_t(n - 1 - i);
        k_end = k + std::int64_t(i);
    }
    void store(float r_, float g_, float b_, float t_) {
        r = r_;
        g = g_;
        b = b_;
        t = t_;
    }
};

// The samples [ka, kb] of a ray whose cell lies in [lo, hi); `occupancy`:
// and whose cell's bit is set; `leaps`: leap over empty cubes.
struct Segment {
    std::int64_t ka, kb;
    std::int32_t lo[3], hi[3];
    bool occupancy, leaps;
};

// The cell of sample k, computed as the vector code does (multiply, add,
// floor, clamp).
void lattice_cell(const FrameContext& c, const Lattice& r, std::int64_t k, std::int32_t cell[3]) {
    const float kf = float(k);
    for (int a = 0; a < 3; ++a) {
        const float m = kf * r.sv[a];
        const float p = (m + r.p0[a]) - c.origin_f[a];  // brick: local, exactly (march.hpp)
        const std::int32_t i = std::int32_t(std::floor(p));
        cell[a] = std::clamp<std::int32_t>(i, 0, std::int32_t(c.dims[a] - 2));
    }
}

// Exact cell-mode occupancy from the 8 corners (NaN corners ignored), for
// the samples_occupied count of modes without bits.
template <class T>
bool cell_occupied_corners(const FrameContext& c, const void* voxels, const TransferFunction& tf,
                           const std::int32_t cell[3]) {
    const T* v = static_cast<const T*>(voxels);
    const std::int64_t sy = c.dims[0], sz = c.dims[0] * c.dims[1];
    const T* q = v + cell[0] + cell[1] * sy + cell[2] * sz;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::int64_t o : {std::int64_t(0), std::int64_t(1), sy, sy + 1, sz, sz + 1, sz + sy, sz + sy + 1}) {
        const double x = double(q[o]);
        if (c.sampling == Sampling::Nearest) {  // Mode::Label: a visible corner
            if (tf.visible_at(x)) return true;
            continue;
        }
        if (std::isnan(x)) continue;
        lo = std::min(lo, x);
        hi = std::max(hi, x);
    }
    return c.sampling == Sampling::Trilinear && tf.visible_in(lo, hi);
}

// ... of every channel: occupied if any channel's cell is.
template <class T>
bool cell_occupied_corners(const FrameContext& c, const std::int32_t cell[3]) {
    if (c.channels <= 1) return cell_occupied_corners<T>(c, c.voxels, *c.tf, cell);
    for (int ch = 0; ch < c.channels; ++ch)
        if (cell_occupied_corners<T>(c, c.channel_voxels[ch], *c.channel_tfs[ch], cell)) return true;
    return false;
}

// Leaps along one ray over empty cubes of blocks (hybrid). The cube around
// a sample's block: from the 4^3 blocks' distance map, or where that is at
// its cap and the coarse map's cube reaches further, from the coarse blocks'.
// The ray's exit from the cube is estimated in float, per sample index; the
// estimate may be off by any amount, since only the check of the computed
// cell of the sample leapt to proves the leap (by monotonicity every sample
// between then lies in the cube).
class Leaper {
public:
    Leaper(const FrameContext& c, const Lattice& r) : c_(c), r_(r) {
        for (int a = 0; a < 3; ++a) {
            dir_[a] = r.sv[a] > 0 ? 1 : r.sv[a] < 0 ? -1 : 0;
            inv_sv_[a] = dir_[a] != 0 ? 1 / r.sv[a] : 0;
        }
    }

    // From sample k in [k, kb], whose computed cell is `cell`: the last k2 in
    // (k, kb] whose cell lies in the empty cube around k's block, with
    // `cell` set to k2's cell; k when k's block is occupied or no later
    // sample is proven to be in the cube.
    std::int64_t from(std::int64_t k, std::int64_t kb, std::int32_t cell[3], std::int64_t& steps) const {
        using detail::BlockDistance;
        const BlockDistance& blocks = *c_.blocks;
        const std::uint8_t dist = blocks.distance(cell[0] >> 2, cell[1] >> 2, cell[2] >> 2);
        if (dist == 0) return k;
        static_assert(BlockDistance::kBlock == 4 && BlockDistance::kCoarseCells == 16);
        std::int32_t radius = dist - 1, size = BlockDistance::kBlock, shift = 2;
        if (dist == BlockDistance::kMaxDistance) {
            const std::int32_t coarse = blocks.coarse_distance(cell[0] >> 4, cell[1] >> 4, cell[2] >> 4);
            if ((coarse - 1) * BlockDistance::kCoarseCells > radius * BlockDistance::kBlock) {
                radius = coarse - 1;
                size = BlockDistance::kCoarseCells;
                shift = 4;
            }
        }
        std::int32_t lo[3], hi[3];
        float k_exit = std::numeric_limits<float>::infinity();
        for (int a = 0; a < 3; ++a) {
            const std::int32_t b = cell[a] >> shift;
            lo[a] = (b - radius) * size;
            hi[a] = (b + radius + 1) * size;
            if (dir_[a] == 0) continue;
            const float t = (float(dir_[a] > 0 ? hi[a] : lo[a]) - (r_.p0[a] - c_.origin_f[a])) * inv_sv_[a];
            if (t < k_exit) k_exit = t;  // (a NaN is ignored)
        }
        if (!(k_exit > float(k) + 1)) return k;
        std::int64_t k2 = k_exit < float(kb) ? std::int64_t(k_exit) : kb;
        for (int attempt = 0; attempt < 2 && k2 > k; ++attempt, --k2) {
            std::int32_t e[3];
            lattice_cell(c_, r_, k2, e);
            ++steps;
            if (e[0] >= lo[0] && e[0] < hi[0] && e[1] >= lo[1] && e[1] < hi[1] && e[2] >= lo[2] && e[2] < hi[2]) {
                std::memcpy(cell, e, sizeof e);
                return k2;
            }
        }
        return k;
    }

private:
    const FrameContext& c_;
    const Lattice& r_;
    int dir_[3];
    float inv_sv_[3];
};

// How the kernel gathers 32-bit words: lane by lane on targets of up to 8
// lanes (AVX2 and narrower; scalar loads the compiler turns into
// vmovd/vpinsrd), the hardware gather with 16 lanes (AVX-512). On 256-bit
// targets the loads are never slower than vpgatherdd, and much faster where
// the gather is microcoded (AMD before Zen 3); the CPUs with AVX-512 gather
// fast. The timings are in docs/design/render-speed.md.
constexpr bool kLaneLoads = HWY_MAX_BYTES <= 32;

// 32-bit words at byte offsets o from base (unaligned), as kLaneLoads says.
HWY_INLINE VI gather_words(const void* base, VI o) {
    const DI di;
    if constexpr (kLaneLoads) {
        alignas(HWY_MAX_BYTES) std::int32_t offset[kMaxLanes], word[kMaxLanes];
        hn::Store(o, di, offset);
        const auto* bytes = static_cast<const unsigned char*>(base);
        for (std::size_t i = 0; i < hn::Lanes(di); ++i) std::memcpy(&word[i], bytes + offset[i], sizeof word[i]);
        return hn::Load(di, word);
    } else {
        return hn::GatherOffset(di, static_cast<const std::int32_t*>(base), o);
    }
}

// The four rows of the cells at element offsets o (rows y, y+1 of planes z,
// z+1: element offsets 0, sy, sz, sy + sz) of an 8- or 16-bit volume, one
// 32-bit word per row holding the pair (x, x+1). 8-bit volumes: the first
// row's word read forwards (bytes o .. o+3, inside since a cell's last
// corner is at o + sy + sz + 1), the others' backwards (bytes o-2 .. o+1,
// inside since o >= sy >= 2). With kLaneLoads all four words of a lane
// come from one stored offset.
template <class T>
HWY_INLINE void gather_rows(const T* data, VI o, std::int32_t sy, std::int32_t sz, VI w[4]) {
    static_assert(sizeof(T) <= 2);
    const DI di;
    constexpr std::int32_t size = sizeof(T), back = sizeof(T) == 1 ? 2 : 0;
    const std::int32_t row[4] = {0, sy * size - back, sz * size - back, (sy + sz) * size - back};
    const VI bytes = sizeof(T) == 1 ? o : hn::ShiftLeft<1>(o);
    if constexpr (kLaneLoads) {
        alignas(HWY_MAX_BYTES) std::int32_t offset[kMaxLanes], word[4][kMaxLanes];
        hn::Store(bytes, di, offset);
        const auto* base = static_cast<const unsigned char*>(static_cast<const void*>(data));
        for (std::size_t i = 0; i < hn::Lanes(di); ++i)
            for (int j = 0; j < 4; ++j) std::memcpy(&word[j][i], base + offset[i] + row[j], sizeof(std::int32_t));
        for (int j = 0; j < 4; ++j) w[j] = hn::Load(di, word[j]);
    } else {
        for (int j = 0; j < 4; ++j) w[j] = gather_words(data, hn::Add(bytes, hn::Set(di, row[j])));
    }
}

// The pair (x, x+1) of one row's word (gather_rows) as floats.
template <class T>
HWY_INLINE void decode_pair(VI w, bool first_row, VF& v0, VF& v1) {
    const DF df;
    const DI di;
    const DU du;
    if constexpr (sizeof(T) == 1) {
        VI a, b;
        if constexpr (std::is_signed_v<T>) {
            a = first_row ? hn::ShiftRight<24>(hn::ShiftLeft<24>(w)) : hn::ShiftRight<24>(hn::ShiftLeft<8>(w));
            b = first_row ? hn::ShiftRight<24>(hn::ShiftLeft<16>(w)) : hn::ShiftRight<24>(w);
        } else {
            const auto u = hn::BitCast(du, w);
            const auto mask = hn::Set(du, 0xFFu);
            a = hn::BitCast(di, first_row ? hn::And(u, mask) : hn::And(hn::ShiftRight<16>(u), mask));
            b = hn::BitCast(di, first_row ? hn::And(hn::ShiftRight<8>(u), mask) : hn::ShiftRight<24>(u));
        }
        v0 = hn::ConvertTo(df, a);
        v1 = hn::ConvertTo(df, b);
    } else {
        static_assert(sizeof(T) == 2);
        if constexpr (std::is_signed_v<T>) {
            v0 = hn::ConvertTo(df, hn::ShiftRight<16>(hn::ShiftLeft<16>(w)));
            v1 = hn::ConvertTo(df, hn::ShiftRight<16>(w));
        } else {
            const auto u = hn::BitCast(du, w);
            v0 = hn::ConvertTo(df, hn::BitCast(di, hn::And(u, hn::Set(du, 0xFFFFu))));
            v1 = hn::ConvertTo(df, hn::BitCast(di, hn::ShiftRight<16>(u)));
        }
    }
}

// Corner pairs (x, x+1) at element offsets o of one row of the cell of a
// 32- or 64-bit volume, as floats.
template <class T>
HWY_INLINE void load_pair(const T* data, VI o, VF& v0, VF& v1) {
    const DF df;
    const DI di;
    if constexpr (std::is_same_v<T, float>) {
        v0 = hn::BitCast(df, gather_words(data, hn::ShiftLeft<2>(o)));
        v1 = hn::BitCast(df, gather_words(data, hn::ShiftLeft<2>(hn::Add(o, hn::Set(di, 1)))));
    } else if constexpr (std::is_same_v<T, std::int32_t>) {
        v0 = hn::ConvertTo(df, gather_words(data, hn::ShiftLeft<2>(o)));
        v1 = hn::ConvertTo(df, gather_words(data, hn::ShiftLeft<2>(hn::Add(o, hn::Set(di, 1)))));
    } else {  // double: rounded to float lane by lane
        static_assert(std::is_same_v<T, double>);
        alignas(HWY_MAX_BYTES) std::int32_t idx[kMaxLanes];
        alignas(HWY_MAX_BYTES) float a[kMaxLanes], b[kMaxLanes];
        hn::Store(o, di, idx);
        for (std::size_t i = 0; i < hn::Lanes(df); ++i) {
            a[i] = float(data[idx[i]]);
            b[i] = float(data[idx[i] + 1]);
        }
        v0 = hn::Load(df, a);
        v1 = hn::Load(df, b);
    }
}

// A float holding an integer in [0, 2^23) as that integer: its bits after
// adding 2^23, whose mantissa it then is (exact). Cheaper than ConvertTo,
// which must also handle values out of int32's range; the cells' floats are
// clamped to the grid, which has at most kMaxRenderExtent voxels per axis.
HWY_INLINE VI small_int(VF integral) {
    static_assert(kMaxRenderExtent <= (std::int64_t{1} << 23));
    const DF df;
    const DI di;
    const VF two23 = hn::Set(df, 8388608.0f);
    return hn::Sub(hn::BitCast(di, hn::Add(integral, two23)), hn::BitCast(di, two23));
}

// a + f (b - a).
HWY_INLINE VF lerp(VF a, VF b, VF f) { return hn::Add(a, hn::Mul(f, hn::Sub(b, a))); }

// Trilinear value at fractions (fx, fy, fz) of the cells at offsets o; nan:
// lanes with a NaN corner (float volumes), which are never visible.
template <class T>
HWY_INLINE VF interpolate(const T* data, VI o, std::int32_t sy, std::int32_t sz, VF fx, VF fy, VF fz,
                          hn::Mask<DF>& not_nan) {
    const DI di;
    VF c00, c01, c10, c11, c20, c21, c30, c31;
    if constexpr (sizeof(T) <= 2) {
        VI w[4];
        gather_rows(data, o, sy, sz, w);
        decode_pair<T>(w[0], true, c00, c01);
        decode_pair<T>(w[1], false, c10, c11);
        decode_pair<T>(w[2], false, c20, c21);
        decode_pair<T>(w[3], false, c30, c31);
    } else {
        load_pair(data, o, c00, c01);
        load_pair(data, hn::Add(o, hn::Set(di, sy)), c10, c11);
        load_pair(data, hn::Add(o, hn::Set(di, sz)), c20, c21);
        load_pair(data, hn::Add(o, hn::Set(di, sy + sz)), c30, c31);
    }
    if constexpr (std::is_floating_point_v<T>) {
        not_nan = hn::And(hn::And(hn::And(c00 == c00, c01 == c01), hn::And(c10 == c10, c11 == c11)),
                          hn::And(hn::And(c20 == c20, c21 == c21), hn::And(c30 == c30, c31 == c31)));
    }
    const VF x00 = lerp(c00, c01, fx), x10 = lerp(c10, c11, fx);
    const VF x01 = lerp(c20, c21, fx), x11 = lerp(c30, c31, fx);
    const VF v = lerp(lerp(x00, x10, fy), lerp(x01, x11, fy), fz);
    // Clamped to the corners' range, which rounding could leave by an ulp
    // (the skipping proof needs the value inside it).
    const VF lo = hn::Min(hn::Min(hn::Min(c00, c01), hn::Min(c10, c11)), hn::Min(hn::Min(c20, c21), hn::Min(c30, c31)));
    const VF hi = hn::Max(hn::Max(hn::Max(c00, c01), hn::Max(c10, c11)), hn::Max(hn::Max(c20, c21), hn::Max(c30, c31)));
    return hn::Min(hn::Max(v, lo), hi);
}

HWY_INLINE hn::Mask<DF> visible(const detail::Classification& t, VF v) {
    const DF df;
    auto m = v < v;  // all false
    for (const auto& iv : t.visible) {
        const VF lo = hn::Set(df, iv.lo), hi = hn::Set(df, iv.hi);
        const auto above = iv.lo_closed ? (v >= lo) : (v > lo);
        const auto below = iv.hi_closed ? (v <= hi) : (v < hi);
        m = hn::Or(m, hn::And(above, below));
    }
    return m;
}

// The occupancy bit of each lane's cell (every line holds its block's
// bits, an empty block's too: cell_bits.hpp).
HWY_INLINE MI occupied_lanes(const FrameContext& c, VI cx, VI cy, VI cz) {
    const DI di;
    const DU du;
    const VI line = hn::Add(hn::ShiftRight<5>(cx),
                            hn::Mul(hn::Add(hn::ShiftRight<2>(cy), hn::Mul(hn::ShiftRight<2>(cz), hn::Set(di, std::int32_t(c.bits.blocks[1])))),
                                    hn::Set(di, std::int32_t(c.bits.blocks[0]))));
    const VI row = hn::Add(hn::ShiftLeft<2>(hn::And(cz, hn::Set(di, 3))), hn::And(cy, hn::Set(di, 3)));
    const VI word = gather_words(c.bits.rows, hn::ShiftLeft<2>(hn::Add(hn::ShiftLeft<4>(line), row)));
    const auto bit = hn::And(hn::BitCast(du, word) >> hn::BitCast(du, hn::And(cx, hn::Set(di, 31))), hn::Set(du, 1u));
    return hn::RebindMask(di, bit == hn::Set(du, 1u));
}

// Double-precision trilinear value of `voxels` (the volume's, or a
// channel's) for the shading gradients.
template <class T>
double value_clamped(const FrameContext& c, const void* voxels, double p[3]) {
    const T* v = static_cast<const T*>(voxels);
    std::int64_t cell[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        const double x = std::clamp(p[a], 0.0, double(c.dims[a] - 1));
        cell[a] = std::clamp<std::int64_t>(std::int64_t(std::floor(x)), 0, c.dims[a] - 2);
        f[a] = x - double(cell[a]);
    }
    const std::int64_t sy = c.dims[0], sz = c.dims[0] * c.dims[1];
    const T* q = v + cell[0] + cell[1] * sy + cell[2] * sz;
    auto lerp1 = [](double a, double b, double t) { return a + t * (b - a); };
    const double x00 = lerp1(double(q[0]), double(q[1]), f[0]), x10 = lerp1(double(q[sy]), double(q[sy + 1]), f[0]);
    const double x01 = lerp1(double(q[sz]), double(q[sz + 1]), f[0]);
    const double x11 = lerp1(double(q[sz + sy]), double(q[sz + sy + 1]), f[0]);
    return lerp1(lerp1(x00, x10, f[1]), lerp1(x01, x11, f[1]), f[2]);
}

// Nearest sampling: the (step-corrected) opacity of the voxel nearest to p
// (clamped to the volume), the field whose gradient shades label volumes
// (their ids have no meaningful gradient).
template <class T>
double label_opacity(const FrameContext& c, const double p[3]) {
    std::int64_t index = 0, stride = 1;
    for (int a = 0; a < 3; ++a) {
        const double x = std::clamp(std::floor(p[a] + 0.5), 0.0, double(c.dims[a] - 1));
        index += std::int64_t(x) * stride;
        stride *= c.dims[a];
    }
    const detail::Classification& t = *c.tf_table;
    const std::int64_t entry = std::int64_t(static_cast<const T*>(c.voxels)[index]) - t.first_id;
    return double(t.rgba[std::size_t(entry) * 4 + 3]);
}

// Blinn-Phong with a headlight: the half vector is the view vector.
template <class T>
void shade(const FrameContext& c, const Lattice& r, const float pos[3], float rgb[3], const void* voxels) {
    double g[3], len2 = 0;
    const bool nearest = c.sampling == Sampling::Nearest;
    for (int a = 0; a < 3; ++a) {
        double p1[3] = {pos[0], pos[1], pos[2]}, p0[3] = {pos[0], pos[1], pos[2]};
        p1[a] += 1;
        p0[a] -= 1;
        // (Of the opacity for labels, whose opacity falls off outwards.)
        g[a] = nearest ? (label_opacity<T>(c, p0) - label_opacity<T>(c, p1)) / (2 * c.spacing[a])
                       : (value_clamped<T>(c, voxels, p1) - value_clamped<T>(c, voxels, p0)) / (2 * c.spacing[a]);
        len2 += g[a] * g[a];
    }
    if (!(len2 > 0)) return;  // flat (or NaN): unshaded
    const double inv = 1 / std::sqrt(len2);
    const double ndotv = std::abs((g[0] * r.dir_world[0] + g[1] * r.dir_world[1] + g[2] * r.dir_world[2]) * inv);
    constexpr double kAmbient = 0.25, kDiffuse = 0.75, kSpecular = 0.3, kShininess = 32;
    const double spec = kSpecular * std::pow(ndotv, kShininess);
    for (int ch = 0; ch < 3; ++ch) rgb[ch] = float(double(rgb[ch]) * (kAmbient + kDiffuse * ndotv) + spec);
}

// One sample into the accumulators (in registers): its colour weighted by
// w, the transmittance times `transmit`; whether the ray turned opaque.
HWY_INLINE bool add_sample(float& cr, float& cg, float& cb, float& t, float w, const float rgb[3], float transmit) {
    cr += w * rgb[0];
    cg += w * rgb[1];
    cb += w * rgb[2];
    t *= transmit;
    return 1 - t >= detail::kOpaque;
}

// Composites the visible lanes (bits over the lanes) of one vector into
// acc, front to back, with the accumulators in registers; returns the lane
// where the ray turned opaque, or -1. Each lane's colour and opacity are
// read from its table entry here (one 16-byte entry per lane), not
// gathered: only visible lanes need them.
template <class T, bool kShading>
HWY_INLINE int composite(const FrameContext& c, const Lattice& r, std::uint64_t visible_bits, const float* table,
                         const std::int32_t* entry, const float* const pos[3], Accum& acc) {
    float cr = acc.r, cg = acc.g, cb = acc.b, t = acc.t;
    int opaque = -1;
    for (; visible_bits; visible_bits &= visible_bits - 1) {
        const std::size_t i = std::size_t(hwy::Num0BitsBelowLS1Bit_Nonzero64(visible_bits));
        const float* e = table + entry[i];
        const float alpha = e[3];
        // (An entry of opacity 0 adds exactly nothing: w = 0, t *= 1. Only
        // shading, which costs, needs to leave it out.)
        if (kShading && !(alpha > 0)) continue;
        float rgb[3] = {e[0], e[1], e[2]};
        if constexpr (kShading) {
            const float p[3] = {pos[0][i], pos[1][i], pos[2][i]};
            shade<T>(c, r, p, rgb, c.voxels);
        }
        if (add_sample(cr, cg, cb, t, t * alpha, rgb, 1 - alpha)) {
            opaque = int(i);
            break;
        }
    }
    acc.store(cr, cg, cb, t);
    return opaque;
}

// Multi-channel volumes: composites the lanes where some channel is
// visible (bits per channel over the lanes), front to back. Per sample the
// channels' extinctions add (transmittance: the product of the channels'
// 1 - alpha) and the colour is their colours weighted by extinction
// (docs/rendering.md, "Multi-channel volumes"); each channel shaded with its
// own gradient. Returns the lane where the ray turned opaque, or -1.
template <class T, bool kShading>
HWY_INLINE int composite_channels(const FrameContext& c, const Lattice& r, const std::uint64_t* channel_bits,
                                  std::uint64_t visible_bits, const std::int32_t (*entry)[kMaxLanes],
                                  const float* const pos[3], Accum& acc) {
    float cr = acc.r, cg = acc.g, cb = acc.b, t = acc.t;
    int opaque = -1;
    for (; visible_bits; visible_bits &= visible_bits - 1) {
        const std::size_t i = std::size_t(hwy::Num0BitsBelowLS1Bit_Nonzero64(visible_bits));
        float transmit = 1, extinction = 0, er = 0, eg = 0, eb = 0;
        for (int ch = 0; ch < c.channels; ++ch) {
            if (!((channel_bits[ch] >> i) & 1)) continue;
            const detail::Classification& tab = *c.channel_tables[ch];
            const float* e = tab.rgba.data() + entry[ch][i];
            const float alpha = e[3];
            if (!(alpha > 0)) continue;
            float rgb[3] = {e[0], e[1], e[2]};
            if constexpr (kShading) {
                const float p[3] = {pos[0][i], pos[1][i], pos[2][i]};
                shade<T>(c, r, p, rgb, c.channel_voxels[ch]);
            }
            const float sigma = tab.extinction[std::size_t(entry[ch][i] >> 2)];
            extinction += sigma;
            er += sigma * rgb[0];
            eg += sigma * rgb[1];
            eb += sigma * rgb[2];
            transmit *= 1 - alpha;
        }
        if (!(extinction > 0)) continue;
        const float mixed[3] = {er, eg, eb};
        if (add_sample(cr, cg, cb, t, t * (1 - transmit) / extinction, mixed, transmit)) {
            opaque = int(i);
            break;
        }
    }
    acc.store(cr, cg, cb, t);
    return opaque;
}

// The samples of segment s, from max(s.ka, k_next), into acc; k_next moves
// past what a leap proved empty.
//
// kBoxed: the segment's cells are not the whole grid or the frame is a
// brick's (positions made local, lanes outside the box left out); without
// it both steps are identities (the clamped cells lie in the grid, and the
// origin is 0) and are skipped.
//
// kNearest: nearest sampling (label volumes): each lane reads the voxel
// nearest to its position, a corner of its clamped cell, and looks its id
// up exactly; no visible-set test, as an invisible id's entry adds nothing.
//
// kChannels: a multi-channel volume (c.channels > 1): every channel
// interpolated at the lane's position, tested and looked up in its own table.
template <class T, bool kBoxed, bool kNearest, bool kChannels>
void march_in(const FrameContext& c, const Lattice& r, const Segment& s, std::int64_t& k_next, Accum& acc) {
    const DF df;
    const DI di;
    const std::size_t lanes = hn::Lanes(df);
    const T* data = static_cast<const T*>(c.voxels);
    const std::int32_t sy = std::int32_t(c.dims[0]), sz = std::int32_t(c.dims[0] * c.dims[1]);
    const detail::Classification& tab = *c.tf_table;
    const VF sv0 = hn::Set(df, r.sv[0]), sv1 = hn::Set(df, r.sv[1]), sv2 = hn::Set(df, r.sv[2]);
    const VF p00 = hn::Set(df, r.p0[0]), p01 = hn::Set(df, r.p0[1]), p02 = hn::Set(df, r.p0[2]);
    const VF org0 = hn::Set(df, c.origin_f[0]), org1 = hn::Set(df, c.origin_f[1]), org2 = hn::Set(df, c.origin_f[2]);
    const VF zero_f = hn::Zero(df);
    const VF last0 = hn::Set(df, float(c.dims[0] - 2)), last1 = hn::Set(df, float(c.dims[1] - 2)),
             last2 = hn::Set(df, float(c.dims[2] - 2));
    const VI lo0 = hn::Set(di, s.lo[0]), lo1 = hn::Set(di, s.lo[1]), lo2 = hn::Set(di, s.lo[2]);
    const VI hi0 = hn::Set(di, s.hi[0]), hi1 = hn::Set(di, s.hi[1]), hi2 = hn::Set(di, s.hi[2]);
    const VF base = hn::Set(df, tab.base), scale = hn::Set(df, tab.scale);
    const VF table_last = hn::Set(df, float(detail::kTableSize - 1));
    const VI iota = hn::Iota(di, 0);
    alignas(HWY_MAX_BYTES) std::int32_t lane_cell[3][kMaxLanes];  // after an empty vector: its cells
    alignas(HWY_MAX_BYTES) std::int32_t entries[kMaxLanes];  // the lanes' table entries (x4: float offsets)
    alignas(HWY_MAX_BYTES) float px_[kMaxLanes], py_[kMaxLanes], pz_[kMaxLanes];
    const float* const pos[3] = {px_, py_, pz_};

    // Leaps are tried where a segment starts and after a vector without an
    // occupied lane (inside occupied regions they would rarely pay), one
    // after another from the sample each one reached.
    const Leaper leaper(c, r);
    bool probe = s.leaps;
    std::int64_t k = std::max(s.ka, k_next);
    while (k <= s.kb) {
        if (probe) {
            probe = false;
            std::int32_t cell[3];
            lattice_cell(c, r, k, cell);
            ++acc.steps;
            std::int64_t at = k;
            for (std::int64_t to; (to = leaper.from(at, s.kb, cell, acc.steps)) != at;) at = to;
            if (at > k) {  // k .. at lie in empty cubes
                k = at + 1;
                k_next = std::max(k_next, k);
                continue;
            }
        }
        const std::size_t n = std::size_t(std::min<std::int64_t>(std::int64_t(lanes), s.kb - k + 1));
        const VF kf = hn::ConvertTo(df, hn::Add(iota, hn::Set(di, std::int32_t(k))));
        // (Brick: the global position, then local by subtracting the origin.)
        VF px = hn::Add(hn::Mul(kf, sv0), p00), py = hn::Add(hn::Mul(kf, sv1), p01), pz = hn::Add(hn::Mul(kf, sv2), p02);
        if constexpr (kBoxed) {
            px = hn::Sub(px, org0);
            py = hn::Sub(py, org1);
            pz = hn::Sub(pz, org2);
        }
        // The cells, clamped to the grid, as floats and as integers.
        const VF fcx = hn::Min(hn::Max(hn::Floor(px), zero_f), last0);
        const VF fcy = hn::Min(hn::Max(hn::Floor(py), zero_f), last1);
        const VF fcz = hn::Min(hn::Max(hn::Floor(pz), zero_f), last2);
        const VI cx = small_int(fcx), cy = small_int(fcy), cz = small_int(fcz);
        MI mask = hn::FirstN(di, n);
        if constexpr (kBoxed) {
            mask = hn::And(mask, hn::And(hn::AndNot(cx < lo0, cx < hi0), hn::AndNot(cy < lo1, cy < hi1)));
            mask = hn::And(mask, hn::AndNot(cz < lo2, cz < hi2));
        }
        if (s.occupancy) mask = hn::And(mask, occupied_lanes(c, cx, cy, cz));
        acc.steps += std::int64_t(n);
        const bool empty = hn::AllFalse(di, mask);
        if (empty && s.leaps) {
            // A leap pays where the vector's last sample is at least 2 blocks
            // from occupied ones (nearer, it would pass one block at most).
            hn::Store(cx, di, lane_cell[0]);
            hn::Store(cy, di, lane_cell[1]);
            hn::Store(cz, di, lane_cell[2]);
            probe = c.blocks->distance(lane_cell[0][n - 1] >> 2, lane_cell[1][n - 1] >> 2, lane_cell[2][n - 1] >> 2) >= 2;
        } else {
            probe = false;
        }
        if (empty) {
            k += std::int64_t(n);
            continue;
        }
        const VF fx = hn::Sub(px, fcx), fy = hn::Sub(py, fcy), fz = hn::Sub(pz, fcz);
        const VI offset = hn::Add(cx, hn::Add(hn::Mul(cy, hn::Set(di, sy)), hn::Mul(cz, hn::Set(di, sz))));
        auto vis = hn::RebindMask(df, mask);
        if constexpr (kChannels) {
            alignas(HWY_MAX_BYTES) std::int32_t channel_entries[detail::kMaxChannels][kMaxLanes];
            std::uint64_t channel_bits[detail::kMaxChannels] = {}, any = 0;
            for (int ch = 0; ch < c.channels; ++ch) {
                const detail::Classification& t = *c.channel_tables[ch];
                auto not_nan = fx == fx;  // all true
                const VF v = interpolate(static_cast<const T*>(c.channel_voxels[ch]), offset, sy, sz, fx, fy, fz, not_nan);
                const auto vis_ch = hn::And(hn::And(vis, not_nan), visible(t, v));
                const VF x = hn::Mul(hn::Sub(hn::IfThenElseZero(vis_ch, v), hn::Set(df, t.base)), hn::Set(df, t.scale));
                hn::Store(hn::ShiftLeft<2>(small_int(hn::Floor(hn::Min(hn::Max(x, zero_f), table_last)))), di,
                          channel_entries[ch]);
                std::uint8_t bytes[8] = {};
                hn::StoreMaskBits(df, vis_ch, bytes);
                std::memcpy(&channel_bits[ch], bytes, sizeof channel_bits[ch]);
                any |= channel_bits[ch];
            }
            std::uint8_t taken_bytes[8] = {};
            hn::StoreMaskBits(di, mask, taken_bytes);
            std::uint64_t taken = 0;
            std::memcpy(&taken, taken_bytes, sizeof taken);
            acc.samples += std::int64_t(hwy::PopCount(taken));
            if (any) {
                if (c.shading) {
                    hn::Store(px, df, px_);
                    hn::Store(py, df, py_);
                    hn::Store(pz, df, pz_);
                }
                const int opaque =
                    c.shading ? composite_channels<T, true>(c, r, channel_bits, any, channel_entries, pos, acc)
                              : composite_channels<T, false>(c, r, channel_bits, any, channel_entries, pos, acc);
                if (opaque >= 0) {
                    acc.stop(opaque, taken, n, k);
                    return;
                }
            }
            k += std::int64_t(n);
            continue;
        } else if constexpr (kNearest) {
            // (Round half up: p = i + 0.5 reads voxel i + 1.)
            const VF half = hn::Set(df, 0.5f);
            const VI nearest =
                hn::Add(hn::Add(offset, hn::IfThenElseZero(hn::RebindMask(di, fx >= half), hn::Set(di, 1))),
                        hn::Add(hn::IfThenElseZero(hn::RebindMask(di, fy >= half), hn::Set(di, sy)),
                                hn::IfThenElseZero(hn::RebindMask(di, fz >= half), hn::Set(di, sz))));
            alignas(HWY_MAX_BYTES) std::int32_t voxel[kMaxLanes];
            hn::Store(nearest, di, voxel);
            // Every lane's voxel lies in the volume (its cell is clamped),
            // and every id in the table (it spans the volume's values).
            for (std::size_t i = 0; i < lanes; ++i)
                entries[i] = std::int32_t(std::int64_t(data[voxel[i]]) - tab.first_id) << 2;
        } else {
            auto not_nan = fx == fx;  // all true
            const VF v = interpolate(data, offset, sy, sz, fx, fy, fz, not_nan);
            vis = hn::And(hn::And(vis, not_nan), visible(tab, v));
            if (hn::AllFalse(df, vis)) {
                acc.samples += std::int64_t(hn::CountTrue(di, mask));
                k += std::int64_t(n);
                continue;
            }
            const VF x = hn::Mul(hn::Sub(hn::IfThenElseZero(vis, v), base), scale);
            const VI entry = hn::ShiftLeft<2>(small_int(hn::Floor(hn::Min(hn::Max(x, zero_f), table_last))));
            hn::Store(entry, di, entries);
        }
        if (c.shading) {
            hn::Store(px, df, px_);
            hn::Store(py, df, py_);
            hn::Store(pz, df, pz_);
        }
        // The taken lanes (mask) and, among them, the visible ones, as bits:
        // the loop visits only the visible lanes, in order.
        std::uint8_t taken_bytes[8] = {}, vis_bytes[8] = {};
        hn::StoreMaskBits(di, mask, taken_bytes);
        hn::StoreMaskBits(df, vis, vis_bytes);
        std::uint64_t taken = 0, visible_bits = 0;
        std::memcpy(&taken, taken_bytes, sizeof taken);
        std::memcpy(&visible_bits, vis_bytes, sizeof visible_bits);
        acc.samples += std::int64_t(hwy::PopCount(taken));
        const int opaque = c.shading ? composite<T, true>(c, r, visible_bits, tab.rgba.data(), entries, pos, acc)
                                     : composite<T, false>(c, r, visible_bits, tab.rgba.data(), entries, pos, acc);
        if (opaque >= 0) {
            acc.stop(opaque, taken, n, k);
            return;
        }
        k += std::int64_t(n);
    }
}

template <class T>
void march(const FrameContext& c, const Lattice& r, const Segment& s, std::int64_t& k_next, Accum& acc) {
    bool boxed = c.brick != nullptr;
    for (int a = 0; a < 3; ++a) boxed = boxed || s.lo[a] > 0 || s.hi[a] < std::int32_t(c.dims[a] - 1);
    const bool nearest = std::is_integral_v<T> && c.sampling == Sampling::Nearest;
    if (c.channels > 1) {
        if (boxed)
            march_in<T, true, false, true>(c, r, s, k_next, acc);
        else
            march_in<T, false, false, true>(c, r, s, k_next, acc);
    } else if (nearest) {
        if constexpr (std::is_integral_v<T>) {
            if (boxed)
                march_in<T, true, true, false>(c, r, s, k_next, acc);
            else
                march_in<T, false, true, false>(c, r, s, k_next, acc);
        }
    } else if (boxed) {
        march_in<T, true, false, false>(c, r, s, k_next, acc);
    } else {
        march_in<T, false, false, false>(c, r, s, k_next, acc);
    }
}

// [ka, kb]: the samples whose t lies in [te, tx], rounded outwards, clipped
// to the ray.
void sample_range(const Lattice& r, double te, double tx, std::int64_t& ka, std::int64_t& kb) {
    const double lo = std::floor((std::max(te, r.t0) - r.t0) / r.dt);
    const double hi = std::ceil((std::min(tx, r.t1) - r.t0) / r.dt);
    ka = std::max<std::int64_t>(r.k_first, std::int64_t(lo));
    kb = std::min(r.k_last, std::int64_t(hi));
}

// grid mode: a 3-D DDA (Amanatides-Woo) over the macrocells, from the one
// holding the entry point; each run of visible macrocells is marched over
// its k range rounded outwards, k_next keeping a k from being taken twice
// where two runs' rounded ranges meet.
template <class T>
void walk_grid(const FrameContext& c, const Lattice& r, Segment all, Accum& acc) {
    const detail::Macrocells& g = *c.grid;
    constexpr double kSize = double(detail::Macrocells::kSize);
    const auto& n = g.dims();
    std::array<std::int64_t, 3> m, step;
    double t_next[3];
    auto boundary = [&](int a) {  // t where the ray leaves macrocell m on axis a
        if (step[std::size_t(a)] == 0) return std::numeric_limits<double>::infinity();
        return (double(m[std::size_t(a)] + (step[std::size_t(a)] > 0 ? 1 : 0)) * kSize - r.o[a]) * r.inv_d[a];
    };
    for (int a = 0; a < 3; ++a) {
        const double p = std::fma(r.t0, r.d[a], r.o[a]);
        m[std::size_t(a)] = std::clamp<std::int64_t>(std::int64_t(std::floor(p / kSize)), 0, n[std::size_t(a)] - 1);
        step[std::size_t(a)] = r.d[a] > 0 ? 1 : r.d[a] < 0 ? -1 : 0;
        t_next[a] = boundary(a);
    }
    std::int64_t k_next = 0;
    auto march_run = [&](double from, double to) {
        sample_range(r, from, to, all.ka, all.kb);
        std::int64_t guard = k_next;
        march<T>(c, r, all, guard, acc);
        k_next = std::max(guard, all.kb + 1);
    };
    double t = r.t0, run_start = 0;
    bool in_run = false;
    while (true) {
        const bool vis = g.visible(g.index(m));
        if (vis && !in_run) {
            run_start = t;
            in_run = true;
        } else if (!vis && in_run) {
            march_run(run_start, t);
            in_run = false;
            if (acc.done) return;
        }
        const int a = t_next[0] <= t_next[1] ? (t_next[0] <= t_next[2] ? 0 : 2) : (t_next[1] <= t_next[2] ? 1 : 2);
        if (t_next[a] >= r.t1) break;
        m[std::size_t(a)] += step[std::size_t(a)];
        if (m[std::size_t(a)] < 0 || m[std::size_t(a)] >= n[std::size_t(a)]) break;
        t = t_next[a];
        t_next[a] = boundary(a);
    }
    if (in_run) march_run(run_start, r.t1);
}

// t_lo, t_hi: the pixel's screen-space bounds (hybrid), or infinite.
template <class T>
void trace(const FrameContext& c, const Lattice& r, float t_lo, float t_hi, Accum& acc) {
    // The cells the frame owns (the whole grid, or a brick's).
    Segment all{r.k_first, r.k_last, {c.own_lo[0], c.own_lo[1], c.own_lo[2]}, {c.own_hi[0], c.own_hi[1], c.own_hi[2]}, c.gate_by_bits, false};
    std::int64_t k_next = 0;
    if (c.skip == Skip::None) {
        march<T>(c, r, all, k_next, acc);
    } else if (c.skip == Skip::Hybrid) {
        if (c.bounds) {
            // The pixel's screen-space bounds (footprint.hpp): no occupied
            // cell's sample lies outside [t_lo, t_hi].
            all.occupancy = all.leaps = true;
            sample_range(r, double(t_lo), double(t_hi), all.ka, all.kb);
            if (all.ka <= all.kb) march<T>(c, r, all, k_next, acc);
        } else {
            // The ray clipped to the occupied blocks' box, one cell wider all
            // round (so that a flat axis' rounding cannot matter), padded as the
            // tree's leaves are; inside, every k whose cell's bit is set.
            const auto& lo = c.blocks->occupied_lo();
            const auto& hi = c.blocks->occupied_hi();
            Box box;
            for (int a = 0; a < 3; ++a) {
                box.lo[std::size_t(a)] = std::max(lo[std::size_t(a)] - 1, 0);
                box.hi[std::size_t(a)] = std::min<std::int32_t>(hi[std::size_t(a)] + 1, std::int32_t(c.bits.grid[std::size_t(a)]));
            }
            double te = 0, tx = 0;
            if (lo[0] < hi[0] && lo[1] < hi[1] && lo[2] < hi[2]) {
                const TraversalRay ray = make_traversal_ray({r.o[0], r.o[1], r.o[2]}, {r.d[0], r.d[1], r.d[2]}, r.t0, r.t1, r.eps);
                if (ray_meets_box(ray, c.bits.grid.data(), box, te, tx)) {
                    all.occupancy = all.leaps = true;
                    sample_range(r, te, tx, all.ka, all.kb);
                    march<T>(c, r, all, k_next, acc);
                }
            }
        }
    } else if (c.skip == Skip::Grid) {
        walk_grid<T>(c, r, all, acc);
    } else if (!c.tree->empty()) {
        const TraversalRay ray = make_traversal_ray({r.o[0], r.o[1], r.o[2]}, {r.d[0], r.d[1], r.d[2]}, r.t0, r.t1, r.eps);
        LeafIterator it(c.tree->nodes.data(), std::int32_t(c.tree->nodes.size()), c.tree->grid_dims, ray);
        LeafInterval leaf;
        while (it.next(leaf)) {
            const Box& b = c.tree->nodes[std::size_t(leaf.node)].box;
            Segment s{0, 0, {b.lo[0], b.lo[1], b.lo[2]}, {b.hi[0], b.hi[1], b.hi[2]}, c.gate_by_bits, false};
            for (int a = 0; a < 3; ++a) {  // (a brick's owned cells)
                s.lo[a] = std::max(s.lo[a], c.own_lo[a]);
                s.hi[a] = std::min(s.hi[a], c.own_hi[a]);
            }
            sample_range(r, leaf.t_enter, leaf.t_exit, s.ka, s.kb);
            march<T>(c, r, s, k_next, acc);
            if (acc.done) break;
        }
    }
    if (!acc.done) acc.k_end = r.k_last;
}

template <class T>
void render_tile_typed(const FrameContext& c, int x0, int y0, int x1, int y1, detail::TileCounts& counts) {
    // hybrid: where the tile's rays all meet the volume box, or all miss it,
    // a pixel no occupied block covers needs no ray at all (the counting
    // frame sets up every ray, to count its occupied samples).
    const detail::TileHits tile = c.bounds && !c.count_occupied ? detail::tile_hits(c.bounds->volume, x0, y0, x1, y1)
                                                                 : detail::TileHits::Mixed;
    for (int py = y0; py < y1; ++py)
        for (int px = x0; px < x1; ++px) {
            const std::size_t pixel = std::size_t(py) * std::size_t(c.width) + std::size_t(px);
            if (c.alpha_in && c.alpha_in[pixel] < 0) continue;  // (a brick's pixel not rendered)
            std::uint8_t* out = c.rgba ? c.rgba + pixel * 4 : nullptr;
            if (tile != detail::TileHits::Mixed && !c.bounds->covers(pixel)) {  // (never a brick's: no bounds)
                counts.rays += tile == detail::TileHits::All;
                // The background, as below for a ray with nothing composited.
                out[0] = out[1] = out[2] = 0;
                out[3] = c.transparent ? 0 : 255;
                continue;
            }
            Accum acc;
            if (c.alpha_in) acc.t = 1 - c.alpha_in[pixel];
            {
                const Lattice r = detail::setup_lattice(c.view->ray(px, py), c);
                if (r.hit()) {
                    ++counts.rays;
                    float t_lo = -INFINITY, t_hi = INFINITY;
                    if (c.bounds) {
                        t_lo = c.bounds->t_lo[pixel];
                        t_hi = c.bounds->t_hi[pixel];
                    }
                    if (t_lo <= t_hi) trace<T>(c, r, t_lo, t_hi, acc);
                    if (!(t_lo <= t_hi) && !acc.done) acc.k_end = r.k_last;
                    counts.samples += acc.samples;
                    counts.steps += acc.steps;
                    if (c.count_occupied)
                        for (std::int64_t k = r.k_first; k <= acc.k_end; ++k) {
                            std::int32_t cell[3];
                            lattice_cell(c, r, k, cell);
                            counts.occupied += c.blocks ? c.bits.occupied(cell[0], cell[1], cell[2]) : cell_occupied_corners<T>(c, cell);
                        }
                }
            }
            if (c.partial) {  // premultiplied floats (a brick's)
                float* f = c.partial + pixel * 4;
                f[0] = acc.r;
                f[1] = acc.g;
                f[2] = acc.b;
                f[3] = acc.opacity();
                continue;
            }
            detail::store_pixel(out, acc.r, acc.g, acc.b, acc.opacity(), c.transparent);
        }
}

}  // namespace

void RenderTile(const FrameContext& c, int x0, int y0, int x1, int y1, detail::TileCounts& counts) {
    dispatch_scalar(c.type, [&](auto tag) { render_tile_typed<decltype(tag)>(c, x0, y0, x1, y1, counts); });
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace kdskip::detail {

HWY_EXPORT(RenderTile);

void render_tile(const FrameContext& c, int x0, int y0, int x1, int y1, TileCounts& counts) {
    simd::init();
    HWY_DYNAMIC_DISPATCH(RenderTile)(c, x0, y0, x1, y1, counts);
}

}  // namespace kdskip::detail
#endif
