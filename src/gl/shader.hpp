// SPDX-License-Identifier: Apache-2.0
#pragma once
// The ray caster's compute shader (GLSL 4.30), a line-for-line twin of
// src/render/march_kernel.cpp's scalar semantics and of
// include/kdskip/traversal.hpp's LeafIterator, one invocation per pixel.
// The renderer prepends "#version 430" and the volume type's defines:
//   VOLUME_SAMPLER  usampler3D, isampler3D or sampler3D
//   FLOAT_VOLUME    1 for float32 and float64 volumes (NaN corners are never visible)
//   DOUBLE_VOLUME   1 for float64 volumes (a usampler3D of RG32UI)
//   BISECT_VISIBLE  1 for TFs of more than 8 visible intervals (visible())
//   SCALED_GRADIENT 1 for shaded 8- and 16-bit volumes of extreme spacings
//   CHUNKED         1 for a frame of several dispatches, each of the samples
//                   [u_k_begin, u_k_end) of every ray (llvmpipe's loop limit)
//   DOUBLE_GRADIENT 1 for float and int32 volumes (shading in double)
//   NEAREST         1 for nearest sampling (label volumes): the nearest voxel's
//                   id looked up exactly (u_tf[id - u_first_id]), no
//                   visible-set test, shading from the opacity's gradient
//   CHANNELS        the volume's channels, 1 to 4 (march_kernel.cpp's
//                   composite_channels for more than one)
//   VOLUME_TEXEL    what texelFetch of VOLUME_SAMPLER gives (uvec4, ivec4, vec4)
//
// Rounding: `precise` keeps every multiply and add of the sample positions,
// lerps and compositing apart (no fused multiply-add), as the CPU's SIMD
// code has them. The ray setup is in double, like setup_lattice.

namespace kdskip::gl::detail {

inline constexpr const char* kRayCastShader = R"GLSL(
layout(local_size_x = 8, local_size_y = 8) in;

#if CHANNELS > 1
// One texture per channel (units 0 ..), read through texel(), which the
// current channel g_channel selects: every function that reads the volume
// (the samples' corners, the shading's gradients) then reads that channel's.
// (An if-chain over separate samplers, not a sampler array indexed by
// g_channel: GLSL 4.30 defines such an index only where it is dynamically
// uniform, which diverging rays need not keep.)
layout(binding = 0) uniform VOLUME_SAMPLER u_volume0;
layout(binding = 1) uniform VOLUME_SAMPLER u_volume1;
#if CHANNELS > 2
layout(binding = 2) uniform VOLUME_SAMPLER u_volume2;
#endif
#if CHANNELS > 3
layout(binding = 3) uniform VOLUME_SAMPLER u_volume3;
#endif
int g_channel;
VOLUME_TEXEL texel(ivec3 c) {
    // (Branches, not ?:, whose both sides llvmpipe would fetch.)
    if (g_channel == 0) return texelFetch(u_volume0, c, 0);
#if CHANNELS > 2
    if (g_channel == 2) return texelFetch(u_volume2, c, 0);
#endif
#if CHANNELS > 3
    if (g_channel == 3) return texelFetch(u_volume3, c, 0);
#endif
    return texelFetch(u_volume1, c, 0);
}
#else
layout(binding = 0) uniform VOLUME_SAMPLER u_volume;
VOLUME_TEXEL texel(ivec3 c) { return texelFetch(u_volume, c, 0); }
#endif

layout(std430, binding = 0) readonly buffer TfTable { vec4 u_tf[]; };        // kTableSize entries
layout(std430, binding = 1) readonly buffer VisibleSet { vec4 u_vis[]; };    // lo, hi, lo closed, hi closed
layout(std430, binding = 2) readonly buffer CellBits { uint u_bits[]; };     // 16 rows per 32x4x4 block
layout(std430, binding = 3) readonly buffer BlockDist { uint u_dist[]; };    // bytes, per 4^3 block
layout(std430, binding = 4) readonly buffer CoarseDist { uint u_coarse[]; }; // bytes, per 16^3 block
layout(std430, binding = 5) readonly buffer TreeNodes { int u_nodes[]; };    // 10 int32 per node (tree file format)
layout(std430, binding = 6) readonly buffer MacroFlags { uint u_macro[]; };  // bytes, per macrocell
layout(std430, binding = 7) writeonly buffer Pixels { uint u_pixels[]; };    // RGBA8, rows top to bottom
layout(std430, binding = 8) writeonly buffer Counts { uvec2 u_counts[]; };   // per pixel: hit, samples
layout(std430, binding = 9) buffer RayState { vec4 u_state[]; };             // per pixel: rgb, t; done, samples (< 2^24)
#if CHANNELS > 1
// The channels' tables one after another (kTableSize entries each, in u_tf
// too), their extinctions -ln(1 - alpha) per entry, and their visible sets
// one after another in u_vis, channel c's at [u_ch_vis[c].x, + u_ch_vis[c].y).
layout(std430, binding = 10) readonly buffer Extinction { float u_ext[]; };
uniform float u_ch_base[CHANNELS], u_ch_scale[CHANNELS];
uniform ivec2 u_ch_vis[CHANNELS];
#endif

uniform dvec3 u_eye, u_forward, u_right, u_up;
uniform dvec2 u_half;
uniform int u_ortho;
uniform ivec2 u_size;
uniform dvec3 u_spacing;
uniform vec3 u_grad_m;  // 1 / (2 spacing) = u_grad_m * 2^u_grad_e (8- and 16-bit shading)
uniform ivec3 u_grad_e;
uniform ivec3 u_dims;
uniform double u_dt, u_eps, u_inf;
uniform float u_base, u_scale;
uniform int u_first_id;  // NEAREST: the id of u_tf[0]
uniform int u_nvis;
uniform int u_mode;  // 0 none, 1 kdtree, 2 grid, 3 hybrid
uniform int u_shading, u_transparent, u_gate, u_count;
uniform ivec3 u_box_lo, u_box_hi;  // hybrid: the occupied blocks' box, one cell wider
uniform int u_box_valid;
uniform ivec3 u_bit_blocks, u_dist_dims, u_coarse_dims, u_macro_dims;
uniform int u_node_count;
uniform int u_k_begin, u_k_end;  // this dispatch's samples of each ray: [u_k_begin, u_k_end)
uniform int u_first, u_last;     // the frame's first and last dispatch (else the rays' state is in u_state)

const int kTableSize = 4096, kTableLast = kTableSize - 1;
const float kOpaque = 0.99;
const int kStackSize = 16;

// One ray.
dvec3 g_o, g_d, g_inv;
double g_t0, g_t1;
int g_klast;
vec3 g_p0, g_sv, g_dirw;
dvec3 g_dir;  // (the shading's, double gradients)
vec3 g_rgb;  // premultiplied colour
float g_t;   // transmittance (1 - opacity), as the CPU's Accum carries it
bool g_done;
uint g_samples;

#if DOUBLE_VOLUME
// float64 voxels as two 32-bit words (RG32UI), so that the shading's
// gradients see the values the CPU's do; samples take them rounded to float,
// as the CPU's.
double fetch_d(ivec3 c) { return packDouble2x32(texel(c).rg); }
float fetch(ivec3 c) { return float(fetch_d(c)); }
#else
float fetch(ivec3 c) { return float(texel(c).r); }
#endif
bool is_nan(float x) { return (floatBitsToUint(x) & 0x7fffffffu) > 0x7f800000u; }

uint byte_of(uint word, uint i) { return (word >> ((i & 3u) * 8u)) & 0xffu; }
uint dist_at(ivec3 b) {
    uint i = uint((b.z * u_dist_dims.y + b.y) * u_dist_dims.x + b.x);
    return byte_of(u_dist[i >> 2], i);
}
uint coarse_at(ivec3 b) {
    uint i = uint((b.z * u_coarse_dims.y + b.y) * u_coarse_dims.x + b.x);
    return byte_of(u_coarse[i >> 2], i);
}

// The cell of sample k (multiply, add, floor, clamp) and its position.
ivec3 lattice_cell(int k, out vec3 pos) {
    precise vec3 m = float(k) * g_sv;
    precise vec3 p = m + g_p0;
    pos = p;
    return clamp(ivec3(floor(p)), ivec3(0), u_dims - 2);
}

// The cell's occupancy bit, behind its 4^3 block's distance (returned).
bool occupied(ivec3 c, out uint dist) {
    dist = dist_at(c >> 2);
    if (dist != 0u) return false;
    ivec3 b = ivec3(c.x >> 5, c.y >> 2, c.z >> 2);
    uint word = uint(((b.z * u_bit_blocks.y + b.y) * u_bit_blocks.x + b.x) * 16 + (c.z & 3) * 4 + (c.y & 3));
    return ((u_bits[word] >> uint(c.x & 31)) & 1u) != 0u;
}

// a + f (b - a), each operation rounded on its own (precise), as the CPU's lerp.
float lerp(float a, float b, float f) {
    precise float d = b - a;
    precise float m = f * d;
    precise float x = a + m;
    return x;
}

// The visible-set test, in a few loop iterations however many intervals the
// TF has (llvmpipe ends an invocation after 65535 iterations of all its
// loops together; see GlRenderer::render). Up to 8 intervals: each in turn.
// More (BISECT_VISIBLE): they are sorted and disjoint and their float bounds nondecreasing
// (rounded outwards, so neighbours may overlap): bisection finds the first
// interval whose hi is not below v, and v can lie only in it or in the next
// ones whose lo is not above v.
bool in_interval(vec4 iv, float v) {
    bool above = iv.z != 0.0 ? v >= iv.x : v > iv.x;
    bool below = iv.w != 0.0 ? v <= iv.y : v < iv.y;
    return above && below;
}
// The intervals are u_vis[first, end).
bool visible(float v, int first, int end) {
#if !BISECT_VISIBLE
    for (int i = first; i < end; ++i)
        if (in_interval(u_vis[i], v)) return true;
    return false;
#else
    for (int n = end - first; n > 0;) {
        int m = n >> 1;
        if (u_vis[first + m].y < v) {
            first += m + 1;
            n -= m + 1;
        } else {
            n = m;
        }
    }
    for (int i = first; i < end && u_vis[i].x <= v; ++i)
        if (in_interval(u_vis[i], v)) return true;
    return false;
#endif
}

#if NEAREST || DOUBLE_GRADIENT
// Blinn-Phong with a headlight from a double gradient g (world units), as
// the CPU's: flat (or NaN) is unshaded.
vec3 blinn_phong(dvec3 g, vec3 rgb) {
    double len2 = g.x * g.x + g.y * g.y + g.z * g.z;
    if (!(len2 > 0.0)) return rgb;
    float ndotv = float(abs(dot(g, g_dir) / sqrt(len2)));
    float spec = 0.3 * pow(ndotv, 32.0);
    return rgb * (0.25 + 0.75 * ndotv) + spec;
}
#endif

#if NEAREST
// The opacity of the voxel nearest to p (clamped into the volume), whose
// gradient shades label volumes, as the CPU's label_opacity and shade (in
// double there; the positions here are floats).
double label_opacity(dvec3 p) {
    ivec3 v = clamp(ivec3(floor(p + 0.5)), ivec3(0), u_dims - 1);
    return double(u_tf[int(texelFetch(u_volume, v, 0).r) - u_first_id].a);
}
vec3 shade(vec3 pos, vec3 rgb) {
    dvec3 g;
    for (int a = 0; a < 3; ++a) {
        dvec3 p1 = dvec3(pos), p0 = dvec3(pos);
        p1[a] += 1.0;
        p0[a] -= 1.0;
        g[a] = (label_opacity(p0) - label_opacity(p1)) / (2.0 * u_spacing[a]);
    }
    return blinn_phong(g, rgb);
}
#elif DOUBLE_GRADIENT
double lerp1(double a, double b, double t) { return a + t * (b - a); }
#if !DOUBLE_VOLUME
double fetch_d(ivec3 c) { return double(texel(c).r); }
#endif

// The trilinear value at p clamped into the volume, in double from the
// voxels' own values (for the gradients), as the CPU's value_clamped.
double value_clamped(dvec3 p) {
    dvec3 x = clamp(p, dvec3(0.0), dvec3(u_dims - 1));
    ivec3 c = clamp(ivec3(floor(x)), ivec3(0), u_dims - 2);
    dvec3 f = x - dvec3(c);
    double x00 = lerp1(fetch_d(c), fetch_d(c + ivec3(1, 0, 0)), f.x);
    double x10 = lerp1(fetch_d(c + ivec3(0, 1, 0)), fetch_d(c + ivec3(1, 1, 0)), f.x);
    double x01 = lerp1(fetch_d(c + ivec3(0, 0, 1)), fetch_d(c + ivec3(1, 0, 1)), f.x);
    double x11 = lerp1(fetch_d(c + ivec3(0, 1, 1)), fetch_d(c + ivec3(1, 1, 1)), f.x);
    return lerp1(lerp1(x00, x10, f.y), lerp1(x01, x11, f.y), f.z);
}

// Blinn-Phong with a headlight (central differences in world units), in
// double as the CPU's: float, with values of any float magnitude (tiny,
// denormal, near the float maximum) or int32 ones, loses the gradient.
vec3 shade(vec3 pos, vec3 rgb) {
    dvec3 g;
    for (int a = 0; a < 3; ++a) {
        dvec3 p1 = dvec3(pos), p0 = dvec3(pos);
        p1[a] += 1.0;
        p0[a] -= 1.0;
        g[a] = (value_clamped(p1) - value_clamped(p0)) / (2.0 * u_spacing[a]);
    }
    return blinn_phong(g, rgb);
}
#else
float lerp1(float a, float b, float t) { return a + t * (b - a); }

// The trilinear value at p clamped into the volume (for the gradients).
float value_clamped(vec3 p) {
    vec3 x = clamp(p, vec3(0.0), vec3(u_dims - 1));
    ivec3 c = clamp(ivec3(floor(x)), ivec3(0), u_dims - 2);
    vec3 f = x - vec3(c);
    float x00 = lerp1(fetch(c), fetch(c + ivec3(1, 0, 0)), f.x);
    float x10 = lerp1(fetch(c + ivec3(0, 1, 0)), fetch(c + ivec3(1, 1, 0)), f.x);
    float x01 = lerp1(fetch(c + ivec3(0, 0, 1)), fetch(c + ivec3(1, 0, 1)), f.x);
    float x11 = lerp1(fetch(c + ivec3(0, 1, 1)), fetch(c + ivec3(1, 1, 1)), f.x);
    return lerp1(lerp1(x00, x10, f.y), lerp1(x01, x11, f.y), f.z);
}

#if SCALED_GRADIENT
// Blinn-Phong with a headlight (central differences in world units), 8- and
// 16-bit volumes of a spacing outside [1e-10, 1e10] (SCALED_GRADIENT). The
// CPU's gradient is in double; in float its components (differences over
// spacings down to 1e-100 or up to 1e100) and their squares overflow or
// underflow. n.v does not change with the gradient's scale, so
// each component is kept as a mantissa and an exponent (frexp; 1 / (2
// spacing) comes as u_grad_m * 2^u_grad_e) and all are brought to the
// largest one's exponent before squaring.
vec3 shade(vec3 pos, vec3 rgb) {
    vec3 f;
    ivec3 e;
    for (int a = 0; a < 3; ++a) {
        vec3 p1 = pos, p0 = pos;
        p1[a] += 1.0;
        p0[a] -= 1.0;
        f[a] = frexp((value_clamped(p1) - value_clamped(p0)) * u_grad_m[a], e[a]);
        e[a] = f[a] != 0.0 ? e[a] + u_grad_e[a] : -2147483647;
    }
    int top = max(max(e.x, e.y), e.z);
    if (top == -2147483647) return rgb;  // flat: unshaded
    // (A component 2^-64 below the largest adds nothing a float holds.)
    vec3 g = ldexp(f, max(e - top, ivec3(-64)));
    float len2 = g.x * g.x + g.y * g.y + g.z * g.z;
    float ndotv = abs(dot(g, g_dirw) / sqrt(len2));
    float spec = 0.3 * pow(ndotv, 32.0);
    return rgb * (0.25 + 0.75 * ndotv) + spec;
}
#else
// Blinn-Phong with a headlight (central differences in world units), 8- and
// 16-bit volumes of spacings within [1e-10, 1e10]: no component or square
// leaves the floats' normal range (the cheaper code: llvmpipe runs it under
// a mask for every sample, shaded or not).
vec3 shade(vec3 pos, vec3 rgb) {
    vec3 g;
    for (int a = 0; a < 3; ++a) {
        vec3 p1 = pos, p0 = pos;
        p1[a] += 1.0;
        p0[a] -= 1.0;
        g[a] = (value_clamped(p1) - value_clamped(p0)) / float(2.0 * u_spacing[a]);
    }
    float len2 = g.x * g.x + g.y * g.y + g.z * g.z;
    if (!(len2 > 0.0)) return rgb;
    float ndotv = abs(dot(g, g_dirw) / sqrt(len2));
    float spec = 0.3 * pow(ndotv, 32.0);
    return rgb * (0.25 + 0.75 * ndotv) + spec;
}
#endif
#endif

#if !NEAREST
// The trilinear value v at fractions f of the cell (of the current channel
// where there are several), clamped to the corners' range as the CPU's
// interpolate does; false where a corner is NaN (never visible).
bool interpolate(ivec3 cell, vec3 f, out float v) {
    float c00 = fetch(cell), c01 = fetch(cell + ivec3(1, 0, 0));
    float c10 = fetch(cell + ivec3(0, 1, 0)), c11 = fetch(cell + ivec3(1, 1, 0));
    float c20 = fetch(cell + ivec3(0, 0, 1)), c21 = fetch(cell + ivec3(1, 0, 1));
    float c30 = fetch(cell + ivec3(0, 1, 1)), c31 = fetch(cell + ivec3(1, 1, 1));
    v = 0.0;
#if FLOAT_VOLUME
    if (is_nan(c00) || is_nan(c01) || is_nan(c10) || is_nan(c11) || is_nan(c20) || is_nan(c21) ||
        is_nan(c30) || is_nan(c31))
        return false;
#endif
    float x00 = lerp(c00, c01, f.x), x10 = lerp(c10, c11, f.x);
    float x01 = lerp(c20, c21, f.x), x11 = lerp(c30, c31, f.x);
    float x = lerp(lerp(x00, x10, f.y), lerp(x01, x11, f.y), f.z);
    float lo = min(min(min(c00, c01), min(c10, c11)), min(min(c20, c21), min(c30, c31)));
    float hi = max(max(max(c00, c01), max(c10, c11)), max(max(c20, c21), max(c30, c31)));
    v = min(max(x, lo), hi);
    return true;
}
#endif

// Leaps over the empty cube around k's block (march_kernel.cpp's Leaper).
int leap_from(int k, int kb, inout ivec3 cell) {
    uint dist = dist_at(cell >> 2);
    if (dist == 0u) return k;
    int radius = int(dist) - 1, size = 4, shift = 2;
    if (dist == 8u) {
        int coarse = int(coarse_at(cell >> 4));
        if ((coarse - 1) * 16 > radius * 4) {
            radius = coarse - 1;
            size = 16;
            shift = 4;
        }
    }
    ivec3 lo, hi;
    float k_exit = uintBitsToFloat(0x7f800000u);
    for (int a = 0; a < 3; ++a) {
        int b = cell[a] >> shift;
        lo[a] = (b - radius) * size;
        hi[a] = (b + radius + 1) * size;
        if (g_sv[a] == 0.0) continue;
        float t = (float(g_sv[a] > 0.0 ? hi[a] : lo[a]) - g_p0[a]) / g_sv[a];
        if (t < k_exit) k_exit = t;
    }
    if (!(k_exit > float(k) + 1.0)) return k;
    int k2 = k_exit < float(kb) ? int(k_exit) : kb;
    for (int attempt = 0; attempt < 2 && k2 > k; ++attempt, --k2) {
        vec3 p;
        ivec3 e = lattice_cell(k2, p);
        if (all(greaterThanEqual(e, lo)) && all(lessThan(e, hi))) {
            cell = e;
            return k2;
        }
    }
    return k;
}

// Samples [max(ka, k_next), kb] whose cell lies in [lo, hi) (and, with
// `occupancy`, whose bit is set), composited into g_rgb and g_t.
void march(int ka, int kb, ivec3 lo, ivec3 hi, bool occupancy, bool leaps, inout int k_next) {
    bool probe = leaps;
#if CHUNKED
    int k = max(max(ka, k_next), u_k_begin);
    kb = min(kb, u_k_end - 1);
#else
    int k = max(ka, k_next);
#endif
    while (k <= kb) {
        vec3 p;
        if (probe) {
            probe = false;
            ivec3 cell = lattice_cell(k, p);
            int at = k;
            for (int to; (to = leap_from(at, kb, cell)) != at;) at = to;
            if (at > k) {
                k = at + 1;
                k_next = max(k_next, k);
                continue;
            }
        }
        ivec3 cell = lattice_cell(k, p);
        bool taken = all(greaterThanEqual(cell, lo)) && all(lessThan(cell, hi));
        uint dist = 0u;
        if (taken && occupancy) taken = occupied(cell, dist);
        if (!taken) {
            probe = leaps && dist >= 1u;
            ++k;
            continue;
        }
        ++g_samples;
        precise vec3 f = p - vec3(cell);
#if NEAREST
        // The corner of the clamped cell on the sample's side of each axis
        // (round half up), as the CPU's kNearest.
        ivec3 nearest = cell + ivec3(greaterThanEqual(f, vec3(0.5)));
        vec4 e = u_tf[int(texelFetch(u_volume, nearest, 0).r) - u_first_id];
#elif CHANNELS > 1
        // Every channel at the same position (cell, fractions), tested and
        // looked up in its own table; the channels' extinctions add and the
        // colour is their colours weighted by extinction, each shaded with
        // its own gradient (march_kernel.cpp's composite_channels).
        float transmit = 1.0, extinction = 0.0;
        vec3 emitted = vec3(0.0);  // sum of extinction * colour
        for (int ch = 0; ch < CHANNELS; ++ch) {
            g_channel = ch;
            float v;
            if (!interpolate(cell, f, v) || !visible(v, u_ch_vis[ch].x, u_ch_vis[ch].x + u_ch_vis[ch].y)) continue;
            precise float x = (v - u_ch_base[ch]) * u_ch_scale[ch];
            int entry = ch * kTableSize + int(clamp(x, 0.0, float(kTableLast)));
            vec4 e = u_tf[entry];
            if (!(e.a > 0.0)) continue;
            vec3 rgb = e.rgb;
            if (u_shading != 0) rgb = shade(p, rgb);
            float sigma = u_ext[entry];
            precise float sum = extinction + sigma;
            precise vec3 em = emitted + sigma * rgb;
            precise float tr = transmit * (1.0 - e.a);
            extinction = sum;
            emitted = em;
            transmit = tr;
        }
        if (!(extinction > 0.0)) {
            ++k;
            continue;
        }
        precise float w = g_t * (1.0 - transmit) / extinction;
        precise vec3 acc = g_rgb + w * emitted;
        precise float t = g_t * transmit;
#else
        float v;
        if (!interpolate(cell, f, v) || !visible(v, 0, u_nvis)) {
            ++k;
            continue;
        }
        precise float x = (v - u_base) * u_scale;
        int entry = int(clamp(x, 0.0, float(kTableLast)));
        vec4 e = u_tf[entry];
#endif
#if CHANNELS == 1
        if (!(e.a > 0.0)) {
            ++k;
            continue;
        }
        vec3 rgb = e.rgb;
        if (u_shading != 0) rgb = shade(p, rgb);
        precise float w = g_t * e.a;
        precise vec3 acc = g_rgb + w * rgb;
        precise float t = g_t * (1.0 - e.a);
#endif
        g_rgb = acc;
        g_t = t;
        precise float opacity = 1.0 - g_t;
        if (opacity >= kOpaque) {
            g_done = true;
            return;
        }
        ++k;
    }
}

void clip_to_slab(double lo, double hi, double o, double inv_d, double pad, inout double te, inout double tx) {
    precise double t0 = (lo - pad - o) * inv_d;
    precise double t1 = (hi + pad - o) * inv_d;
    double near = t0 < t1 ? t0 : t1, far = t0 < t1 ? t1 : t0;
    te = near > te ? near : te;
    tx = far < tx ? far : tx;
}

double grid_element(double o, int grid) {
    double e = floor(o);
    return e < 0.0 ? 0.0 : (e > double(grid - 1) ? double(grid - 1) : e);
}

// [te, tx] of the ray (padded by eps) in box [lo, hi) of the cell grid.
bool meets_box(ivec3 lo, ivec3 hi, out double te, out double tx) {
    te = g_t0;
    tx = g_t1;
    for (int a = 0; a < 3; ++a) {
        if (g_d[a] == 0.0) {
            double e = grid_element(g_o[a], u_dims[a] - 1);
            if (!(e >= double(lo[a]) && e < double(hi[a]))) return false;
            continue;
        }
        clip_to_slab(double(lo[a]), double(hi[a]), g_o[a], g_inv[a], u_eps, te, tx);
    }
    return te <= tx;
}

void sample_range(double te, double tx, out int ka, out int kb) {
    double lo = floor((max(te, g_t0) - g_t0) / u_dt);
    double hi = ceil((min(tx, g_t1) - g_t0) / u_dt);
    ka = max(0, int(lo));
    kb = min(g_klast, int(hi));
}

// kdtree: traversal.hpp's LeafIterator (ring stack with restart).
int g_stack[kStackSize];
int g_top, g_size, g_last_done;
bool g_dropped;

ivec3 node_lo(int n) { return ivec3(u_nodes[n * 10], u_nodes[n * 10 + 1], u_nodes[n * 10 + 2]); }
ivec3 node_hi(int n) { return ivec3(u_nodes[n * 10 + 3], u_nodes[n * 10 + 4], u_nodes[n * 10 + 5]); }
int node_axis(int n) { return u_nodes[n * 10 + 6]; }
int node_child(int n, int i) { return u_nodes[n * 10 + 8 + i]; }
int near_child(int n) { return g_d[node_axis(n)] < 0.0 ? node_child(n, 1) : node_child(n, 0); }

void push(int n) {
    g_stack[g_top] = n;
    g_top = (g_top + 1) % kStackSize;
    if (g_size == kStackSize) g_dropped = true;
    else ++g_size;
}
int pop() {
    g_top = (g_top + kStackSize - 1) % kStackSize;
    --g_size;
    return g_stack[g_top];
}
void restart() {
    g_dropped = false;
    int n = 0;
    while (n != g_last_done) {
        int c0 = node_child(n, 0), c1 = node_child(n, 1);
        int lo = min(c0, c1), hi = max(c0, c1);
        int branch = (hi >= 0 && hi <= g_last_done) ? hi : lo;
        if (branch < 0) return;
        int near = near_child(n);
        if (branch == near) {
            int far = near == c0 ? c1 : c0;
            if (far >= 0) push(far);
        }
        n = branch;
    }
}
bool next_leaf(out int leaf, out double te, out double tx) {
    while (true) {
        if (g_size == 0) {
            if (!g_dropped || g_last_done < 0) return false;
            restart();
            if (g_size == 0) return false;
        }
        int n = pop();
        if (!meets_box(node_lo(n), node_hi(n), te, tx)) {
            g_last_done = n;
            continue;
        }
        if (node_axis(n) < 0) {
            g_last_done = n;
            leaf = n;
            return true;
        }
        int near = near_child(n);
        int far = near == node_child(n, 0) ? node_child(n, 1) : node_child(n, 0);
        if (far >= 0) push(far);
        if (near >= 0) push(near);
    }
}

bool macro_visible(ivec3 m) {
    uint i = uint((m.z * u_macro_dims.y + m.y) * u_macro_dims.x + m.x);
    return byte_of(u_macro[i >> 2], i) != 0u;
}

// grid: a 3-D DDA over the 8^3 macrocells (march_kernel.cpp's walk_grid).
void walk_grid(ivec3 lo, ivec3 hi) {
    const double kSize = 8.0;
    ivec3 m, stp;
    dvec3 t_next;
    for (int a = 0; a < 3; ++a) {
        double p = fma(g_t0, g_d[a], g_o[a]);
        m[a] = clamp(int(floor(p / kSize)), 0, u_macro_dims[a] - 1);
        stp[a] = g_d[a] > 0.0 ? 1 : g_d[a] < 0.0 ? -1 : 0;
        t_next[a] = stp[a] == 0 ? u_inf : (double(m[a] + (stp[a] > 0 ? 1 : 0)) * kSize - g_o[a]) * g_inv[a];
    }
    int k_next = 0;
    double t = g_t0, run_start = 0.0;
    bool in_run = false;
    while (true) {
        bool vis = macro_visible(m);
        if (vis && !in_run) {
            run_start = t;
            in_run = true;
        } else if (!vis && in_run) {
            int ka, kb;
            sample_range(run_start, t, ka, kb);
            int guard = k_next;
            march(ka, kb, lo, hi, u_gate != 0, false, guard);
            k_next = max(guard, kb + 1);
            in_run = false;
            if (g_done) return;
        }
        int a = t_next.x <= t_next.y ? (t_next.x <= t_next.z ? 0 : 2) : (t_next.y <= t_next.z ? 1 : 2);
        if (t_next[a] >= g_t1) break;
        m[a] += stp[a];
        if (m[a] < 0 || m[a] >= u_macro_dims[a]) break;
        t = t_next[a];
        t_next[a] = (double(m[a] + (stp[a] > 0 ? 1 : 0)) * kSize - g_o[a]) * g_inv[a];
    }
    if (in_run) {
        int ka, kb;
        sample_range(run_start, g_t1, ka, kb);
        int guard = k_next;
        march(ka, kb, lo, hi, u_gate != 0, false, guard);
    }
}

// setup_lattice (renderer.cpp) for the ray through pixel px (view.cpp).
bool setup_ray(ivec2 px) {
    precise double u = ((double(px.x) + 0.5) / double(u_size.x) * 2.0 - 1.0) * u_half.x;
    precise double v = (1.0 - (double(px.y) + 0.5) / double(u_size.y) * 2.0) * u_half.y;
    precise dvec3 origin, dir;
    if (u_ortho != 0) {
        origin = u_eye + u * u_right + v * u_up;
        dir = u_forward;
    } else {
        origin = u_eye;
        dir = u_forward + u * u_right + v * u_up;
        precise double len2 = dir.x * dir.x + dir.y * dir.y + dir.z * dir.z;
        dir /= sqrt(len2);
    }
    g_dirw = vec3(dir);
    g_dir = dir;
    g_o = origin / u_spacing;
    g_d = dir / u_spacing;
    g_inv = dvec3(1.0) / g_d;
    double te = -u_inf, tx = u_inf;
    for (int a = 0; a < 3; ++a) {
        double hi = double(u_dims[a] - 1);
        if (g_d[a] == 0.0) {
            if (g_o[a] < 0.0 || g_o[a] > hi) return false;
            continue;
        }
        clip_to_slab(0.0, hi, g_o[a], g_inv[a], 0.0, te, tx);
    }
    g_t0 = max(te, 0.0);
    g_t1 = tx;
    if (!(g_t0 <= g_t1)) return false;
    g_klast = int(floor((g_t1 - g_t0) / u_dt));
    g_p0 = vec3(fma(dvec3(g_t0), g_d, g_o));
    g_sv = vec3(g_d * u_dt);
    return true;
}

uint to_byte(float x) { return uint(clamp(double(x), 0.0, 1.0) * 255.0 + 0.5); }

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= u_size.x || px.y >= u_size.y) return;
    uint pixel = uint(px.y) * uint(u_size.x) + uint(px.x);
    g_rgb = vec3(0.0);
    g_t = 1.0;
    g_done = false;
    g_samples = 0u;
#if CHUNKED
    if (u_first == 0) {
        vec4 acc = u_state[2u * pixel], rest = u_state[2u * pixel + 1u];
        g_rgb = acc.rgb;
        g_t = acc.a;
        g_done = rest.x != 0.0;
        g_samples = uint(rest.y);
    }
    bool hit = setup_ray(px);
    if (hit && !g_done && u_k_begin <= g_klast) {
#else
    bool hit = setup_ray(px);
    if (hit) {
#endif
        ivec3 all_lo = ivec3(0), all_hi = u_dims - 1;
        int k_next = 0;
        if (u_mode == 0) {
            march(0, g_klast, all_lo, all_hi, u_gate != 0, false, k_next);
        } else if (u_mode == 3) {
            double te, tx;
            if (u_box_valid != 0 && meets_box(u_box_lo, u_box_hi, te, tx)) {
                int ka, kb;
                sample_range(te, tx, ka, kb);
                march(ka, kb, all_lo, all_hi, true, true, k_next);
            }
        } else if (u_mode == 2) {
            walk_grid(all_lo, all_hi);
        } else if (u_node_count > 0) {
            g_top = 0;
            g_size = 0;
            g_dropped = false;
            g_last_done = -1;
            push(0);
            int leaf;
            double te, tx;
            while (next_leaf(leaf, te, tx)) {
                int ka, kb;
                sample_range(te, tx, ka, kb);
                march(ka, kb, node_lo(leaf), node_hi(leaf), u_gate != 0, false, k_next);
                if (g_done) break;
            }
        }
    }
#if CHUNKED
    if (u_last == 0) {
        u_state[2u * pixel] = vec4(g_rgb, g_t);
        u_state[2u * pixel + 1u] = vec4(g_done ? 1.0 : 0.0, float(g_samples), 0.0, 0.0);
        return;
    }
#endif
    uvec4 c;
    precise float opacity = 1.0 - g_t;
    if (u_transparent != 0) {
        float inv = opacity > 0.0 ? 1.0 / opacity : 0.0;
        c = uvec4(to_byte(g_rgb.r * inv), to_byte(g_rgb.g * inv), to_byte(g_rgb.b * inv), to_byte(opacity));
    } else {
        c = uvec4(to_byte(g_rgb.r), to_byte(g_rgb.g), to_byte(g_rgb.b), 255u);
    }
    u_pixels[pixel] = c.r | (c.g << 8) | (c.b << 16) | (c.a << 24);
    if (u_count != 0) u_counts[pixel] = uvec2(hit ? 1u : 0u, g_samples);
}
)GLSL";

}  // namespace kdskip::gl::detail
