// SPDX-License-Identifier: Apache-2.0
#pragma once
// The TFs and cameras of the image-equality tests, shared by the CPU
// renderer's (test_render.cpp) and the GL renderer's (test_gl.cpp).
#include <array>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/render.hpp"
#include "kdskip/transfer_function.hpp"
#include "render/view.hpp"
#include "test_util.hpp"

namespace kdskip {

// A camera at these angles (and distance, projection), and options of this
// size (the rest default).
inline Camera view_camera(double azimuth, double elevation, std::optional<double> distance = std::nullopt,
                          bool ortho = false) {
    Camera c;
    c.azimuth = azimuth;
    c.elevation = elevation;
    c.distance = distance;
    c.ortho = ortho;
    return c;
}
inline RenderOptions view_options(int width, int height, double step = 0.5, bool shading = false) {
    RenderOptions o;
    o.width = width;
    o.height = height;
    o.step = step;
    o.shading = shading;
    return o;
}

// One sample of a plain reference renderer: its opacity (corrected for the
// step) and colour.
struct ReferenceSample {
    double opacity = 0;
    std::array<double, 3> rgb{0, 0, 0};
};
// The plain reference ray caster the model tests compare with: the
// renderer's rays (detail::View), clipped to the volume's box in double,
// sampled at t0 + k * dt (positions in voxels), each sample's opacity and
// colour from `sample`, composited front to back until 0.99, over black.
inline Image reference_image(const Dims& d, const std::array<double, 3>& sp, const Camera& cam,
                             const RenderOptions& o,
                             const std::function<ReferenceSample(const std::array<double, 3>&)>& sample) {
    const detail::View view(cam, d, sp, o.width, o.height);
    const double dt = o.step * std::min({sp[0], sp[1], sp[2]});
    Image img{o.width, o.height, std::vector<std::uint8_t>(std::size_t(o.width) * std::size_t(o.height) * 4)};
    for (int py = 0; py < o.height; ++py)
        for (int px = 0; px < o.width; ++px) {
            const auto ray = view.ray(px, py);
            double t0 = 0, t1 = INFINITY;
            for (std::size_t a = 0; a < 3; ++a) {
                const double hi = double(d[a] - 1) * sp[a];
                if (ray.dir[a] == 0) {
                    if (ray.origin[a] < 0 || ray.origin[a] > hi) t1 = -1;
                    continue;
                }
                const double ta = -ray.origin[a] / ray.dir[a], tb = (hi - ray.origin[a]) / ray.dir[a];
                t0 = std::max(t0, std::min(ta, tb));
                t1 = std::min(t1, std::max(ta, tb));
            }
            double rgb[3] = {0, 0, 0}, opacity = 0;
            for (double t = t0; t <= t1 && opacity < 0.99; t += dt) {
                std::array<double, 3> p;
                for (std::size_t a = 0; a < 3; ++a) p[a] = (ray.origin[a] + t * ray.dir[a]) / sp[a];
                const ReferenceSample s = sample(p);
                if (!(s.opacity > 0)) continue;
                const double w = (1 - opacity) * s.opacity;
                for (std::size_t k = 0; k < 3; ++k) rgb[k] += w * s.rgb[k];
                opacity += w;
            }
            std::uint8_t* out = &img.rgba[(std::size_t(py) * std::size_t(o.width) + std::size_t(px)) * 4];
            for (int k = 0; k < 3; ++k) out[k] = std::uint8_t(std::clamp(rgb[k], 0.0, 1.0) * 255 + 0.5);
            out[3] = 255;
        }
    return img;
}

// Pixels where some channel of a and b differs by more than `tolerance`.
inline std::size_t pixels_off(const Image& a, const Image& b, int tolerance) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
        bool off = false;
        for (std::size_t c = 0; c < 4; ++c) off = off || std::abs(int(a.rgba[i + c]) - int(b.rgba[i + c])) > tolerance;
        n += off;
    }
    return n;
}
// Pixels with any colour (over a black background).
inline std::size_t lit_pixels(const Image& img) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < img.rgba.size(); i += 4) n += img.rgba[i] || img.rgba[i + 1] || img.rgba[i + 2];
    return n;
}

// Every skip mode; none first, which the others are compared with.
inline constexpr Skip kModes[] = {Skip::None, Skip::KdTree, Skip::Grid, Skip::Hybrid};

inline std::vector<TransferFunction> test_tfs(double lo, double hi) {
    const double w = hi - lo;
    std::vector<TransferFunction> tfs;
    tfs.push_back(TransferFunction::alpha_range(lo + 0.3 * w, hi));
    // ParaView-like: a semi-transparent ramp with colours.
    tfs.push_back(TransferFunction::from_points({{lo + 0.15 * w, 0}, {lo + 0.5 * w, 0.1}, {hi, 0.6}},
                                                {{lo, 0.2, 0.3, 0.9}, {lo + 0.6 * w, 1, 0.5, 0.2}, {hi, 1, 1, 0.8}}));
    // A narrow open band (alpha 0 at both ends) and a step: boundaries where
    // the visible set is open.
    tfs.push_back(TransferFunction::from_points(
        {{lo + 0.2 * w, 0}, {lo + 0.3 * w, 0.5}, {lo + 0.4 * w, 0}, {lo + 0.7 * w, 0}, {lo + 0.7 * w, 0.05}, {hi, 0.05}},
        {{lo, 0, 1, 0}, {hi, 1, 0, 1}}));
    return tfs;
}

// Cameras of every kind (fewer in the sanitizer run).
inline std::vector<std::pair<std::string, Camera>> test_cameras() {
    std::vector<std::pair<std::string, Camera>> c;
    c.push_back({"default", Camera{}});
    Camera ortho;
    ortho.ortho = true;
    ortho.azimuth = -50;
    ortho.elevation = 35;
    c.push_back({"ortho", ortho});
    // Axis-aligned: rays with zero direction components, the centre row and
    // column of an odd-sized image exactly in mid planes (split planes when
    // the centre is an integer), samples exactly on cell faces.
    Camera axis_ortho;
    axis_ortho.ortho = true;
    axis_ortho.azimuth = 0;
    axis_ortho.elevation = 0;
    c.push_back({"ortho along +y", axis_ortho});
    Camera top;
    top.azimuth = 90;
    top.elevation = 90;
    c.push_back({"perspective from the top (-z)", top});
    Camera side;
    side.azimuth = 270;
    side.elevation = 0;
    side.fov = 50;
    c.push_back({"perspective along +x", side});
    Camera inside;
    inside.azimuth = 200;
    inside.elevation = -30;
    inside.distance = 0.4;  // the eye inside the volume
    inside.fov = 90;
    c.push_back({"inside", inside});
    if (testing::quick()) c = {c[0], c[2], c[5]};
    return c;
}

inline std::string describe(const std::string& cam, std::size_t tf, const RenderOptions& o) {
    return "camera " + cam + ", tf " + std::to_string(tf) + (o.shading ? ", shaded" : "") +
           (o.transparent ? ", transparent" : "") + ", step " + std::to_string(o.step);
}

// One case of an image-equality test: a view of a volume under a TF.
struct RenderCase {
    const Volume& volume;
    const TransferFunction& tf;
    const Camera& camera;
    const RenderOptions& options;
    TreeParams params;
    std::string what;
    Sampling sampling = Sampling::Trilinear;
};
using RenderCaseFn = std::function<void(const RenderCase&)>;

// Odd dims (integer centres, so axis-aligned rays run inside split planes)
// and an anisotropic volume; shading, transparency and steps varied.
inline void procedural_cases(const RenderCaseFn& f) {
    Volume blobs = procedural::sparse_blobs({49, 41, 33}, 10, 7);
    Volume aniso = procedural::sparse_blobs({40, 33, 24}, 8, 11);
    aniso.set_spacing({1.0, 1.5, 2.25});
    RenderOptions opt;
    opt.width = 45;
    opt.height = 39;
    for (const Volume* v : {&blobs, &aniso}) {
        const auto tfs = test_tfs(0, 255);
        for (std::size_t t = 0; t < tfs.size(); ++t)
            for (const auto& [name, cam] : test_cameras()) {
                opt.shading = (t + name.size()) % 2 == 0;
                opt.transparent = t == 1;
                opt.step = t == 2 ? 1.0 : 0.5;
                f({*v, tfs[t], cam, opt, {}, describe(name, t, opt)});
            }
    }
}

// Finer trees (many small leaves, splits every cell) and steps that do not
// divide the cells put many samples on leaf faces.
inline void fine_tree_cases(const RenderCaseFn& f) {
    const Volume v = procedural::sparse_blobs({37, 37, 37}, 16, 5);
    const auto tfs = test_tfs(0, 255);
    RenderOptions opt;
    opt.width = 41;
    opt.height = 41;
    for (const TreeParams params : {TreeParams{1, 1000, 1000}, TreeParams{2, 200, 50}})
        for (double step : {0.25, 0.7, 1.0, 3.0})
            for (const auto& [name, cam] : test_cameras()) {
                opt.step = step;
                f({v, tfs[1], cam, opt, params, describe(name, 1, opt)});
            }
}

// A few blobs in a big box: long empty stretches, where hybrid leaps by its
// coarse 16^3 blocks and rays start at the occupied blocks' box.
// Every camera with the first two test TFs (steps 0.5 and 1.3) on v, as it
// is and then with `spacing`.
inline void view_cases(const RenderCaseFn& f, Volume v, const std::vector<std::pair<std::string, Camera>>& cams,
                       int width, int height, const std::array<double, 3>& spacing) {
    const auto tfs = test_tfs(0, 255);
    RenderOptions opt;
    opt.width = width;
    opt.height = height;
    for (const bool aniso : {false, true}) {
        if (aniso) v.set_spacing(spacing);
        for (std::size_t t = 0; t < 2; ++t)
            for (const auto& [name, cam] : cams) {
                opt.step = t == 0 ? 0.5 : 1.3;
                f({v, tfs[t], cam, opt, {}, describe(name, t, opt) + (aniso ? ", anisotropic" : "")});
            }
    }
}

inline void large_sparse_cases(const RenderCaseFn& f) {
    view_cases(f, procedural::sparse_blobs({161, 143, 97}, 3, 9), test_cameras(), 47, 43, {1.0, 0.8, 1.7});
}

// hybrid projects its occupied blocks onto the image and skips whole rays
// (and tiles of rays, whose hits it counts from the volume's outline): eyes
// among and inside the blocks (corners behind the eye), grazing views along
// the volume's faces, an orthographic image plane inside the volume, images
// big enough for whole tiles inside and outside the outline.
inline void screen_space_bound_cases(const RenderCaseFn& f) {
    std::vector<std::pair<std::string, Camera>> cams;
    for (const double dist : {0.05, 0.35, 0.8, 1.0, 1.7}) {
        Camera c;
        c.azimuth = 10 + 70 * dist;
        c.elevation = 35 - 30 * dist;
        c.distance = dist;
        c.fov = dist < 1 ? 110 : 40;
        cams.push_back({"distance " + std::to_string(dist), c});
    }
    Camera graze;  // rays nearly along the volume's +y faces
    graze.azimuth = 0.3;
    graze.elevation = 0.2;
    graze.fov = 20;
    cams.push_back({"grazing", graze});
    Camera plane;
    plane.ortho = true;
    plane.azimuth = 123;
    plane.elevation = -41;
    plane.distance = 0.3;
    cams.push_back({"ortho, image plane inside", plane});
    if (testing::quick()) cams = {cams[1], cams[5]};
    view_cases(f, procedural::sparse_blobs({121, 90, 71}, 5, 4), cams, 150, 118, {0.9, 1.3, 2.0});
}

// float32 with NaN, float64 and int32 (those two rounded to float for
// sampling: their samples are gated by the occupancy bits in every mode).
struct Shown {
    std::array<double, 3> rgb;
    double alpha;
};

// A TF over label ids: opacity `alpha` exactly at each shown id, 0 at every
// other integer (spikes over (id - 0.5, id + 0.5)), the id's colour there.
inline TransferFunction label_tf(const std::map<std::int64_t, Shown>& shown) {
    std::vector<OpacityPoint> opacity;
    std::vector<ColorPoint> colors;
    for (const auto& [id, s] : shown) {
        const double x = double(id);
        opacity.insert(opacity.end(), {{x - 0.5, 0}, {x, s.alpha}, {x + 0.5, 0}});
        colors.push_back({x, s.rgb[0], s.rgb[1], s.rgb[2]});
    }
    if (opacity.empty()) return TransferFunction{};
    return TransferFunction::from_points(opacity, colors);
}

template <class T>
inline Volume label_volume(Dims d, const std::function<int(std::int64_t, std::int64_t, std::int64_t)>& id) {
    Volume v = Volume::zeros(d, scalar_type_of<T>());
    T* p = v.mutable_as<T>();
    for (std::int64_t z = 0; z < d[2]; ++z)
        for (std::int64_t y = 0; y < d[1]; ++y)
            for (std::int64_t x = 0; x < d[0]; ++x) p[(z * d[1] + y) * d[0] + x] = T(id(x, y, z));
    return v;
}

// Random blobs of ids 1..labels over background 0.
template <class T>
inline Volume random_labels(std::mt19937& rng, Dims d, int labels) {
    struct Blob {
        double c[3], r;
        int id;
    };
    std::vector<Blob> blobs;
    std::uniform_real_distribution<double> u(0, 1);
    for (int i = 0; i < 3 * labels; ++i)
        blobs.push_back({{u(rng) * double(d[0]), u(rng) * double(d[1]), u(rng) * double(d[2])},
                         1 + u(rng) * double(std::min({d[0], d[1], d[2]})) / 3, 1 + i % labels});
    return label_volume<T>(d, [&](std::int64_t x, std::int64_t y, std::int64_t z) {
        for (const Blob& b : blobs)
            if (std::hypot(double(x) - b.c[0], double(y) - b.c[1], double(z) - b.c[2]) < b.r) return b.id;
        return 0;
    });
}

// Label volumes of every integer type, random label TFs and the test
// cameras, shaded and not (nearest sampling).
inline void label_cases(const RenderCaseFn& f) {
    std::mt19937 rng(5);
    std::vector<Volume> volumes;
    volumes.push_back(random_labels<std::uint8_t>(rng, {23, 19, 17}, 9));
    volumes.push_back(random_labels<std::int16_t>(rng, {20, 22, 18}, 30));
    volumes.push_back(random_labels<std::int32_t>(rng, {17, 19, 23}, 12));
    volumes[1].set_spacing({1.0, 1.5, 0.75});
    std::uniform_real_distribution<double> u(0, 1);
    for (const Volume& v : volumes) {
        std::map<std::int64_t, Shown> shown;
        for (int id = 1; id <= 30; ++id)
            if (u(rng) < 0.4) shown[id] = {{u(rng), u(rng), u(rng)}, 0.05 + 0.9 * u(rng)};
        const TransferFunction tf = label_tf(shown);
        for (const bool shading : {false, true}) {
            RenderOptions opt;
            opt.width = 33;
            opt.height = 27;
            opt.shading = shading;
            for (const auto& [name, cam] : test_cameras())
                f({v, tf, cam, opt, {1, 1000, 1000},
                   std::string("labels ") + std::string(scalar_name(v.type())) + ", " + describe(name, 0, opt),
                   Sampling::Nearest});
        }
    }
}

inline void random_volume_cases(const RenderCaseFn& f) {
    for (const ScalarType type : {ScalarType::Float32, ScalarType::Float64, ScalarType::Int32}) {
        const bool ints = type == ScalarType::Int32;
        const Volume v = procedural::random({23, 19, 17}, type, 0.2, ints ? -5e6 : -5, ints ? 5e6 : 5, 0, 3,
                                            ints ? 0.0 : 0.02);
        const auto tfs = ints ? test_tfs(-5e6, 5e6) : test_tfs(-5, 5);
        RenderOptions opt;
        opt.width = 33;
        opt.height = 27;
        for (std::size_t t = 0; t < tfs.size(); ++t)
            for (const auto& [name, cam] : test_cameras())
                f({v, tfs[t], cam, opt, {1, 1000, 1000}, std::string(scalar_name(type)) + ", " + describe(name, t, opt)});
    }
}

// The small real volumes there are (two in the quick run); returns how many.
inline int real_volume_cases(const RenderCaseFn& f) {
    const auto dir = testing::shared_data();
    const std::vector<std::pair<std::string, std::array<double, 2>>> files = {
        {"neghip_66x66x66_uint8.raw", {0, 255}},
        {"fuel_cropped_64x33x32_uint8.raw", {0, 255}},
        {"bolt_70x123x66_uint8.raw", {0, 255}},
        {"tooth_103x94x161_uint16.raw", {200, 1400}},
        {"engine_256x256x128_uint8.raw", {0, 255}},  // downsampled below
    };
    int tested = 0;
    RenderOptions opt;
    opt.width = 48;
    opt.height = 48;
    for (const auto& [file, range] : files) {
        if (!std::filesystem::exists(dir / file) || (testing::quick() && tested == 2)) continue;
        Volume v = load_volume(dir / file);
        if (v.dims()[0] > 128) v = procedural::resample(v, {64, 64, 32}, 2);
        const auto tfs = test_tfs(range[0], range[1]);
        for (std::size_t t = 0; t < tfs.size(); ++t)
            for (const auto& [name, cam] : test_cameras()) {
                opt.shading = t == 1;
                f({v, tfs[t], cam, opt, {}, file + ", " + describe(name, t, opt)});
            }
        ++tested;
    }
    return tested;
}


// Multi-channel volumes: a channel's own blobs (another seed per channel,
// so that channels overlap in places and not in others) as `type`: uint8 as
// they are, uint16 times 257, float32 (b - 128) / 64.
inline Volume channel_volume(Dims d, ScalarType type, std::uint32_t seed) {
    const Volume bytes = procedural::sparse_blobs(d, 30, seed);
    if (type == ScalarType::UInt8) return bytes;
    Volume v = Volume::zeros(d, type);
    const std::uint8_t* b = bytes.as<std::uint8_t>();
    for (std::int64_t i = 0; i < v.voxel_count(); ++i) {
        if (type == ScalarType::UInt16) v.mutable_as<std::uint16_t>()[i] = std::uint16_t(b[i] * 257);
        else v.mutable_as<float>()[i] = float((int(b[i]) - 128) / 64.0);
    }
    return v;
}

// Channel c's TF over [lo, hi] (the type's span of channel_volume): a ramp
// of its own tint, from a start and to an opacity that vary with `variant`.
inline TransferFunction channel_case_tf(double lo, double hi, int c, int variant) {
    static constexpr double kTint[4][3] = {{0.1, 1, 0.2}, {1, 0.1, 0.9}, {0.1, 0.8, 1}, {1, 0.9, 0.1}};
    const double w = hi - lo, from = lo + w * (0.1 + 0.07 * ((c + 2 * variant) % 5));
    const double* t = kTint[c % 4];
    return TransferFunction::from_points({{from, 0}, {lo + w * (0.5 + 0.1 * (variant % 3)), 0.15 + 0.2 * ((c + variant) % 4)}, {hi, 0.5}},
                                         {{from, t[0], t[1], t[2]}, {hi, 1, 1, 1}});
}

inline std::array<double, 2> channel_span(ScalarType type) {
    return type == ScalarType::UInt16 ? std::array<double, 2>{0, 65535}
           : type == ScalarType::Float32 ? std::array<double, 2>{-2, 2} : std::array<double, 2>{0, 255};
}

struct ChannelCase {
    const std::vector<Volume>& channels;
    const std::vector<TransferFunction>& tfs;  // one per channel
    const Camera& camera;
    const RenderOptions& options;
    std::string what;
};
using ChannelCaseFn = std::function<void(const ChannelCase&)>;

// 2, 3 and 4 channels of uint8, uint16 and float32, shaded and not, from
// outside (perspective, orthographic along an axis) and inside the volume.
inline void channel_cases(const ChannelCaseFn& f) {
    std::vector<std::pair<std::string, Camera>> cams = test_cameras();
    cams = {cams[0], cams[2], cams[5]};  // default, ortho along +y, inside
    const std::pair<int, ScalarType> kinds[] = {
        {2, ScalarType::UInt8}, {3, ScalarType::UInt16}, {4, ScalarType::Float32}, {4, ScalarType::UInt8}};
    for (const auto& [count, type] : kinds) {
        std::vector<Volume> channels;
        std::vector<TransferFunction> tfs;
        const auto span = channel_span(type);
        for (int c = 0; c < count; ++c) {
            channels.push_back(channel_volume({23, 19, 17}, type, std::uint32_t(17 + 7 * c)));
            tfs.push_back(channel_case_tf(span[0], span[1], c, count));
        }
        for (const bool shading : {false, true})
            for (const auto& [name, cam] : cams) {
                const RenderOptions opt = view_options(31, 27, shading ? 0.5 : 0.7, shading);
                f({channels, tfs, cam, opt,
                   std::to_string(count) + " channels of " + std::string(scalar_name(type)) + ", camera " + name +
                       (shading ? ", shaded" : "")});
            }
    }
}

}  // namespace kdskip
