// SPDX-License-Identifier: Apache-2.0
// Label volumes (nearest sampling, Mode::Label skipping): no phantom shells
// between touching labels, images equal to a plain per-voxel reference ray
// caster written here, every skip mode byte-identical to none, and the
// structures following every toggle.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <random>

#include "kdskip/render.hpp"
#include "render/view.hpp"
#include "render_cases.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

// The plain reference: the nearest voxel's id looked up in the TF.
Image reference_render(const Volume& v, const TransferFunction& tf, const Camera& cam, const RenderOptions& o) {
    const Dims& d = v.dims();
    return reference_image(d, v.spacing(), cam, o, [&](const std::array<double, 3>& p) {
        std::int64_t idx[3];
        for (std::size_t a = 0; a < 3; ++a) idx[a] = std::clamp<std::int64_t>(std::int64_t(std::floor(p[a] + 0.5)), 0, d[a] - 1);
        const double id = v.value(idx[0], idx[1], idx[2]);
        return ReferenceSample{1 - std::pow(1 - tf.alpha(id), o.step), tf.color(id)};
    });
}

Image render(const Volume& v, const TransferFunction& tf, Skip skip, const Camera& cam, const RenderOptions& o,
             RenderStats* stats = nullptr) {
    Renderer r(v, skip, 2, kDefaultBuilder, Sampling::Nearest);
    r.set_transfer_function(tf);
    return r.render(cam, o, stats);
}

// Labels 1 and 3 touch along a plane; 2 lies apart. Shown: only 2.
Volume touching_labels() {
    return label_volume<std::uint8_t>({40, 36, 32}, [](std::int64_t x, std::int64_t y, std::int64_t z) {
        if (std::hypot(double(x) - 32, double(y) - 28, double(z) - 24) < 4) return 2;
        if (x >= 4 && x < 28 && y >= 4 && y < 28 && z >= 4 && z < 24) return x < 16 ? 1 : 3;
        return 0;
    });
}

TEST(RenderLabels, NoPhantomShellBetweenTouchingLabels) {
    const Volume v = touching_labels();
    const Camera cam = view_camera(0, 0);  // along +y: the 1|3 plane edge-on
    const RenderOptions o = view_options(96, 96);
    // 2 shown in pure green: no pixel may have red or blue, none may light
    // where the 1|3 plane projects and 2 does not.
    const TransferFunction only2 = label_tf({{2, {{0, 1, 0}, 1}}});
    for (Skip s : kModes) {
        const Image img = render(v, only2, s, cam, o);
        std::size_t lit = 0;
        for (std::size_t i = 0; i < img.rgba.size(); i += 4) {
            EXPECT_EQ(img.rgba[i], 0) << skip_name(s);
            EXPECT_EQ(img.rgba[i + 2], 0) << skip_name(s);
            lit += img.rgba[i + 1] > 0;
        }
        EXPECT_GT(lit, 0u) << "label 2 itself must show";
        EXPECT_EQ(pixels_off(img, reference_render(v, only2, cam, o), 0), 0u);
    }
    // Without label 2's blob, nothing at all shows under nearest sampling,
    // while trilinear interpolation between 1 and 3 passes through 2: the
    // shell this mode exists to avoid.
    const Volume no2 = label_volume<std::uint8_t>({40, 36, 32}, [&](std::int64_t x, std::int64_t y, std::int64_t z) {
        const double id = v.value(x, y, z);
        return id == 2 ? 0 : int(id);
    });
    EXPECT_EQ(lit_pixels(render(no2, only2, Skip::Hybrid, cam, o)), 0u);
    Renderer trilinear(no2, Skip::Hybrid, 2);
    trilinear.set_transfer_function(only2);
    EXPECT_GT(lit_pixels(trilinear.render(cam, o)), 0u) << "the trilinear shell should appear (test premise)";
}

template <class T>
void check_against_reference(std::uint32_t seed) {
    std::mt19937 rng(seed);
    const Dims d{23, 19, 17};
    const Volume v = random_labels<T>(rng, d, 9);
    std::map<std::int64_t, Shown> shown;
    std::uniform_real_distribution<double> u(0, 1);
    for (int id = 1; id <= 9; ++id)
        if (u(rng) < 0.5) shown[id] = {{u(rng), u(rng), u(rng)}, 0.05 + 0.9 * u(rng)};
    const TransferFunction tf = label_tf(shown);
    const Camera cam = view_camera(360 * u(rng), 170 * u(rng) - 85);
    const RenderOptions o = view_options(64, 48, 0.3 + u(rng));
    const Image want = reference_render(v, tf, cam, o);
    std::vector<Image> got;
    for (Skip s : kModes) got.push_back(render(v, tf, s, cam, o));
    // The reference's positions are doubles, the renderer's floats: a sample
    // within a float rounding of a voxel boundary may pick the neighbour. So
    // a few pixels may differ; the rest within 2/255.
    EXPECT_LE(pixels_off(got[0], want, 2), std::size_t(o.width * o.height) / 100)
        << scalar_name(scalar_type_of<T>()) << " seed " << seed;
    for (std::size_t m = 1; m < got.size(); ++m)
        EXPECT_EQ(got[m].rgba, got[0].rgba) << skip_name(kModes[m]) << " differs from none, "
                                            << scalar_name(scalar_type_of<T>()) << " seed " << seed;
}

TEST(RenderLabels, EqualsThePlainReferenceAndEveryModeEqualsNone) {
    for (std::uint32_t seed = 1; seed <= 4; ++seed) {
        check_against_reference<std::uint8_t>(seed);
        check_against_reference<std::int8_t>(seed + 10);
        check_against_reference<std::uint16_t>(seed + 20);
        check_against_reference<std::int16_t>(seed + 30);
        check_against_reference<std::int32_t>(seed + 40);
    }
}

TEST(RenderLabels, LargeIdsAreExact) {
    // int32 ids beyond float's 2^24 integers: 20000001 and 20000002 must stay
    // apart (a float would merge them).
    const Volume v = label_volume<std::int32_t>({12, 12, 12}, [](std::int64_t x, std::int64_t, std::int64_t) {
        return 20000000 + (x < 6 ? 1 : 2);
    });
    const TransferFunction tf = label_tf({{20000002, {{1, 0, 0}, 1}}});
    const Camera cam = view_camera(0, 0);
    const RenderOptions o = view_options(32, 32);
    const Image img = render(v, tf, Skip::None, cam, o);
    EXPECT_EQ(pixels_off(img, reference_render(v, tf, cam, o), 2), 0u);
    EXPECT_EQ(render(v, tf, Skip::Hybrid, cam, o).rgba, img.rgba);
    // The left half (id ...001) is hidden: the image's left columns are dark.
    std::size_t left = 0, right = 0;
    for (int y = 0; y < o.height; ++y)
        for (int x = 0; x < o.width; ++x) (x < o.width / 2 ? left : right) += img.rgba[std::size_t(y * o.width + x) * 4] > 0;
    EXPECT_GT(right, 0u);
    EXPECT_LT(left, right / 4);
}

TEST(RenderLabels, StructuresFollowEveryToggle) {
    std::mt19937 rng(7);
    const Volume v = random_labels<std::uint16_t>(rng, {30, 26, 22}, 12);
    const Camera cam = view_camera(40, 25);
    const RenderOptions o = view_options(56, 56, 0.5, true);
    std::map<std::int64_t, Shown> shown;
    std::vector<std::unique_ptr<Renderer>> renderers;
    for (Skip s : kModes) renderers.push_back(std::make_unique<Renderer>(v, s, 2, kDefaultBuilder, Sampling::Nearest));
    for (int step = 0; step < 12; ++step) {
        const std::int64_t id = 1 + std::int64_t(rng() % 12);
        if (shown.count(id))
            shown.erase(id);
        else
            shown[id] = {{0.2 + 0.06 * double(id), 0.9 - 0.05 * double(id), 0.5}, 0.7};
        const TransferFunction tf = label_tf(shown);
        std::vector<Image> imgs;
        for (auto& r : renderers) {
            r->set_transfer_function(tf);
            imgs.push_back(r->render(cam, o));
        }
        // A fresh renderer with this TF: the toggled structures are the same.
        Renderer fresh(v, Skip::Hybrid, 2, kDefaultBuilder, Sampling::Nearest);
        fresh.set_transfer_function(tf);
        EXPECT_EQ(fresh.render(cam, o).rgba, imgs[0].rgba) << "step " << step;
        for (std::size_t m = 1; m < imgs.size(); ++m)
            EXPECT_EQ(imgs[m].rgba, imgs[0].rgba) << skip_name(kModes[m]) << " step " << step;
        EXPECT_EQ(renderers[1]->tree().occupied, fresh.tree().occupied) << "step " << step;
    }
}

TEST(RenderLabels, RefusesWhatItCannotSampleExactly) {
    const Volume f = Volume::zeros({4, 4, 4}, ScalarType::Float32);
    EXPECT_THROW(Renderer(f, Skip::Hybrid, 1, kDefaultBuilder, Sampling::Nearest), Error);
    const Volume wide = label_volume<std::int32_t>({4, 4, 4}, [](std::int64_t x, std::int64_t, std::int64_t) {
        return x == 0 ? -20000000 : 20000000;
    });
    try {
        Renderer r(wide, Skip::Hybrid, 1, kDefaultBuilder, Sampling::Nearest);
        FAIL() << "ids spanning 4e7 values were accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("span more than"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace kdskip
