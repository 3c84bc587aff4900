#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include "kdskip/error.hpp"
#include "kdskip/render.hpp"
#include "render/macrocells.hpp"
#include "render/raycast.hpp"
#include "render/view.hpp"
#include "util/parallel.hpp"
#include "util/timer.hpp"

namespace kdskip {

using detail::Accum;
using detail::CellBox;
using detail::RaySetup;

std::string_view skip_name(Skip s) {
    switch (s) {
        case Skip::None: return "none";
        case Skip::KdTree: return "kdtree";
        case Skip::Grid: break;
    }
    return "grid";
}

std::optional<Skip> parse_skip(std::string_view name) {
    for (Skip s : {Skip::None, Skip::KdTree, Skip::Grid})
        if (skip_name(s) == name) return s;
    return std::nullopt;
}

void check_render_input(const Camera& c, const RenderOptions& o) {
    constexpr int kMaxSide = 16384;
    if (o.width < 1 || o.height < 1 || o.width > kMaxSide || o.height > kMaxSide)
        throw Error("image size must be 1..16384 pixels per side, got " + std::to_string(o.width) + "x" +
                    std::to_string(o.height));
    if (!(o.step >= 0.01 && o.step <= 64))
        throw Error("step must be between 0.01 and 64 voxels, got " + std::to_string(o.step));
    if (!std::isfinite(c.azimuth) || !std::isfinite(c.elevation)) throw Error("camera angles must be finite");
    if (!(c.elevation >= -90 && c.elevation <= 90))
        throw Error("camera elevation must be within -90..90 degrees, got " + std::to_string(c.elevation));
    if (c.distance && !(*c.distance > 0 && *c.distance <= 1e6))
        throw Error("camera distance must be positive (in bounding-sphere radii, at most 1e6), got " +
                    std::to_string(*c.distance));
    if (!(c.fov > 0 && c.fov < 180)) throw Error("field of view must be between 0 and 180 degrees, exclusive");
}

Renderer::Renderer(const Volume& volume, Skip skip, int threads, std::string_view builder)
    : volume_(&volume), skip_(skip), threads_(threads) {
    if (threads < 1) throw Error("threads must be at least 1");
    for (auto n : volume.dims())
        if (n < 2) throw Error("rendering needs at least 2 voxels on every axis");
    for (double s : volume.spacing())
        if (!(s > 0 && std::isfinite(s))) throw Error("voxel spacing must be positive and finite to render");
    Stopwatch clock;
    if (skip == Skip::KdTree) {
        builder_ = make_builder(builder, threads);
        builder_->prepare(volume, kRenderMode);
    } else if (skip == Skip::Grid) {
        grid_ = std::make_unique<detail::Macrocells>(volume, threads);
    }
    prepare_ms_ = clock.ms();
}

Renderer::~Renderer() = default;

void Renderer::set_transfer_function(const TransferFunction& tf, const TreeParams& params) {
    Stopwatch clock;
    tf_ = std::make_unique<TransferFunction>(tf);
    if (builder_) tree_ = builder_->build(tf, params);
    if (grid_) visible_macrocells_ = grid_->set_transfer_function(tf, threads_);
    build_ms_ = clock.ms();
}

std::int64_t Renderer::boxes() const {
    if (skip_ == Skip::KdTree) return std::int64_t(tree_.leaves.size());
    if (skip_ == Skip::Grid) return visible_macrocells_;
    return 0;
}

namespace {

using detail::Vec3;

// The ray of pixel (px, py) in voxel coordinates, clipped to the volume.
RaySetup setup_ray(const detail::Ray& world, const Volume& volume, double step) {
    RaySetup r;
    const auto& sp = volume.spacing();
    double scale = 1;
    for (int a = 0; a < 3; ++a) {
        r.o[a] = world.origin[a] / sp[a];
        r.d[a] = world.dir[a] / sp[a];
        r.inv_d[a] = 1 / r.d[a];
        r.dir_world[a] = world.dir[a];
        scale = std::max({scale, std::abs(r.o[a]), double(volume.dims()[a])});
    }
    // Positions carry a rounding error of a few ulps of `scale`; 1e-10
    // relative is ~10^6 ulps above it and far below any cell.
    r.eps = 1e-10 * scale;
    r.dt = step * std::min({sp[0], sp[1], sp[2]});
    const Vec3 lo{0, 0, 0};
    const Vec3 hi{double(volume.dims()[0] - 1), double(volume.dims()[1] - 1), double(volume.dims()[2] - 1)};
    const auto [te, tx] = detail::slab(r, lo, hi, 0.0);
    r.t0 = std::max(te, 0.0);
    r.t1 = tx;
    if (r.t0 <= r.t1) r.k_last = std::int64_t(std::floor((r.t1 - r.t0) / r.dt));
    return r;
}

// kdtree mode: the leaves the ray meets, front to back, without sorting. The
// near child of a split is the lower one when the ray runs towards +axis
// (with direction 0 on that axis only one side's cells are ever sampled, so
// either order is right).
template <class T>
void traverse(const detail::MarchContext<T>& c, const RaySetup& r, const Tree& tree,
              std::vector<std::int32_t>& stack, Accum& acc) {
    if (tree.nodes.empty()) return;
    stack.clear();
    stack.push_back(0);
    while (!stack.empty()) {
        const Node& n = tree.nodes[std::size_t(stack.back())];
        stack.pop_back();
        const Vec3 lo{double(n.box.lo[0]), double(n.box.lo[1]), double(n.box.lo[2])};
        const Vec3 hi{double(n.box.hi[0]), double(n.box.hi[1]), double(n.box.hi[2])};
        const auto [te, tx] = detail::slab(r, lo, hi, r.eps);
        if (!(std::max(te, r.t0) <= std::min(tx, r.t1))) continue;
        if (n.is_leaf()) {
            const auto [ka, kb] = detail::sample_range(r, te, tx);
            const CellBox box{{n.box.lo[0], n.box.lo[1], n.box.lo[2]}, {n.box.hi[0], n.box.hi[1], n.box.hi[2]}};
            detail::march(c, r, box, ka, kb, acc);
            if (acc.done) return;
            continue;
        }
        const bool upper_first = r.d[std::size_t(n.axis)] < 0;
        const std::int32_t first = n.child[upper_first ? 1 : 0], second = n.child[upper_first ? 0 : 1];
        if (second >= 0) stack.push_back(second);
        if (first >= 0) stack.push_back(first);
    }
}

// grid mode: a 3-D DDA (Amanatides-Woo) over the macrocells, from the one
// holding the entry point; each run of visible macrocells is marched over
// its k range rounded outwards, and k_next keeps a k from being taken twice
// where two runs' rounded ranges meet.
template <class T>
void walk_grid(const detail::MarchContext<T>& c, const RaySetup& r, const detail::Macrocells& g,
               const CellBox& all, Accum& acc) {
    constexpr double kSize = double(detail::Macrocells::kSize);
    const auto& n = g.dims();
    std::array<std::int64_t, 3> m, step;
    Vec3 t_next;
    auto boundary = [&](int a) {  // t where the ray leaves macrocell m on axis a
        if (step[a] == 0) return std::numeric_limits<double>::infinity();
        return (double(m[a] + (step[a] > 0 ? 1 : 0)) * kSize - r.o[a]) * r.inv_d[a];
    };
    for (int a = 0; a < 3; ++a) {
        const double p = std::fma(r.t0, r.d[a], r.o[a]);
        m[a] = std::clamp<std::int64_t>(std::int64_t(std::floor(p / kSize)), 0, n[a] - 1);
        step[a] = r.d[a] > 0 ? 1 : r.d[a] < 0 ? -1 : 0;
        t_next[a] = boundary(a);
    }
    std::int64_t k_next = 0;
    auto march_run = [&](double from, double to) {
        auto [ka, kb] = detail::sample_range(r, from, to);
        ka = std::max(ka, k_next);
        if (ka <= kb) detail::march(c, r, all, ka, kb, acc);
        k_next = std::max(k_next, kb + 1);
    };
    double t = r.t0, run_start = 0;
    bool in_run = false;
    while (true) {
        const bool visible = g.visible(g.index(m));
        if (visible && !in_run) {
            run_start = t;
            in_run = true;
        } else if (!visible && in_run) {
            march_run(run_start, t);
            in_run = false;
            if (acc.done) return;
        }
        const int a = t_next[0] <= t_next[1] ? (t_next[0] <= t_next[2] ? 0 : 2) : (t_next[1] <= t_next[2] ? 1 : 2);
        if (t_next[a] >= r.t1) break;
        m[a] += step[a];
        if (m[a] < 0 || m[a] >= n[a]) break;
        t = t_next[a];
        t_next[a] = boundary(a);
    }
    if (in_run) march_run(run_start, r.t1);
}

std::uint8_t to_byte(double x) { return std::uint8_t(std::lround(std::clamp(x, 0.0, 1.0) * 255.0)); }

}  // namespace

Image Renderer::render(const Camera& camera, const RenderOptions& o, RenderStats* stats) const {
    check_render_input(camera, o);
    if (!tf_) throw Error("renderer: set_transfer_function() must come before render()");
    Stopwatch clock;
    const detail::View view(camera, *volume_, o.width, o.height);
    Image img;
    img.width = o.width;
    img.height = o.height;
    img.rgba.assign(std::size_t(o.width) * std::size_t(o.height) * 4, 0);
    std::atomic<std::int64_t> rays{0}, samples{0};

    dispatch_scalar(volume_->type(), [&](auto tag) {
        using T = decltype(tag);
        const Dims& d = volume_->dims();
        detail::MarchContext<T> c{
            .field = {.data = volume_->as<T>(), .nx = d[0], .ny = d[1], .nz = d[2], .sy = d[0], .sz = d[0] * d[1]},
            .tf = tf_.get(),
            .visible_lo = INFINITY,  // nothing visible unless the TF says
            .visible_hi = -INFINITY,
            .opacity_exponent = o.step,
            .shading = o.shading,
            .spacing = volume_->spacing()};
        if (!tf_->visible().empty()) {
            c.visible_lo = tf_->visible().front().lo;
            c.visible_hi = tf_->visible().back().hi;
        }
        const CellBox all{{0, 0, 0}, {d[0] - 1, d[1] - 1, d[2] - 1}};

        // Tiles of 16x16 pixels, dynamically scheduled: rays of a tile touch
        // nearby voxels, and the cost of tiles varies a lot.
        constexpr int kTile = 16;
        const int tiles_x = (o.width + kTile - 1) / kTile, tiles_y = (o.height + kTile - 1) / kTile;
        par::parallel_for(0, std::int64_t(tiles_x) * tiles_y, threads_, [&](std::int64_t tile) {
            std::vector<std::int32_t> stack;
            std::int64_t tile_rays = 0, tile_samples = 0;
            const int x0 = int(tile % tiles_x) * kTile, y0 = int(tile / tiles_x) * kTile;
            for (int py = y0; py < std::min(y0 + kTile, o.height); ++py)
                for (int px = x0; px < std::min(x0 + kTile, o.width); ++px) {
                    const RaySetup r = setup_ray(view.ray(px, py), *volume_, o.step);
                    Accum acc;
                    if (r.hit()) {
                        ++tile_rays;
                        if (skip_ == Skip::KdTree)
                            traverse(c, r, tree_, stack, acc);
                        else if (skip_ == Skip::Grid)
                            walk_grid(c, r, *grid_, all, acc);
                        else
                            detail::march(c, r, all, 0, r.k_last, acc);
                        tile_samples += acc.samples;
                    }
                    std::uint8_t* px_out = &img.rgba[(std::size_t(py) * std::size_t(o.width) + std::size_t(px)) * 4];
                    if (o.transparent) {
                        const double inv = acc.a > 0 ? 1 / acc.a : 0;
                        px_out[0] = to_byte(acc.r * inv);
                        px_out[1] = to_byte(acc.g * inv);
                        px_out[2] = to_byte(acc.b * inv);
                        px_out[3] = to_byte(acc.a);
                    } else {  // over black
                        px_out[0] = to_byte(acc.r);
                        px_out[1] = to_byte(acc.g);
                        px_out[2] = to_byte(acc.b);
                        px_out[3] = 255;
                    }
                }
            rays += tile_rays;
            samples += tile_samples;
        });
    });
    if (stats) {
        stats->rays = rays;
        stats->samples = samples;
        stats->ms = clock.ms();
    }
    return img;
}

std::vector<std::array<double, 6>> Renderer::box_list() const {
    std::vector<std::array<double, 6>> out;
    if (skip_ == Skip::KdTree)
        for (const Box& b : tree_.leaves)
            out.push_back({double(b.lo[0]), double(b.lo[1]), double(b.lo[2]), double(b.hi[0]), double(b.hi[1]),
                           double(b.hi[2])});
    if (skip_ == Skip::Grid)
        for (std::int64_t m = 0; m < grid_->count(); ++m)
            if (grid_->visible(m)) {
                const auto b = grid_->bounds(m);
                out.push_back({b[0][0], b[0][1], b[0][2], b[1][0], b[1][1], b[1][2]});
            }
    return out;
}

}  // namespace kdskip
