// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the per-target ray-marching kernel (march_kernel.cpp) and the
// renderer (renderer.cpp) share: one frame's context, one ray's sample
// lattice, the TF as tables.
//
// Why every skip mode gives the same image, byte for byte: a ray's samples
// are the lattice positions p_k = float(k) * step_vec + p0 (float multiply,
// then add: the same two roundings in every mode, every SIMD target and the
// scalar code), and one kernel turns a k into a colour, lane by lane with
// the same operations whatever lane or vector a k falls in. A mode only
// chooses which k reach the kernel, in increasing order, and may leave out a
// k only if its opacity is exactly 0: its cell (the one the trilinear lookup
// reads) is unoccupied in `cell` mode. The interpolated value lies within the
// cell's corner range (the result is clamped to it; the corners of
// 8- and 16-bit and float32 volumes are exact in float), an unoccupied
// cell's range holds no visible value, and the table lookup is gated by the
// exact visible-set test, so such a sample gets opacity 0. (int32 and
// float64 corners are rounded to float, so for those volumes every mode also
// gates by the cell's occupancy bit.)
#include <algorithm>
#include <cstdint>
#include <vector>

#include "kdskip/io.hpp"
#include "kdskip/render.hpp"
#include "occupancy/cell_bits.hpp"
#include "render/view.hpp"

namespace kdskip::detail {

class Macrocells;
class BlockDistance;
struct RayBounds;

// Accumulated opacity at which a ray stops.
inline constexpr float kOpaque = 0.99f;
// Entries of the classification table over the visible part of the data range.
inline constexpr int kTableSize = 4096;
// The most channels a multi-channel volume may have (io.hpp's kMaxChannels).
inline constexpr int kMaxChannels = kdskip::kMaxChannels;

// One interval of the TF's visible set with float bounds that give the same
// answer as the double ones for every float value (rounded outwards, open
// where rounding moved them).
struct VisibleRange {
    float lo, hi;
    bool lo_closed, hi_closed;
};

// The TF as the kernel reads it: per table entry r, g, b and the opacity
// corrected for the step, 1 - (1 - alpha)^step. Trilinear sampling: at the
// entry's centre value, entry = clamp(int((v - base) * scale), 0,
// kTableSize - 1). Nearest sampling (labels): one entry per integer value
// of the volume, entry = v - first_id, exact (an entry of opacity 0 for an
// invisible id).
struct Classification {
    std::vector<VisibleRange> visible;
    std::vector<float> rgba;  // entries * 4
    float base = 0, scale = 0;
    std::int64_t first_id = 0;  // nearest sampling: the value of entry 0
    // Trilinear: per entry the extinction -ln(1 - alpha) of the corrected
    // opacity (finite: alpha is capped just below 1), by which a
    // multi-channel volume's sample weighs the channels' colours.
    std::vector<float> extinction;
    std::int64_t entries = kTableSize;
    double step = -1;  // the step the opacities are corrected for
};
Classification make_classification(const TransferFunction& tf, double data_lo, double data_hi, double step,
                                   int threads);
// Nearest sampling: an entry per integer in [data_lo, data_hi] (see
// check_label_volume), alpha and colour at exactly that value.
Classification make_label_classification(const TransferFunction& tf, double data_lo, double data_hi, double step,
                                         int threads);
// Throws kdskip::Error unless a volume of this type and value range can be
// sampled nearest: an integer type, ids spanning at most kMaxLabelSpan values.
void check_label_volume(ScalarType type, double data_lo, double data_hi);

// One ray: doubles for the traversal (voxel coordinates, t in world units),
// floats for the sample positions.
struct Lattice {
    double o[3], d[3], inv_d[3];  // origin, direction (world / spacing), 1 / d
    double dir_world[3];          // unit direction in world coordinates (shading)
    double t0 = 0, t1 = -1, dt = 1;  // entry, exit, sample spacing
    std::int64_t k_first = 0;        // samples k = k_first .. k_last (k_first > 0: a brick's)
    std::int64_t k_last = -1;
    double eps = 0;  // voxels; far above the float rounding of sample positions
    float p0[3], sv[3];  // position of sample 0, step between samples
    bool hit() const { return k_last >= 0; }
};

struct FrameContext {
    ScalarType type;
    Sampling sampling;
    const void* voxels;
    std::int64_t dims[3];
    const Classification* tf_table;
    const TransferFunction* tf;  // exact occupancy for the samples_occupied count
    // Multi-channel volumes (channels > 1; voxels, tf_table and tf are then
    // channel 0's): every channel's voxels (same dims and type), table and TF.
    int channels;
    const void* channel_voxels[kMaxChannels];
    const Classification* channel_tables[kMaxChannels];
    const TransferFunction* channel_tfs[kMaxChannels];
    Skip skip;
    const Tree* tree;
    const Macrocells* grid;
    CellBitsView bits;             // valid when blocks != nullptr
    const BlockDistance* blocks;   // hybrid, and int32 / float64 volumes
    const RayBounds* bounds;       // hybrid: per-pixel t bounds of the occupied blocks (footprint.hpp), or null
    bool gate_by_bits;             // int32 / float64: occupancy gates every sample
    bool shading;
    double spacing[3];
    double step;
    const View* view;
    int width;  // image width (rows of rgba)
    bool transparent;
    bool count_occupied;
    std::uint8_t* rgba;
    // Brick rendering (kdskip::Brick; whole-volume defaults otherwise): the
    // whole volume's dims (the lattice's box), the global voxel index of the
    // brick's voxel 0 (positions are computed globally, then made local by
    // subtracting it: exact in float), and the owned cells [own_lo, own_hi)
    // in local coordinates. partial: premultiplied floats instead of rgba;
    // alpha_in: per pixel, the opacity in front (negative: not rendered).
    std::int64_t global_dims[3];
    std::int64_t origin[3];
    float origin_f[3];
    std::int32_t own_lo[3], own_hi[3];
    const Brick* brick;
    float* partial;
    const float* alpha_in;
};

struct TileCounts {
    std::int64_t rays = 0, samples = 0, steps = 0, occupied = 0;
};

// The lattice of a world-space ray, clipped to the volume box [0, n-1]^3.
Lattice setup_lattice(const Ray& world, const FrameContext& c);

// Renders pixels [x0, x1) x [y0, y1) into c.rgba (best SIMD target, or the
// baseline under KDSKIP_SIMD=baseline).
void render_tile(const FrameContext& c, int x0, int y0, int x1, int y1, TileCounts& counts);

// A ray's premultiplied colour as the image's 8-bit RGBA, rounded to the
// nearest byte: un-premultiplied over a transparent background, else over
// black (opaque). The one conversion of render() and to_image(), so that a
// brick's composited image gets the bytes a whole render would.
inline std::uint8_t to_byte(float x) { return std::uint8_t(std::clamp(double(x), 0.0, 1.0) * 255.0 + 0.5); }
inline void store_pixel(std::uint8_t* out, float r, float g, float b, float a, bool transparent) {
    if (transparent) {
        const float inv = a > 0 ? 1 / a : 0;
        out[0] = to_byte(r * inv);
        out[1] = to_byte(g * inv);
        out[2] = to_byte(b * inv);
        out[3] = to_byte(a);
    } else {
        out[0] = to_byte(r);
        out[1] = to_byte(g);
        out[2] = to_byte(b);
        out[3] = 255;
    }
}

}  // namespace kdskip::detail
