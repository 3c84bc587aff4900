// SPDX-License-Identifier: Apache-2.0
// Distributed rendering in one process (no MPI): the bricks of kdskip-mpi
// (apps/mpi/bricks.hpp), each rendered with Renderer::render_brick over its
// own voxels and ghosts, the front opacities scanned in visibility order,
// the early-termination fix-up and "over" of apps/mpi/composite.hpp; the
// image must equal the single-process one within 1/255 per channel. The MPI
// runs themselves are tests/test_mpi.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "kdskip/procedural.hpp"
#include "kdskip/render.hpp"
#include "mpi/bricks.hpp"
#include "mpi/composite.hpp"
#include "render_cases.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

using testing::quick;

Volume crop(const Volume& v, const Dims& lo, const Dims& hi) {
    const Dims n{hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
    const std::size_t w = scalar_size(v.type());
    std::vector<std::byte> out(std::size_t(n[0] * n[1] * n[2]) * w);
    std::byte* o = out.data();
    for (std::int64_t z = lo[2]; z < hi[2]; ++z)
        for (std::int64_t y = lo[1]; y < hi[1]; ++y) {
            std::memcpy(o, v.data() + std::size_t((z * v.dims()[1] + y) * v.dims()[0] + lo[0]) * w,
                        std::size_t(n[0]) * w);
            o += std::size_t(n[0]) * w;
        }
    return Volume(n, v.type(), std::move(out), v.spacing());
}

struct Case {
    const Volume* volume;
    TransferFunction tf;
    Camera camera;
    RenderOptions options;
    Skip skip = kDefaultSkip;
};

// kdskip-mpi's render, with P ranks simulated in turn.
Image distributed(const Case& c, int ranks, std::int64_t* rerendered = nullptr) {
    const Volume& v = *c.volume;
    const Dims& d = v.dims();
    const mpi::Bricks bricks = mpi::bisect({d[0] - 1, d[1] - 1, d[2] - 1}, ranks);
    Renderer whole(v, Skip::None, 1);
    const auto range = whole.value_range();
    const std::size_t n = static_cast<std::size_t>(ranks);
    std::vector<Volume> voxels(n);
    std::vector<std::unique_ptr<Renderer>> renderers;
    std::vector<Brick> spec(n);
    std::vector<PartialImage> parts(n);
    for (int r = 0; r < ranks; ++r) {
        const Box& b = bricks.boxes[std::size_t(r)];
        Dims lo, hi;
        for (std::size_t a = 0; a < 3; ++a) {
            lo[a] = std::max<std::int64_t>(b.lo[a] - 1, 0);
            hi[a] = std::min<std::int64_t>(b.hi[a] + 2, d[a]);
        }
        voxels[std::size_t(r)] = crop(v, lo, hi);
        Brick& s = spec[std::size_t(r)];
        s.global_dims = d;
        s.origin = lo;
        for (std::size_t a = 0; a < 3; ++a) {
            s.own_lo[a] = b.lo[a];
            s.own_hi[a] = b.hi[a];
        }
        renderers.push_back(std::make_unique<Renderer>(voxels[std::size_t(r)], c.skip, 1));
        renderers.back()->set_value_range(range[0], range[1]);
        renderers.back()->set_transfer_function(c.tf);
        parts[std::size_t(r)] = renderers.back()->render_brick(c.camera, c.options, s);
    }
    const CameraFrame frame = camera_frame(c.camera, d, v.spacing(), c.options.width, c.options.height);
    std::array<double, 3> eye, dir;
    for (std::size_t a = 0; a < 3; ++a) {
        eye[a] = frame.eye[a] / v.spacing()[a];
        dir[a] = frame.forward[a];
    }
    const std::vector<int> order = mpi::visibility_order(bricks, eye, dir, c.camera.ortho);
    const std::size_t pixels = std::size_t(c.options.width) * std::size_t(c.options.height);
    std::vector<float> front(pixels, 0.0f);  // the exclusive scan, in order
    std::int64_t total = 0;
    for (int r : order) {
        PartialImage& p = parts[std::size_t(r)];
        std::vector<float> alpha(pixels);
        for (std::size_t i = 0; i < pixels; ++i) alpha[i] = p.rgba[i * 4 + 3];
        std::int64_t count = 0;
        const std::vector<float> start = mpi::plan_rerender(p.rgba, front, count);
        total += count;
        if (count > 0) {
            const PartialImage again = renderers[std::size_t(r)]->render_brick(c.camera, c.options,
                                                                               spec[std::size_t(r)], start.data());
            mpi::apply_rerender(p.rgba, again.rgba, start);
        }
        for (std::size_t i = 0; i < pixels; ++i) front[i] = mpi::alpha_over(front[i], alpha[i]);
    }
    PartialImage acc = parts[std::size_t(order[0])];
    for (std::size_t i = 1; i < order.size(); ++i)
        mpi::over(acc.rgba.data(), parts[std::size_t(order[i])].rgba.data(), pixels);
    if (rerendered) *rerendered = total;
    return to_image(acc, c.options.transparent);
}

// Largest per-channel difference, and how many pixels are not black.
int max_diff(const Image& a, const Image& b, int* lit = nullptr) {
    int worst = 0, n = 0;
    for (std::size_t i = 0; i < a.rgba.size(); ++i) {
        worst = std::max(worst, std::abs(int(a.rgba[i]) - int(b.rgba[i])));
        if (i % 4 == 0) n += a.rgba[i] + a.rgba[i + 1] + a.rgba[i + 2] > 0;
    }
    if (lit) *lit = n;
    return worst;
}

TransferFunction smooth_tf(double lo, double hi, double peak) {
    return TransferFunction::from_points(
        {{lo, 0}, {lo + 0.3 * (hi - lo), peak}, {lo + 0.7 * (hi - lo), 0.3 * peak}, {hi, peak}},
        {{lo, 1, 0.2, 0.1}, {0.5 * (lo + hi), 0.2, 1, 0.3}, {hi, 0.9, 0.9, 1}});
}

void check(const Case& c, const std::vector<int>& ranks, const std::string& what) {
    Renderer single(*c.volume, c.skip, 1);
    single.set_transfer_function(c.tf);
    const Image want = single.render(c.camera, c.options);
    int lit = 0;
    max_diff(want, want, &lit);
    ASSERT_GT(lit, 20) << what << ": the reference image is (nearly) black; the case tests nothing";
    for (int p : ranks) {
        std::int64_t again = 0;
        const Image got = distributed(c, p, &again);
        EXPECT_LE(max_diff(got, want), 1) << what << ", " << p << " bricks (" << again << " pixels rendered again)";
    }
}

RenderOptions small(int w = 48, int h = 40, double step = 0.5) {
    RenderOptions o;
    o.width = w;
    o.height = h;
    o.step = step;
    return o;
}

TEST(Distributed, BisectionCoversTheGridAndOrdersEveryView) {
    for (int p : {1, 2, 3, 5, 7, 8}) {
        const mpi::Bricks b = mpi::bisect({37, 20, 11}, p);
        std::int64_t cells = 0;
        for (const Box& box : b.boxes) {
            EXPECT_FALSE(box.empty());
            cells += box.volume();
        }
        EXPECT_EQ(cells, 37 * 20 * 11) << p;
        for (std::size_t i = 0; i < b.boxes.size(); ++i)
            for (std::size_t j = i + 1; j < b.boxes.size(); ++j)
                EXPECT_TRUE(box_intersection(b.boxes[i], b.boxes[j]).empty());
        const auto order = mpi::visibility_order(b, {-5, 3, 40}, {0, 0, 0}, false);
        std::vector<int> sorted = order;
        std::sort(sorted.begin(), sorted.end());
        for (int r = 0; r < p; ++r) EXPECT_EQ(sorted[std::size_t(r)], r);
    }
    EXPECT_THROW(mpi::bisect({3, 1, 1}, 4), Error);
}

TEST(Distributed, SmoothTfEqualsSingleProcess) {
    const Volume v = procedural::sparse_blobs({40, 34, 30}, 14, 3);
    for (const Camera& c : {view_camera(30, 20), view_camera(200, -35), view_camera(0, 0, std::nullopt, true), view_camera(90, 0), view_camera(0, 90, 2.5)})
        check({&v, smooth_tf(10, 255, 0.08), c, small()}, quick() ? std::vector<int>{2, 3} : std::vector<int>{1, 2, 3, 4, 5, 8},
              "blobs, smooth TF, camera " + std::to_string(c.azimuth) + "," + std::to_string(c.elevation));
}

TEST(Distributed, OpaqueTfsAndEarlyTerminationBehindOtherBricks) {
    // Dense random values: most rays turn opaque, many inside a brick behind
    // others; at peak 0.35 the opacity creeps past 0.99 (the hard case).
    const Volume v = procedural::random({30, 28, 26}, ScalarType::UInt16, 0.6, 100, 4000, 0, 5);
    for (double peak : {1.0, 0.35, 0.05}) {
        check({&v, smooth_tf(100, 4000, peak), view_camera(35, 25), small()}, {2, 3, 4, 8},
              "random uint16, peak " + std::to_string(peak));
    }
    check({&v, TransferFunction::alpha_range(2000, 4000), view_camera(120, 10), small()}, {3, 4}, "alpha range");
}

TEST(Distributed, CameraInsideTheVolume) {
    const Volume v = procedural::random({32, 30, 28}, ScalarType::UInt8, 0.3, 50, 255, 0, 9);
    for (double dist : {0.05, 0.4})
        check({&v, smooth_tf(50, 255, 0.1), view_camera(70, 15, dist), small(48, 48)}, {2, 3, 4, 8},
              "inside, distance " + std::to_string(dist));
}

TEST(Distributed, AxisAlignedSamplesOnBrickPlanes) {
    // Orthographic axis-aligned views with step 1 put samples exactly on
    // the integer planes between bricks: each belongs to exactly one.
    const Volume v = procedural::random({33, 17, 20}, ScalarType::UInt8, 0.5, 30, 255, 0, 11);
    for (const Camera& c : {view_camera(0, 0, std::nullopt, true), view_camera(90, 0, std::nullopt, true), view_camera(0, 90, std::nullopt, true),
                            view_camera(180, 0), view_camera(270, 0, 0.3)})
        for (double step : {1.0, 0.5, 2.0})
            check({&v, smooth_tf(30, 255, 0.2), c, small(40, 32, step)}, {2, 3, 4, 7},
                  "axis-aligned " + std::to_string(c.azimuth) + "," + std::to_string(c.elevation) + " step " +
                      std::to_string(step));
}

TEST(Distributed, EverySkipModeShadingTransparentAndTypes) {
    const Volume u8 = procedural::sparse_blobs({36, 30, 28}, 10, 4);
    for (Skip s : {Skip::None, Skip::KdTree, Skip::Grid, Skip::Hybrid}) {
        Case c{&u8, smooth_tf(10, 255, 0.15), view_camera(40, 30), small()};
        c.skip = s;
        c.options.shading = true;
        check(c, {3, 4}, "shading, skip " + std::string(skip_name(s)));
    }
    Case t{&u8, smooth_tf(10, 255, 0.15), view_camera(-60, 20), small()};
    t.options.transparent = true;
    check(t, {2, 5}, "transparent");
    const Volume f32 = procedural::random({26, 24, 22}, ScalarType::Float32, 0.5, -1, 1, 0, 2, 0.02);
    check({&f32, smooth_tf(-1, 1, 0.2), view_camera(10, 50), small()}, {2, 3}, "float32 with NaN");
    const Volume f64 = procedural::random({20, 22, 24}, ScalarType::Float64, 0.5, -1, 1, 0, 2);
    check({&f64, smooth_tf(-1, 1, 0.2), view_camera(10, -30), small()}, {3, 4}, "float64");
    Volume spaced = procedural::sparse_blobs({30, 26, 20}, 10, 8);
    spaced.set_spacing({1.0, 0.7, 1.9});
    check({&spaced, smooth_tf(10, 255, 0.2), view_camera(25, 35), small()}, {2, 4}, "anisotropic spacing");
}

TEST(Distributed, RenderBrickRefusesABrickThatDoesNotFit) {
    const Volume v = procedural::sparse_blobs({20, 20, 20}, 4, 1);
    Renderer r(v, Skip::None, 1);
    r.set_transfer_function(TransferFunction::alpha_range(10, 255));
    Brick b;
    b.global_dims = {40, 20, 20};
    b.origin = {0, 0, 0};
    b.own_lo = {0, 0, 0};
    b.own_hi = {30, 19, 19};  // needs voxels up to x = 31
    EXPECT_THROW(r.render_brick(Camera{}, small(), b), Error);
}

}  // namespace
}  // namespace kdskip
