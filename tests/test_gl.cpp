// SPDX-License-Identifier: Apache-2.0
// The GL ray caster (on Mesa's llvmpipe here): on every case of the CPU
// image-equality tests (test_render.cpp), each GL skip mode gives the GL
// `none` image byte for byte, with no more samples, and the GL image equals
// the CPU's within 2/255 per channel on 99.9 % of the pixels, on hostile
// inputs too (extreme spacings and values, TFs of thousands of features,
// long rays), and on multi-channel volumes (and their per-channel TF
// edits); errors; the CLI.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <random>
#include <nlohmann/json.hpp>
#include <thread>

#include "kdskip/front.hpp"
#include "kdskip/gl.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "render_cases.hpp"
#include "test_util.hpp"
#include "tools/png.hpp"

namespace kdskip {
namespace {

using testing::run_cli;

// One context for the whole binary, current on the main thread.
gl::HeadlessContext& context() {
    static gl::HeadlessContext ctx;
    return ctx;
}

class Gl : public testing::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        try {
            context().make_current();
        } catch (const Error& e) {
            FAIL() << "no headless OpenGL 4.3 context (the GL tests need Mesa's EGL and llvmpipe, "
                      "scripts/install-deps.sh): "
                   << e.what();
        }
    }
};

struct Totals {
    std::int64_t frames = 0, pixels = 0, off_pixels = 0;
    int worst = 0;
};

// Pixels whose channels differ by more than 2/255.
std::int64_t off_pixels(const Image& a, const Image& b, int& worst) {
    std::int64_t off = 0;
    for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
        int d = 0;
        for (int c = 0; c < 4; ++c) d = std::max(d, std::abs(int(a.rgba[i + c]) - int(b.rgba[i + c])));
        worst = std::max(worst, d);
        off += d > 2;
    }
    return off;
}

// The CPU's image (default skipping) against GL's in every mode (`gl`
// renders in a mode); the GL modes against GL none byte for byte.
void compare_images(const Image& reference, const std::function<Image(Skip, GlRenderStats&)>& gl,
                    const std::string& what, Totals& totals) {
    Image none;
    GlRenderStats none_stats;
    for (Skip s : kModes) {
        GlRenderStats stats;
        const Image img = gl(s, stats);
        ASSERT_EQ(img.rgba.size(), reference.rgba.size());
        if (s == Skip::None) {
            none = img;
            none_stats = stats;
            int worst = 0;
            const std::int64_t off = off_pixels(reference, img, worst);
            totals.off_pixels += off;
            totals.pixels += std::int64_t(img.rgba.size() / 4);
            totals.worst = std::max(totals.worst, worst);
            ++totals.frames;
            // Per image too: at most 0.1 % of the pixels, and at least one allowed.
            EXPECT_LE(off, std::max<std::int64_t>(1, std::int64_t(img.rgba.size() / 4) / 1000))
                << what << ": GL differs from the CPU by more than 2/255 in " << off << " pixels (worst " << worst << ")";
            continue;
        }
        std::size_t diff = 0;
        for (std::size_t i = 0; i < img.rgba.size(); i += 4)
            diff += !std::equal(&img.rgba[i], &img.rgba[i] + 4, &none.rgba[i]);
        EXPECT_EQ(diff, 0u) << what << ": GL " << skip_name(s) << " differs from GL none in " << diff << " pixels";
        EXPECT_EQ(stats.rays, none_stats.rays) << what << ": " << skip_name(s);
        EXPECT_LE(stats.samples, none_stats.samples) << what << ": " << skip_name(s);
    }
}

void compare_case(const Volume& v, const TransferFunction& tf, const Camera& cam, const RenderOptions& opt,
                  const TreeParams& params, const std::string& what, Totals& totals,
                  Sampling sampling = Sampling::Trilinear) {
    Renderer cpu(v, kDefaultSkip, 2, kDefaultBuilder, sampling);
    cpu.set_transfer_function(tf, params);
    compare_images(
        cpu.render(cam, opt),
        [&](Skip s, GlRenderStats& stats) {
            GlRenderer r(v, s, default_threads(), sampling);
            r.set_transfer_function(tf, params);
            return r.render(cam, opt, &stats);
        },
        what, totals);
}

// A multi-channel volume, each channel with its TF.
void set_channel_tfs(auto& renderer, const std::vector<TransferFunction>& tfs) {
    for (std::size_t c = 0; c < tfs.size(); ++c) renderer.set_transfer_function(int(c), tfs[c]);
}

void expect_close_overall(const Totals& t) {
    std::printf("GL vs CPU: %lld frames, %lld of %lld pixels off by more than 2/255, largest difference %d/255\n",
                (long long)t.frames, (long long)t.off_pixels, (long long)t.pixels, t.worst);
    EXPECT_GT(t.frames, 0);
    EXPECT_LE(t.off_pixels * 1000, t.pixels) << t.off_pixels << " of " << t.pixels << " pixels off by more than 2/255";
}

// The cases of test_render.cpp's image-equality tests, GL against the CPU.
Totals compare_cases(void (*cases)(const RenderCaseFn&)) {
    Totals totals;
    cases([&](const RenderCase& c) {
        compare_case(c.volume, c.tf, c.camera, c.options, c.params, c.what, totals, c.sampling);
    });
    return totals;
}

TEST_F(Gl, MatchesTheCpuOnProceduralVolumes) { expect_close_overall(compare_cases(procedural_cases)); }

TEST_F(Gl, MatchesTheCpuWithFineTreesAndOddSteps) { expect_close_overall(compare_cases(fine_tree_cases)); }

TEST_F(Gl, MatchesTheCpuOnLargeSparseVolumes) { expect_close_overall(compare_cases(large_sparse_cases)); }

TEST_F(Gl, MatchesTheCpuWithScreenSpaceBounds) { expect_close_overall(compare_cases(screen_space_bound_cases)); }

TEST_F(Gl, MatchesTheCpuOnRandomVolumesWithNaN) { expect_close_overall(compare_cases(random_volume_cases)); }

TEST_F(Gl, MatchesTheCpuOnLabelVolumes) { expect_close_overall(compare_cases(label_cases)); }

TEST_F(Gl, MatchesTheCpuOnMultiChannelVolumes) {
    Totals totals;
    channel_cases([&](const ChannelCase& c) {
        Renderer cpu(c.channels, kDefaultSkip, 2);
        set_channel_tfs(cpu, c.tfs);
        const Image reference = cpu.render(c.camera, c.options);
        std::size_t lit = 0;
        for (std::size_t i = 0; i < reference.rgba.size(); i += 4) lit += reference.rgba[i] || reference.rgba[i + 1];
        EXPECT_GT(lit * 20, reference.rgba.size() / 4) << c.what << ": the case renders something";
        compare_images(
            reference,
            [&](Skip s, GlRenderStats& stats) {
                GlRenderer r(c.channels, s);
                EXPECT_EQ(r.channels(), int(c.channels.size()));
                set_channel_tfs(r, c.tfs);
                return r.render(c.camera, c.options, &stats);
            },
            c.what, totals);
    });
    expect_close_overall(totals);
}

// A sequence of edits of one channel's TF (and value range), frames at the
// default step and another between them: after each, every GL mode's image
// is a fresh GL renderer's, byte for byte, and the CPU's within 2/255.
TEST_F(Gl, MultiChannelEditsEqualAFreshRenderer) {
    std::vector<Volume> channels;
    std::vector<TransferFunction> tfs;
    for (int c = 0; c < 3; ++c) {
        channels.push_back(channel_volume({26, 22, 19}, ScalarType::UInt8, std::uint32_t(5 + 11 * c)));
        tfs.push_back(channel_case_tf(0, 255, c, 0));
    }
    std::vector<std::unique_ptr<GlRenderer>> renderers;
    for (Skip s : kModes) {
        renderers.push_back(std::make_unique<GlRenderer>(channels, s));
        EXPECT_THROW(renderers.back()->render(Camera{}, RenderOptions{}), Error);  // no TF yet
        renderers.back()->set_transfer_function(0, tfs[0]);
        EXPECT_THROW(renderers.back()->render(Camera{}, RenderOptions{}), Error);  // channels 1 and 2 have none
        set_channel_tfs(*renderers.back(), tfs);
    }
    const Camera cam = view_camera(50, 25);
    const std::array<double, 2> range1{0, 300};  // channel 1's, set at edit 3
    Totals totals;
    for (int edit = 0; edit < 8; ++edit) {
        const int c = (edit * 2 + 1) % 3;
        const RenderOptions o = view_options(33, 29, edit % 2 ? 0.7 : 0.5, edit % 3 == 2);
        tfs[std::size_t(c)] = edit == 5 ? TransferFunction::alpha_range(300, 400)  // (nothing visible)
                                        : channel_case_tf(0, 255, c, edit + 1);
        for (auto& r : renderers) {
            r->render(cam, view_options(9, 7, 1.3));  // (a frame at another step before the edit)
            if (edit == 3) r->set_value_range(range1[0], range1[1], 1);
            r->set_transfer_function(c, tfs[std::size_t(c)]);
        }
        GlRenderer fresh(channels, Skip::Hybrid);
        if (edit >= 3) fresh.set_value_range(range1[0], range1[1], 1);
        set_channel_tfs(fresh, tfs);
        Renderer cpu(channels, kDefaultSkip, 2);
        if (edit >= 3) cpu.set_value_range(range1[0], range1[1], 1);
        set_channel_tfs(cpu, tfs);
        const Image expected = fresh.render(cam, o);
        const std::string what = "edit " + std::to_string(edit) + " of channel " + std::to_string(c);
        compare_images(
            cpu.render(cam, o),
            [&](Skip s, GlRenderStats& stats) {
                const Image img = renderers[std::size_t(s)]->render(cam, o, &stats);  // (kModes: in Skip's order)
                EXPECT_EQ(img.rgba, expected.rgba) << what << ", " << skip_name(s) << " against a fresh renderer";
                return img;
            },
            what, totals);
    }
    EXPECT_EQ(renderers[0]->value_range(1)[1], 300);
    EXPECT_THROW(renderers[0]->value_range(3), Error);
    EXPECT_THROW(renderers[0]->set_transfer_function(3, tfs[0]), Error);
    const std::vector<Volume> mismatched{channels[0], channel_volume({26, 22, 20}, ScalarType::UInt8, 1)};
    EXPECT_THROW(GlRenderer(mismatched, Skip::Hybrid), Error);
    expect_close_overall(totals);
}

TEST_F(Gl, MatchesTheCpuOnRealVolumes) {
    Totals totals;
    const int tested = real_volume_cases(
        [&](const RenderCase& c) { compare_case(c.volume, c.tf, c.camera, c.options, c.params, c.what, totals); });
    if (tested == 0) KDSKIP_SKIP_NO_DATA("no real volumes in " << testing::shared_data());
    expect_close_overall(totals);
}

// Hostile inputs, randomized but seeded: spacings from 1e-100 to 1e100
// (tiny, huge, anisotropic), float volumes with values near +-1e20, +-1e30,
// +-1e37 and the float maximum, denormals and mixes of those magnitudes,
// int32 values near +-1e9, float64 values whose structure float cannot hold,
// shading on and off, TFs of thousands of features (more than the
// 4096-entry table resolves) at small steps; each case in every GL mode
// against the CPU (compare_case: within 2/255 on 99.9 % of the pixels, the
// GL modes identical to GL none).
enum class Magnitude { Bytes, Unit, E20, E30, E37, Max, Denormal, Mixed, Int32, Fine64, Count };

const char* magnitude_name(Magnitude m) {
    constexpr const char* names[] = {"uint8",  "unit",  "1e20",  "1e30",     "1e37",
                                     "3.4e38", "denormal", "mixed", "int32 1e9", "float64 1e8"};
    return names[int(m)];
}

// sparse_blobs' smooth structure, as uint8 or as values (b - 128) * scale:
// neighbouring voxels differ by about the scale. Mixed: the blobs at 1e30,
// the background denormal or tiny, of random sign. Fine64: 1e8 + b - 128,
// multiples of 8 in float (the samples), every integer in double (the
// shading).
Volume extreme_volume(const Dims& d, Magnitude m, std::uint32_t seed) {
    const Volume bytes = procedural::sparse_blobs(d, 6, seed);
    if (m == Magnitude::Bytes) return bytes;
    const std::uint8_t* b = bytes.as<std::uint8_t>();
    if (m == Magnitude::Int32 || m == Magnitude::Fine64) {
        Volume v = Volume::zeros(d, m == Magnitude::Int32 ? ScalarType::Int32 : ScalarType::Float64);
        for (std::int64_t i = 0; i < v.voxel_count(); ++i) {
            const int x = int(b[i]) - 128;
            if (m == Magnitude::Int32) v.mutable_as<std::int32_t>()[i] = x * (1 << 23);
            else v.mutable_as<double>()[i] = 1e8 + x;
        }
        return v;
    }
    std::mt19937 rng(seed);
    Volume v = Volume::zeros(d, ScalarType::Float32);
    float* out = v.mutable_as<float>();
    const double scale = m == Magnitude::Unit ? 1.0 / 128 : m == Magnitude::E20 ? 1e20 / 128 : m == Magnitude::E30 ? 1e30 / 128
                         : m == Magnitude::E37 ? 1e37 / 128 : m == Magnitude::Max ? 3.4e38 / 128
                         : m == Magnitude::Denormal ? 1e-40 / 128 : 1e30 / 128;
    for (std::int64_t i = 0; i < v.voxel_count(); ++i) {
        if (m == Magnitude::Mixed && b[i] < 64) {
            const double tiny = std::ldexp(double(rng() % 1000), -int(130 + rng() % 30));  // 2^-159 .. 2^-120
            out[i] = float(rng() % 2 ? tiny : -tiny);
        } else {
            out[i] = float((int(b[i]) - 128) * scale);
        }
    }
    return v;
}

TEST_F(Gl, MatchesTheCpuOnExtremeInputs) {
    std::mt19937 rng(25);
    auto pick = [&](int n) { return int(rng() % unsigned(n)); };
    auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * double(rng()) / 4294967296.0; };
    constexpr double kSpacings[] = {1, 1e-20, 1e-37, 1e-100, 1e20, 1e37, 1e100};
    Totals totals;
    const int kinds = int(Magnitude::Count), cases = testing::quick() ? kinds : 2 * kinds;
    for (int i = 0; i < cases; ++i) {
        const Dims d{24 + pick(17), 24 + pick(17), 24 + pick(17)};
        const Magnitude m = Magnitude(i % kinds);
        Volume v = extreme_volume(d, m, std::uint32_t(100 + i));
        // Tiny or huge spacing, anisotropic up to 4x (more would take more
        // than 2^23 samples per ray at the small steps).
        const double s = kSpacings[pick(7)];
        auto axis = [&] { return s > 1 ? s / uniform(1, 4) : s * uniform(1, 4); };  // (within 1e-100..1e100)
        v.set_spacing({axis(), axis(), axis()});
        const auto range = value_range(v);
        ASSERT_TRUE(range);
        const double lo = (*range)[0], hi = (*range)[1];
        RenderOptions opt;
        opt.width = 20 + pick(9);
        opt.height = 20 + pick(9);
        opt.shading = (i / kinds + i % kinds / 2) % 2 == 1;  // (and shaded and not)
        TransferFunction tf;
        std::string tf_name;
        if ((i + i / kinds) % 2 == 0) {  // (each magnitude gets both kinds of TF)
            // Thousands of features: opacity alternating between 0 and up to
            // 1, at small steps.
            const int n = 2000 + pick(3001);
            std::vector<OpacityPoint> points;
            for (int p = 0; p < n; ++p)
                points.push_back({lo + (hi - lo) * (double(p) / (n - 1)), p % 2 ? uniform(0.2, 1) : 0.0});
            std::vector<ColorPoint> colors;
            for (int c = 0; c < 5; ++c) colors.push_back({lo + (hi - lo) * c / 4, uniform(0, 1), uniform(0, 1), uniform(0, 1)});
            tf = TransferFunction::from_points(points, colors);
            tf_name = std::to_string(n) + " points";
            opt.step = std::array{0.01, 0.02, 0.05}[std::size_t(pick(3))];
        } else {
            const auto tfs = test_tfs(lo, hi);
            const int t = pick(int(tfs.size()));
            tf = tfs[std::size_t(t)];
            tf_name = "test tf " + std::to_string(t);
            opt.step = std::array{0.01, 0.3, 1.0, 1.7}[std::size_t(pick(4))];
        }
        Camera cam;
        cam.azimuth = uniform(-180, 180);
        cam.elevation = uniform(-80, 80);
        cam.ortho = pick(3) == 0;
        char what[256];
        std::snprintf(what, sizeof what, "case %d: %lldx%lldx%lld %s, spacing %g, values %g..%g, %s, step %g%s", i,
                      (long long)d[0], (long long)d[1], (long long)d[2], magnitude_name(m), v.spacing()[0], lo, hi,
                      tf_name.c_str(), opt.step, opt.shading ? ", shaded" : "");
        Totals one;
        const auto start = std::chrono::steady_clock::now();
        compare_case(v, tf, cam, opt, kRenderTreeParams, what, one);
        std::printf("%s: %lld of %lld pixels off, worst %d/255 (%.1f s)\n", what, (long long)one.off_pixels,
                    (long long)one.pixels, one.worst, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        totals.frames += one.frames;
        totals.pixels += one.pixels;
        totals.off_pixels += one.off_pixels;
        totals.worst = std::max(totals.worst, one.worst);
    }
    expect_close_overall(totals);
}

// llvmpipe ends a shader invocation after 65535 iterations of all its loops
// together: a ray of 60,000 samples (600 voxels at step 0.01, a faint TF
// that never turns it opaque) would stop at about half (GlRenderer::render
// splits such frames into dispatches).
TEST_F(Gl, LongRaysKeepEverySample) {
    Volume v = Volume::zeros({600, 4, 4}, ScalarType::UInt8);
    std::uint8_t* x = v.mutable_as<std::uint8_t>();
    for (std::int64_t i = 0; i < v.voxel_count(); ++i) x[i] = std::uint8_t(100 + i % 7);
    const TransferFunction tf = TransferFunction::from_points({{0, 0.002}, {255, 0.002}});
    Camera along;  // from the -x end, a narrow view down the volume's length
    along.azimuth = 270;
    along.elevation = 0;
    along.distance = 1.05;
    along.fov = 0.25;
    RenderOptions opt;
    opt.width = 8;
    opt.height = 8;
    opt.step = 0.01;
    // Every ray passes all 600 voxels: 1 - 0.998^600 = 0.70 opaque (at half
    // the samples, 0.45).
    Renderer cpu(v, kDefaultSkip, 2);
    cpu.set_transfer_function(tf);
    const Image img = cpu.render(along, opt);
    for (std::size_t i = 0; i < img.rgba.size(); i += 4) ASSERT_NEAR(img.rgba[i], 0.70 * 255, 3) << "pixel " << i / 4;
    Totals totals;
    compare_case(v, tf, along, opt, kRenderTreeParams, "600 voxels at step 0.01", totals);
    expect_close_overall(totals);
}

// ... with four channels, shaded, each TF of 8 visible intervals (the most
// the shader scans one by one) whose last holds the values: a sample's
// loop iterations grow with the channels (200 voxels at step 0.025, 8000
// samples of four channels, 1 - 0.9985^(4 x 200) = 0.70 opaque; in one
// dispatch the rays stop short, 0.16 opaque).
TEST_F(Gl, LongRaysOfFourChannelsKeepEverySample) {
    std::vector<Volume> channels;
    for (int c = 0; c < 4; ++c) {
        Volume v = Volume::zeros({200, 4, 4}, ScalarType::UInt8);
        std::uint8_t* x = v.mutable_as<std::uint8_t>();
        for (std::int64_t i = 0; i < v.voxel_count(); ++i) x[i] = std::uint8_t(100 + (i + c) % 7);
        channels.push_back(std::move(v));
    }
    std::vector<OpacityPoint> points;
    for (int x = 10; x <= 70; x += 10) points.insert(points.end(), {{x - 2.0, 0}, {double(x), 0.0015}, {x + 2.0, 0}});
    points.insert(points.end(), {{85, 0}, {90, 0.0015}, {255, 0.0015}});
    const std::vector<TransferFunction> tfs(4, TransferFunction::from_points(points));
    Camera along;
    along.azimuth = 270;
    along.elevation = 0;
    along.distance = 1.05;
    along.fov = 0.25;
    RenderOptions opt = view_options(4, 4, 0.025, true);
    opt.transparent = true;  // (the opacity in alpha)
    Renderer cpu(channels, kDefaultSkip, 2);
    set_channel_tfs(cpu, tfs);
    const Image reference = cpu.render(along, opt);
    for (std::size_t i = 0; i < reference.rgba.size(); i += 4)
        ASSERT_NEAR(reference.rgba[i + 3], 0.70 * 255, 3) << "pixel " << i / 4;
    Totals totals;
    compare_images(
        reference,
        [&](Skip s, GlRenderStats& stats) {
            GlRenderer r(channels, s);
            set_channel_tfs(r, tfs);
            return r.render(along, opt, &stats);
        },
        "4 channels, 200 voxels at step 0.025, shaded", totals);
    expect_close_overall(totals);
}

TEST_F(Gl, SignedAndUnsignedIntegerTexturesKeepTheirValues) {
    // int8 / int16 / uint16: each its own integer texture format.
    for (const ScalarType type : {ScalarType::Int8, ScalarType::Int16, ScalarType::UInt16}) {
        const double lo = type == ScalarType::Int8 ? -100 : type == ScalarType::Int16 ? -20000 : 0;
        const double hi = type == ScalarType::Int8 ? 100 : type == ScalarType::Int16 ? 20000 : 60000;
        const Volume v = procedural::random({21, 18, 15}, type, 0.3, lo, hi, 0, 2, 0.0);
        Totals totals;
        RenderOptions opt;
        opt.width = 31;
        opt.height = 29;
        const auto tfs = test_tfs(lo, hi);
        compare_case(v, tfs[1], Camera{}, opt, kRenderTreeParams, std::string(scalar_name(type)), totals);
        expect_close_overall(totals);
    }
}

TEST_F(Gl, SkippingTakesFewerSamplesAndRendersSomething) {
    const Volume v = procedural::sparse_blobs({64, 64, 64}, 5, 3);
    RenderOptions opt;
    opt.width = 64;
    opt.height = 64;
    std::int64_t none_samples = 0;
    for (Skip s : kModes) {
        GlRenderer r(v, s);
        r.set_transfer_function(TransferFunction::alpha_range(120, 255));
        GlRenderStats stats;
        const Image img = r.render(Camera{}, opt, &stats);
        EXPECT_GT(stats.rays, 0);
        EXPECT_FALSE(stats.renderer.empty());
        EXPECT_GE(stats.frame_ms, 0);
        bool lit = false;
        for (std::size_t i = 0; i < img.rgba.size(); i += 4) lit |= img.rgba[i] != 0;
        EXPECT_TRUE(lit) << skip_name(s);
        if (s == Skip::None) none_samples = stats.samples;
        else EXPECT_LT(stats.samples * 2, none_samples) << skip_name(s);
    }
}

TEST_F(Gl, RenderersOfOneContextDoNotDisturbEachOther) {
    // They share the context's compiled program: each frame sets all of it.
    const Volume v = procedural::sparse_blobs({32, 30, 28}, 6, 4);
    RenderOptions opt;
    opt.width = 40;
    opt.height = 36;
    GlRenderer a(v, Skip::Hybrid);
    a.set_transfer_function(TransferFunction::alpha_range(60, 255));
    const Image first = a.render(Camera{}, opt);
    GlRenderer b(v, Skip::KdTree);
    b.set_transfer_function(TransferFunction::alpha_range(200, 255));
    const Image other = b.render(Camera{}, opt);
    EXPECT_NE(other.rgba, first.rgba);
    EXPECT_EQ(a.render(Camera{}, opt).rgba, first.rgba);
}

TEST_F(Gl, ClearErrors) {
    const Volume v = procedural::sparse_blobs({16, 16, 16}, 2, 1);
    GlRenderer r(v, Skip::Hybrid);
    EXPECT_THROW(r.render(Camera{}, RenderOptions{}), Error);  // no TF yet
    r.set_transfer_function(TransferFunction::alpha_range(100, 255));
    RenderOptions bad;
    bad.step = 0;
    EXPECT_THROW(r.render(Camera{}, bad), Error);
    // Wider than any 3-D texture llvmpipe (and most GPUs) allow.
    const Volume wide = procedural::sparse_blobs({20000, 2, 2}, 1, 1);
    try {
        GlRenderer too_wide(wide, Skip::None);
        ADD_FAILURE() << "a 20000-voxel-wide volume fitted a 3-D texture";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("GL_MAX_3D_TEXTURE_SIZE"), std::string::npos) << e.what();
    }
    // No context current on another thread.
    std::thread t([&] {
        try {
            GlRenderer none(v, Skip::None);
            ADD_FAILURE() << "a GL renderer without a current context";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("current OpenGL"), std::string::npos) << e.what();
        }
    });
    t.join();
}

TEST_F(Gl, CliRendersAndReportsTheDevice) {
    const std::string vol = blobs({40, 36, 30}, 6, 2);
    const std::string png = (dir_ / "gl.png").string();
    const auto r = run_cli("render " + vol + " --alpha-range 100:255 --size 64x48 --device gl --json --out " + png);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["device"], "gl");
    EXPECT_FALSE(j["gl_renderer"].get<std::string>().empty());
    EXPECT_GE(j["gpu_frame_ms"].get<double>(), 0);
    EXPECT_GE(j["volume_upload_ms"].get<double>(), 0);
    EXPECT_TRUE(std::filesystem::exists(png));
    const auto boxes = run_cli("render " + vol + " --alpha-range 100:255 --size 64x48 --device gl --skip kdtree "
                               "--draw-boxes --shading --transparent --out " + (dir_ / "b.png").string());
    EXPECT_EQ(boxes.status, 0) << boxes.err;
    const auto devices = run_cli("info --devices");
    EXPECT_EQ(devices.status, 0) << devices.err;
    EXPECT_NE(devices.out.find("OpenGL"), std::string::npos) << devices.out;
    // One display kind on request; a bad request is one error line.
    setenv("KDSKIP_EGL_PLATFORM", "surfaceless", 1);
    const auto surfaceless = run_cli("render " + vol + " --alpha-range 100:255 --size 16x16 --device gl --json --force --out " + png);
    setenv("KDSKIP_EGL_PLATFORM", "nowhere", 1);
    const auto nowhere = run_cli("render " + vol + " --alpha-range 100:255 --size 16x16 --device gl --force --out " + png);
    unsetenv("KDSKIP_EGL_PLATFORM");
    ASSERT_EQ(surfaceless.status, 0) << surfaceless.err;
    EXPECT_EQ(nlohmann::json::parse(surfaceless.out)["gl_platform"], "surfaceless");
    EXPECT_EQ(nowhere.status, 2);
    EXPECT_EQ(nowhere.err.rfind("kdskip: error: KDSKIP_EGL_PLATFORM", 0), 0u) << nowhere.err;
    const auto bad = run_cli("render " + vol + " --alpha-range 100:255 --device vulkan --out " + png + "2.png");
    EXPECT_EQ(bad.status, 2);
    const auto builder = run_cli("render " + vol + " --alpha-range 100:255 --device gl --builder ser --out " + png + "3.png");
    EXPECT_EQ(builder.status, 2);
    EXPECT_NE(builder.err.find("kdskip: error:"), std::string::npos) << builder.err;
}

// The front's device gl: the GL renderer's image, its CPU part on the
// threads asked for (and reported), and the process's own headless context
// made current only around its calls.
TEST_F(Gl, FrontRendersWithTheThreadsAskedFor) {
    const Volume v = procedural::sparse_blobs({40, 36, 30}, 6, 2);
    const TransferFunction tf = TransferFunction::alpha_range(100, 255);
    RenderOptions o;
    o.width = 40;
    o.height = 32;
    for (int threads : {1, 2}) {
        RendererConfig config;
        config.device = Device::Gl;
        config.threads = threads;
        const auto front = make_renderer(v, config);
        front->set_transfer_function(tf);
        EXPECT_EQ(front->threads(), threads);
        EXPECT_FALSE(front->gl_details().renderer.empty());
        const Image a = front->render(Camera{}, o);
        // The test's own context is current again after each call.
        GlRenderer direct(v, kDefaultSkip, threads);
        EXPECT_EQ(direct.threads(), threads);
        direct.set_transfer_function(tf);
        EXPECT_EQ(a.rgba, direct.render(Camera{}, o).rgba);
        EXPECT_THROW(front->render_brick(Camera{}, o, Brick{}), Error);
    }
    const std::string vol = blobs({40, 36, 30}, 6, 2);
    const auto r = run_cli("render " + vol + " --alpha-range 100:255 --size 32x24 --device gl --threads 1 --json --out " +
                           (dir_ / "t1.png").string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["device"], "gl");
    EXPECT_EQ(j["threads"], 1);
    EXPECT_EQ(j["builder"], "fast");
}

// What a channel costs on this driver (docs/rendering.md, "GPU"): 1 to 4
// channels of 128^3 uint8 blobs, hybrid, 256x256, the median of 5 frames'
// dispatch_ms per sample taken, each frame within 2/255 of the CPU's. A
// measurement, not a test (a minute on llvmpipe):
//   build/tests/kdskip_gl_tests --gtest_also_run_disabled_tests --gtest_filter=Gl.DISABLED_ChannelCost
TEST_F(Gl, DISABLED_ChannelCost) {
    std::vector<Volume> all;
    std::vector<TransferFunction> tfs;
    for (int c = 0; c < kMaxChannels; ++c) {
        all.push_back(channel_volume({128, 128, 128}, ScalarType::UInt8, std::uint32_t(17 + 7 * c)));
        tfs.push_back(channel_case_tf(0, 255, c, kMaxChannels));
    }
    const RenderOptions o = view_options(256, 256);
    for (int count = 1; count <= kMaxChannels; ++count) {
        const std::vector<Volume> channels(all.begin(), all.begin() + count);
        GlRenderer r(channels);
        set_channel_tfs(r, std::vector<TransferFunction>(tfs.begin(), tfs.begin() + count));
        std::vector<double> ms;
        GlRenderStats stats;
        Image img;
        for (int i = 0; i < 5; ++i) {
            img = r.render(Camera{}, o, &stats);
            ms.push_back(stats.dispatch_ms);
        }
        std::sort(ms.begin(), ms.end());
        Renderer cpu(channels, kDefaultSkip, 2);
        set_channel_tfs(cpu, std::vector<TransferFunction>(tfs.begin(), tfs.begin() + count));
        int worst = 0;
        EXPECT_LE(off_pixels(cpu.render(Camera{}, o), img, worst), std::int64_t(img.rgba.size() / 4) / 1000) << count;
        std::printf("%d channel%s: %.0f ms, %lld samples, %.2f us a sample\n", count, count > 1 ? "s" : "", ms[2],
                    (long long)stats.samples, ms[2] * 1e3 / double(std::max<std::int64_t>(1, stats.samples)));
    }
}

// The front's device gl takes multi-channel volumes: the GL renderer's image.
TEST_F(Gl, FrontRendersMultiChannelVolumes) {
    std::vector<Volume> channels;
    std::vector<TransferFunction> tfs;
    for (int c = 0; c < 2; ++c) {
        channels.push_back(channel_volume({24, 20, 18}, ScalarType::UInt16, std::uint32_t(3 + c)));
        tfs.push_back(channel_case_tf(0, 65535, c, 1));
    }
    RendererConfig config;
    config.device = Device::Gl;
    const auto front = make_renderer(channels, config);
    EXPECT_EQ(front->channels(), 2);
    set_channel_tfs(*front, tfs);
    EXPECT_EQ(front->value_range(1), value_range(channels[1]).value());
    EXPECT_THROW(front->value_range(2), Error);
    const RenderOptions o = view_options(30, 26);
    const Image a = front->render(Camera{}, o);
    GlRenderer direct(channels);
    set_channel_tfs(direct, tfs);
    EXPECT_EQ(a.rgba, direct.render(Camera{}, o).rgba);
    // The CLI's --channel FILE on gl: the CPU's image within 2/255.
    std::string files[2];
    for (int c = 0; c < 2; ++c) {
        const auto folder = dir_ / ("channel" + std::to_string(c));
        std::filesystem::create_directories(folder);
        files[c] = (folder / "ch_24x20x18_uint16.raw").string();
        save_raw(channels[std::size_t(c)], files[c]);
    }
    png::Pixels images[2];
    for (const char* device : {"cpu", "gl"}) {
        const auto out = dir_ / (std::string(device) + ".png");
        const auto r = run_cli("render " + files[0] + " --channel " + files[1] +
                               " --alpha-range 8000:65535 --alpha-range 12000:65535 --size 30x26 --device " + device +
                               " --json --out " + out.string());
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(nlohmann::json::parse(r.out)["channels"], 2) << device;
        images[device[0] == 'g'] = png::read_png(out);
    }
    int worst = 0;
    EXPECT_LE(off_pixels(Image{30, 26, images[0].rgba}, Image{30, 26, images[1].rgba}, worst), 1);
    std::size_t lit = 0;
    for (std::size_t i = 0; i < images[1].rgba.size(); i += 4) lit += images[1].rgba[i] || images[1].rgba[i + 1];
    EXPECT_GT(lit, 30u);  // (the blobs are sparse: about 60 of 780)
}

}  // namespace
}  // namespace kdskip
