// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "kdskip/error.hpp"
#include "kdskip/render.hpp"
#include "kdskip/traversal.hpp"
#include "render/empty_space.hpp"
#include "render/footprint.hpp"
#include "render/macrocells.hpp"
#include "render/march.hpp"
#include "render/skip_structures.hpp"
#include "render/view.hpp"
#include "util/format.hpp"
#include "util/parallel.hpp"
#include "util/simd.hpp"
#include "util/timer.hpp"

namespace kdskip {

std::string_view skip_name(Skip s) {
    switch (s) {
        case Skip::None: return "none";
        case Skip::KdTree: return "kdtree";
        case Skip::Grid: return "grid";
        case Skip::Hybrid: break;
    }
    return "hybrid";
}

std::string_view sampling_name(Sampling s) { return s == Sampling::Nearest ? "nearest" : "trilinear"; }

std::optional<Skip> parse_skip(std::string_view name) {
    for (Skip s : {Skip::None, Skip::KdTree, Skip::Grid, Skip::Hybrid})
        if (skip_name(s) == name) return s;
    return std::nullopt;
}

void check_render_input(const Camera& c, const RenderOptions& o) {
    constexpr int kMaxSide = 16384;
    if (o.width < 1 || o.height < 1 || o.width > kMaxSide || o.height > kMaxSide)
        throw Error("image size must be 1..16384 pixels per side, got " + std::to_string(o.width) + "x" +
                    std::to_string(o.height));
    if (!(o.step >= 0.01 && o.step <= 64))
        throw Error("step must be between 0.01 and 64 voxels, got " + format_number(o.step));
    if (!std::isfinite(c.azimuth) || !std::isfinite(c.elevation)) throw Error("camera angles must be finite");
    if (!(c.elevation >= -90 && c.elevation <= 90))
        throw Error("camera elevation must be within -90..90 degrees, got " + format_number(c.elevation));
    if (c.distance && !(*c.distance > 0 && *c.distance <= 1e6))
        throw Error("camera distance must be positive (in bounding-sphere radii, at most 1e6), got " +
                    format_number(*c.distance));
    if (!(c.fov > 0 && c.fov < 180)) throw Error("field of view must be between 0 and 180 degrees, exclusive");
}

namespace detail {

namespace {

// Float bounds for a double bound: the same answer for every float value.
// A bound that is not a float is rounded outwards and made open (no float
// equals it).
// The largest opacity whose extinction a multi-channel sample weighs: an
// opaque channel's -ln(0) would be infinite.
constexpr double kMaxChannelAlpha = 1 - 1e-7;

// Entry i of c's table: the colour and step-corrected opacity of value v.
const float* table_entry(Classification& c, std::int64_t i, const TransferFunction& tf, double v, double step) {
    const double alpha = tf.alpha(v);
    const auto rgb = tf.color(v);
    float* e = &c.rgba[std::size_t(i) * 4];
    e[0] = float(rgb[0]);
    e[1] = float(rgb[1]);
    e[2] = float(rgb[2]);
    // Opacity correction: alpha is given per voxel of the smallest spacing.
    e[3] = float(step == 1 ? alpha : 1 - std::pow(1 - alpha, step));
    return e;
}

float float_bound(double x, bool lower, bool& closed) {
    float f = float(x);
    if (double(f) == x || std::isinf(x)) return f;
    if (lower && double(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
    if (!lower && double(f) < x) f = std::nextafter(f, std::numeric_limits<float>::infinity());
    closed = false;
    return f;
}

}  // namespace

Classification make_classification(const TransferFunction& tf, double data_lo, double data_hi, double step,
                                   int threads) {
    Classification c;
    c.step = step;
    for (const Interval& iv : tf.visible()) {
        VisibleRange r{0, 0, iv.lo_closed, iv.hi_closed};
        r.lo = float_bound(iv.lo, true, r.lo_closed);
        r.hi = float_bound(iv.hi, false, r.hi_closed);
        c.visible.push_back(r);
    }
    // The table spans the visible hull within the data range; values outside
    // are never looked up (the visible-set test gates them).
    double lo = data_lo, hi = data_hi;
    if (!tf.visible().empty()) {
        lo = std::max(lo, tf.visible().front().lo);
        hi = std::min(hi, tf.visible().back().hi);
    }
    if (!(lo <= hi) || !std::isfinite(lo) || !std::isfinite(hi)) lo = hi = 0;
    c.base = float(lo);
    const double width = double(float(hi)) - double(c.base);
    c.scale = width > 0 ? float(kTableSize / width) : 0.0f;
    c.rgba.assign(std::size_t(kTableSize) * 4, 0.0f);
    c.extinction.assign(std::size_t(kTableSize), 0.0f);
    par::parallel_for(0, kTableSize, threads, [&](std::int64_t i) {
        // The entry's centre value (entry 0 only when the range is one value).
        const double v = c.scale > 0 ? std::min(double(c.base) + (double(i) + 0.5) / double(c.scale), hi) : lo;
        const float* e = table_entry(c, i, tf, v, step);
        c.extinction[std::size_t(i)] = float(-std::log1p(-std::min(double(e[3]), kMaxChannelAlpha)));
    }, 256);
    return c;
}

void check_label_volume(ScalarType type, double data_lo, double data_hi) {
    if (type == ScalarType::Float32 || type == ScalarType::Float64)
        throw Error("label volumes (nearest sampling) need an integer type, not " + std::string(scalar_name(type)));
    if (data_lo <= data_hi && data_hi - data_lo >= double(kMaxLabelSpan))
        throw Error("label ids from " + format_number(data_lo) + " to " + format_number(data_hi) + " span more than " +
                    std::to_string(kMaxLabelSpan) + " values (renumber them)");
}

Classification make_label_classification(const TransferFunction& tf, double data_lo, double data_hi, double step,
                                         int threads) {
    Classification c;
    c.step = step;
    c.first_id = data_lo <= data_hi ? std::int64_t(data_lo) : 0;
    c.entries = data_lo <= data_hi ? std::int64_t(data_hi) - c.first_id + 1 : 1;
    c.rgba.assign(std::size_t(c.entries) * 4, 0.0f);
    par::parallel_for(0, c.entries, threads, [&](std::int64_t i) {
        table_entry(c, i, tf, double(c.first_id + i), step);
    }, 4096);
    return c;
}

Lattice setup_lattice(const Ray& world, const FrameContext& c) {
    Lattice r;
    double scale = 1;
    for (int a = 0; a < 3; ++a) {
        r.o[a] = world.origin[a] / c.spacing[a];
        r.d[a] = world.dir[a] / c.spacing[a];
        r.inv_d[a] = 1 / r.d[a];
        r.dir_world[a] = world.dir[a];
        scale = std::max(scale, double(c.global_dims[a]));
    }
    // Sample positions are floats near the volume (at most ~4 float
    // roundings of `scale`); the traversal pads boxes by 20x that.
    r.eps = 1e-5 * scale;
    r.dt = c.step * std::min({c.spacing[0], c.spacing[1], c.spacing[2]});
    double te = -INFINITY, tx = INFINITY;
    for (int a = 0; a < 3; ++a) {
        const double hi = double(c.global_dims[a] - 1);
        if (r.d[a] == 0) {
            if (r.o[a] < 0 || r.o[a] > hi) return r;
            continue;
        }
        clip_to_slab(0, hi, r.o[a], r.inv_d[a], 0, te, tx);
    }
    r.t0 = std::max(te, 0.0);
    r.t1 = tx;
    if (!(r.t0 <= r.t1)) return r;
    r.k_last = std::int64_t(std::floor((r.t1 - r.t0) / r.dt));
    for (int a = 0; a < 3; ++a) {
        r.p0[a] = float(std::fma(r.t0, r.d[a], r.o[a]));
        r.sv[a] = float(r.d[a] * r.dt);
    }
    if (c.brick) {
        // The k whose positions may lie in the owned box (padded: positions
        // are floats); the kernel's cell test decides each one exactly.
        // Then the traversal's coordinates become the brick's.
        double be = r.t0, bx = r.t1;
        for (int a = 0; a < 3; ++a) {
            const double lo = double(c.brick->own_lo[std::size_t(a)]), hi = double(c.brick->own_hi[std::size_t(a)]);
            if (r.d[a] == 0) {
                if (r.o[a] < lo - r.eps || r.o[a] > hi + r.eps) bx = -INFINITY;
                continue;
            }
            clip_to_slab(lo, hi, r.o[a], r.inv_d[a], r.eps, be, bx);
        }
        if (!(be <= bx)) {
            r.k_last = -1;
            return r;
        }
        r.k_first = std::max<std::int64_t>(0, std::int64_t(std::floor((be - r.t0) / r.dt)));
        r.k_last = std::min(r.k_last, std::int64_t(std::ceil((bx - r.t0) / r.dt)));
        if (r.k_first > r.k_last) r.k_last = -1;
        for (int a = 0; a < 3; ++a) r.o[a] -= double(c.origin[a]);
    }
    return r;
}

}  // namespace detail

struct Renderer::Impl {
    detail::SkipStructures structures;
    Impl(const Volume& volume, Skip skip, int threads, std::string_view builder, Sampling sampling)
        : structures(volume, skip, threads, builder, sampling) {}
    Impl(std::vector<Volume> channels, Skip skip, int threads, std::string_view builder)
        : structures(std::move(channels), skip, threads, builder) {}
};

namespace {

// render() and render_brick(): into image (bytes) or partial (floats).
void render_into(const detail::SkipStructures& s, const Camera& camera, const RenderOptions& o, const Brick* brick,
                 const float* alpha_in, Image* image, PartialImage* partial, RenderStats* stats);

}  // namespace

Renderer::Renderer(const Volume& volume, Skip skip, int threads, std::string_view builder, Sampling sampling)
    : impl_(std::make_unique<Impl>(volume, skip, threads, builder, sampling)) {}

Renderer::Renderer(std::vector<Volume> channels, Skip skip, int threads, std::string_view builder)
    : impl_(std::make_unique<Impl>(std::move(channels), skip, threads, builder)) {}

Renderer::~Renderer() = default;

void Renderer::set_transfer_function(int channel, const TransferFunction& tf, const TreeParams& params) {
    impl_->structures.set_transfer_function(channel, tf, params);
}

int Renderer::channels() const { return impl_->structures.channels(); }

void Renderer::set_transfer_function(const TransferFunction& tf, const TreeParams& params) {
    impl_->structures.set_transfer_function(tf, params);
}

Skip Renderer::skip() const { return impl_->structures.skip(); }
Sampling Renderer::sampling() const { return impl_->structures.sampling(); }
int Renderer::threads() const { return impl_->structures.threads(); }
double Renderer::prepare_ms() const { return impl_->structures.prepare_ms(); }
double Renderer::build_ms() const { return impl_->structures.build_ms(); }
const Tree& Renderer::tree() const { return impl_->structures.tree(); }
std::int64_t Renderer::boxes() const { return impl_->structures.boxes(); }
std::array<double, 2> Renderer::value_range(int channel) const { return impl_->structures.value_range(channel); }
void Renderer::set_value_range(double lo, double hi, int channel) {
    impl_->structures.set_value_range(lo, hi, channel);
}
void Renderer::draw_boxes(Image& image, const Camera& camera, std::array<std::uint8_t, 4> rgba) const {
    impl_->structures.draw_boxes(image, camera, rgba);
}

Image Renderer::render(const Camera& camera, const RenderOptions& o, RenderStats* stats) const {
    Image img;
    render_into(impl_->structures, camera, o, nullptr, nullptr, &img, nullptr, stats);
    return img;
}

PartialImage Renderer::render_brick(const Camera& camera, const RenderOptions& o, const Brick& brick,
                                    const float* alpha_in, RenderStats* stats) const {
    const Dims& d = impl_->structures.volume().dims();
    for (std::size_t a = 0; a < 3; ++a) {
        const std::int64_t n = brick.global_dims[a], lo = brick.own_lo[a], hi = brick.own_hi[a];
        // The ghost voxels the kernel reads (one below, two above the owned
        // cells, within the volume), and voxel 0 at the global origin.
        const bool ok = n >= 2 && lo >= 0 && lo < hi && hi <= n - 1 && brick.origin[a] >= 0 &&
                        brick.origin[a] <= std::max<std::int64_t>(lo - 1, 0) && (lo > 0 || brick.origin[a] == 0) &&
                        brick.origin[a] + d[a] >= std::min(hi + 2, n) && brick.origin[a] + d[a] <= n;
        if (!ok) throw Error("render_brick: the brick does not fit its volume or the renderer's voxels");
    }
    PartialImage partial;
    render_into(impl_->structures, camera, o, &brick, alpha_in, nullptr, &partial, stats);
    return partial;
}

CameraFrame camera_frame(const Camera& camera, const Dims& dims, const std::array<double, 3>& spacing, int width,
                         int height) {
    const detail::View view(camera, dims, spacing, width, height);
    return {view.eye(), view.forward()};
}

Image to_image(const PartialImage& partial, bool transparent) {
    Image img;
    img.width = partial.width;
    img.height = partial.height;
    img.rgba.resize(partial.rgba.size());
    for (std::size_t i = 0; i + 3 < partial.rgba.size(); i += 4) {
        const float* p = &partial.rgba[i];
        detail::store_pixel(&img.rgba[i], p[0], p[1], p[2], p[3], transparent);
    }
    return img;
}

namespace {

void render_into(const detail::SkipStructures& s, const Camera& camera, const RenderOptions& o, const Brick* brick,
                 const float* alpha_in, Image* image, PartialImage* partial, RenderStats* stats) {
    check_render_input(camera, o);
    if (!s.has_transfer_function()) s.transfer_function(s.channels() - 1);  // (throws: a channel without a TF)
    const TransferFunction& tf = s.transfer_function();
    Stopwatch clock;
    const Volume& volume = s.volume();
    const Dims& d = volume.dims();
    const Dims& gd = brick ? brick->global_dims : d;
    const auto& sp = volume.spacing();
    const int threads = s.threads();
    const detail::View view(camera, gd, sp, o.width, o.height);
    const std::size_t pixels = std::size_t(o.width) * std::size_t(o.height);
    if (image) {
        image->width = o.width;
        image->height = o.height;
        image->rgba.assign(pixels * 4, 0);
    }
    if (partial) {
        partial->width = o.width;
        partial->height = o.height;
        partial->rgba.assign(pixels * 4, 0.0f);
    }
    detail::check_samples_per_ray(gd, sp, o.step);
    const std::shared_ptr<const detail::Classification> table = s.table(o.step);
    detail::FrameContext c{};
    c.type = volume.type();
    c.sampling = s.sampling();
    c.voxels = volume.data();
    for (int a = 0; a < 3; ++a) {
        c.dims[a] = d[std::size_t(a)];
        c.spacing[a] = sp[std::size_t(a)];
        c.global_dims[a] = gd[std::size_t(a)];
        c.origin[a] = brick ? brick->origin[std::size_t(a)] : 0;
        c.origin_f[a] = float(c.origin[a]);
        c.own_lo[a] = brick ? std::int32_t(brick->own_lo[std::size_t(a)] - c.origin[a]) : 0;
        c.own_hi[a] = brick ? std::int32_t(brick->own_hi[std::size_t(a)] - c.origin[a]) : std::int32_t(d[std::size_t(a)] - 1);
    }
    c.brick = brick;
    c.partial = partial ? partial->rgba.data() : nullptr;
    c.alpha_in = alpha_in;
    c.tf_table = table.get();
    c.tf = &tf;
    c.channels = s.channels();
    std::shared_ptr<const detail::Classification> channel_tables[detail::kMaxChannels];
    for (int ch = 0; ch < s.channels(); ++ch) {
        channel_tables[ch] = ch == 0 ? table : s.table(o.step, ch);
        c.channel_voxels[ch] = s.volume(ch).data();
        c.channel_tables[ch] = channel_tables[ch].get();
        c.channel_tfs[ch] = &s.transfer_function(ch);
    }
    c.skip = s.skip();
    c.tree = s.skip() == Skip::KdTree ? &s.tree() : nullptr;
    c.grid = s.grid();
    c.bits = s.bits();
    c.blocks = s.blocks();
    // hybrid: the occupied blocks projected onto the image, per-pixel t
    // bounds (padded by a cell and far more than the positions' rounding).
    detail::RayBounds bounds;
    // (Not a brick's: its blocks are in the brick's cells, and the tiles'
    // shortcut writes 8-bit pixels.)
    if (s.skip() == Skip::Hybrid && s.blocks() && !brick) {
        const double pad = 1 + 1e-5 * double(std::max({d[0], d[1], d[2]}));
        detail::compute_ray_bounds(view, c.spacing, pad, s.blocks()->footprint_boxes(), o.width, o.height, threads,
                                   bounds, c.dims);
        c.bounds = &bounds;
    }
    c.gate_by_bits = s.gate_by_bits();
    c.shading = o.shading;
    c.step = o.step;
    c.view = &view;
    c.width = o.width;
    c.transparent = o.transparent;
    c.rgba = image ? image->rgba.data() : nullptr;

    // A brick's rays: only the pixels its owned box projects to (a pixel
    // more all round), when the box lies in front of the eye; the rest stay 0.
    int px0 = 0, py0 = 0, px1 = o.width, py1 = o.height;
    if (brick) {
        double lo_x = INFINITY, hi_x = -INFINITY, lo_y = INFINITY, hi_y = -INFINITY;
        bool in_front = true;
        for (int corner = 0; corner < 8; ++corner) {
            detail::Vec3 w;
            for (std::size_t a = 0; a < 3; ++a)
                w[a] = double((corner >> a) & 1 ? brick->own_hi[a] : brick->own_lo[a]) * sp[a];
            const detail::Projected q = view.project(w);
            in_front = in_front && (view.ortho() || q.depth > view.near_depth());
            lo_x = std::min(lo_x, q.x);
            hi_x = std::max(hi_x, q.x);
            lo_y = std::min(lo_y, q.y);
            hi_y = std::max(hi_y, q.y);
        }
        if (in_front && std::isfinite(lo_x) && std::isfinite(hi_x) && std::isfinite(lo_y) && std::isfinite(hi_y)) {
            px0 = int(std::clamp(std::floor(lo_x) - 2, 0.0, double(o.width)));
            px1 = int(std::clamp(std::ceil(hi_x) + 2, 0.0, double(o.width)));
            py0 = int(std::clamp(std::floor(lo_y) - 2, 0.0, double(o.height)));
            py1 = int(std::clamp(std::ceil(hi_y) + 2, 0.0, double(o.height)));
        }
    }

    // Tiles of 16x16 pixels, dynamically scheduled: rays of a tile touch
    // nearby voxels, and the cost of tiles varies a lot.
    constexpr int kTile = 16;
    const int tiles_x = (o.width + kTile - 1) / kTile, tiles_y = (o.height + kTile - 1) / kTile;
    auto run = [&](const detail::FrameContext& ctx) {
        std::atomic<std::int64_t> rays{0}, samples{0}, steps{0}, occupied{0};
        par::parallel_for(0, std::int64_t(tiles_x) * tiles_y, threads, [&](std::int64_t tile) {
            const int x0 = std::max(int(tile % tiles_x) * kTile, px0), y0 = std::max(int(tile / tiles_x) * kTile, py0);
            const int x1 = std::min({int(tile % tiles_x) * kTile + kTile, o.width, px1});
            const int y1 = std::min({int(tile / tiles_x) * kTile + kTile, o.height, py1});
            if (x0 >= x1 || y0 >= y1) return;
            detail::TileCounts counts;
            detail::render_tile(ctx, x0, y0, x1, y1, counts);
            rays += counts.rays;
            samples += counts.samples;
            steps += counts.steps;
            occupied += counts.occupied;
        });
        return detail::TileCounts{rays, samples, steps, occupied};
    };
    const detail::TileCounts counts = run(c);
    const double ms = clock.ms();
    if (stats) {
        stats->rays = counts.rays;
        stats->samples = counts.samples;
        stats->steps = counts.steps;
        stats->samples_occupied = -1;
        stats->ms = ms;
        if (o.count_occupied) {  // the same frame again, counting (into a scratch image)
            std::vector<std::uint8_t> scratch(image ? image->rgba.size() : 0);
            std::vector<float> scratch_f(partial ? partial->rgba.size() : 0);
            c.rgba = image ? scratch.data() : nullptr;
            c.partial = partial ? scratch_f.data() : nullptr;
            c.count_occupied = true;
            stats->samples_occupied = run(c).occupied;
        }
    }
}

}  // namespace

}  // namespace kdskip
