// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "kdskip/error.hpp"
#include "kdskip/transfer_function.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

// to_paraview writes what parse_paraview reads back: the same points and
// colours (exact doubles), hence the same visible set; an alpha range as
// step points that make the same values visible.
TEST(TransferFunction, ParaviewPresetRoundTrips) {
    const auto tf = TransferFunction::from_points({{0.1, 0}, {40.25, 0.3}, {40.25, 0.7}, {1e-3 + 200, 1.0 / 3}},
                                                  {{0, 0.2, 0.4, 0.6}, {255, 1, 0.5, 1.0 / 7}});
    const auto back = TransferFunction::parse_paraview(tf.to_paraview());
    ASSERT_EQ(back.opacity_points().size(), tf.opacity_points().size());
    for (std::size_t i = 0; i < tf.opacity_points().size(); ++i) {
        EXPECT_EQ(back.opacity_points()[i].x, tf.opacity_points()[i].x);
        EXPECT_EQ(back.opacity_points()[i].alpha, tf.opacity_points()[i].alpha);
    }
    ASSERT_EQ(back.color_points().size(), 2u);
    EXPECT_EQ(back.color_points()[1].b, 1.0 / 7);
    EXPECT_EQ(back.visible_set_hash(), tf.visible_set_hash());
    const auto range = TransferFunction::alpha_range(40, 255);
    const auto stepped = TransferFunction::parse_paraview(range.to_paraview());
    // (The same values visible: [40, 255] becomes [40, next double after 255).)
    for (double v : {39.0, 39.999, 40.0, 100.0, 255.0, 255.001})
        EXPECT_EQ(stepped.visible_at(v), range.visible_at(v)) << v;
    EXPECT_THROW((void)TransferFunction::alpha_range(0, std::numeric_limits<double>::infinity()).to_paraview(), Error);
}

TEST(TransferFunction, InterpolatesAndClamps) {
    auto tf = TransferFunction::from_points({{10, 0.2}, {0, 0}, {20, 0.6}});
    EXPECT_DOUBLE_EQ(tf.alpha(-5), 0);
    EXPECT_DOUBLE_EQ(tf.alpha(0), 0);
    EXPECT_DOUBLE_EQ(tf.alpha(5), 0.1);
    EXPECT_DOUBLE_EQ(tf.alpha(15), 0.4);
    EXPECT_DOUBLE_EQ(tf.alpha(25), 0.6);
    EXPECT_DOUBLE_EQ(tf.alpha(NAN), 0);
    auto clamped = TransferFunction::from_points({{0, -1}, {1, 3}});
    EXPECT_DOUBLE_EQ(clamped.alpha(0), 0);
    EXPECT_DOUBLE_EQ(clamped.alpha(2), 1);
}

TEST(TransferFunction, VisibleSetIsExact) {
    auto tf = TransferFunction::from_points({{0, 0}, {10, 1}, {20, 0}, {30, 0}, {30, 1}, {40, 1}});
    // (0, 20) and [30, +inf).
    ASSERT_EQ(tf.visible().size(), 2u);
    EXPECT_FALSE(tf.visible_at(0));
    EXPECT_TRUE(tf.visible_at(0.001));
    EXPECT_TRUE(tf.visible_at(19.999));
    EXPECT_FALSE(tf.visible_at(20));
    EXPECT_FALSE(tf.visible_at(29.999));
    EXPECT_TRUE(tf.visible_at(30));  // the last point at a repeated x wins
    EXPECT_TRUE(tf.visible_at(1e9));
    EXPECT_FALSE(tf.visible_in(-5, 0));
    EXPECT_TRUE(tf.visible_in(-5, 0.5));
    EXPECT_FALSE(tf.visible_in(20, 29));
    EXPECT_TRUE(tf.visible_in(20, 30));
    EXPECT_FALSE(tf.visible_in(NAN, 3));
    EXPECT_FALSE(tf.visible_in(5, 4));
}

TEST(TransferFunction, AlphaRangeIsClosed) {
    auto tf = TransferFunction::alpha_range(40, 255);
    EXPECT_DOUBLE_EQ(tf.alpha(39.99), 0);
    EXPECT_DOUBLE_EQ(tf.alpha(40), 1);
    EXPECT_DOUBLE_EQ(tf.alpha(255), 1);
    EXPECT_DOUBLE_EQ(tf.alpha(255.01), 0);
    EXPECT_TRUE(tf.visible_in(0, 40));
    EXPECT_FALSE(tf.visible_in(0, 39.5));
    EXPECT_THROW(TransferFunction::alpha_range(3, 2), Error);
}

// visible_in (interval arithmetic) against alpha() itself: alpha is linear
// between breakpoints, so it is positive somewhere in [a, b] iff it is at a,
// at b, at a breakpoint inside or at the middle of a piece inside.
TEST(TransferFunction, VisibleInAgreesWithAlpha) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(0, 1);
    for (int c = 0; c < 5000; ++c) {
        auto tf = testing::random_tf(rng, 0, 20);
        double a = u(rng) < 0.5 ? std::round(u(rng) * 24 - 2) : u(rng) * 24 - 2;
        double b = u(rng) < 0.2 ? a : a + u(rng) * 6;
        std::vector<double> s{a, b};
        for (double x : tf.breakpoints())
            if (x >= a && x <= b) s.push_back(x);
        std::sort(s.begin(), s.end());
        bool positive = false;
        for (std::size_t i = 0; i < s.size(); ++i) {
            positive = positive || tf.alpha(s[i]) > 0;
            if (i + 1 < s.size()) positive = positive || tf.alpha(0.5 * (s[i] + s[i + 1])) > 0;
        }
        EXPECT_EQ(tf.visible_in(a, b), positive) << "case " << c << " [" << a << ", " << b << "]";
        EXPECT_EQ(tf.visible_at(a), tf.alpha(a) > 0) << "case " << c << " at " << a;
    }
}

TEST(TransferFunction, ColorsInterpolate) {
    auto tf = TransferFunction::from_points({{0, 1}}, {{0, 0, 0, 0}, {10, 1, 0.5, 0}});
    auto c = tf.color(5);
    EXPECT_DOUBLE_EQ(c[0], 0.5);
    EXPECT_DOUBLE_EQ(c[1], 0.25);
    EXPECT_DOUBLE_EQ(tf.color(20)[0], 1);
}

TEST(ParaView, ParsesFirstOrNamedPreset) {
    const char* json = R"([
      {"Name": "first", "Points": [0, 0, 0.5, 0, 100, 1, 0.5, 0], "RGBPoints": [0, 1, 0, 0, 100, 0, 0, 1]},
      {"Name": "second", "Points": [50, 0, 0.5, 0, 60, 0.5, 0.5, 0]}
    ])";
    auto a = TransferFunction::parse_paraview(json);
    EXPECT_EQ(a.name(), "first");
    EXPECT_DOUBLE_EQ(a.alpha(50), 0.5);
    EXPECT_DOUBLE_EQ(a.color(50)[2], 0.5);
    auto b = TransferFunction::parse_paraview(json, std::string("second"));
    EXPECT_DOUBLE_EQ(b.alpha(55), 0.25);
    EXPECT_FALSE(b.visible_at(50));
    auto single = TransferFunction::parse_paraview(R"({"Points": [0, 1, 0.5, 0]})");
    EXPECT_DOUBLE_EQ(single.alpha(-3), 1);
}

TEST(ParaView, RejectsBadInputClearly) {
    auto expect_error = [](const char* json, const char* word) {
        try {
            TransferFunction::parse_paraview(json, {}, "tf.json");
            ADD_FAILURE() << "no error for " << json;
        } catch (const Error& e) {
            std::string what = e.what();
            EXPECT_NE(what.find("tf.json"), std::string::npos) << what;
            EXPECT_NE(what.find(word), std::string::npos) << what;
            EXPECT_EQ(what.find('\n'), std::string::npos) << what;
        }
    };
    expect_error("", "malformed");
    expect_error("[{\"Points\": [0, 1, 0.5", "malformed");
    expect_error("[]", "no presets");
    expect_error("42", "expected an array");
    expect_error("[{\"Points\": [0, 1, 0.5]}]", "multiple of 4");
    expect_error("[{\"Points\": [0, 1, 0.3, 0]}]", "midpoint");
    expect_error("[{\"Points\": [0, \"a\", 0.5, 0]}]", "non-number");
    expect_error("[{\"RGBPoints\": [0, 1, 1, 1]}]", "no opacity");
    expect_error("[{\"Points\": 3}]", "not an array");
    expect_error("[7]", "not a JSON object");
    EXPECT_THROW(TransferFunction::parse_paraview("[{\"Name\": \"a\", \"Points\": [0, 1, 0.5, 0]}]", std::string("b")),
                 Error);
}

// Issue 12: a NUL byte ended nlohmann's input, so a preset followed by NUL
// and garbage was accepted; and "[[[[..." megabytes long built a DOM of
// millions of arrays (gigabytes, seconds) before its error.
TEST(ParaView, RefusesTrailingBytesAfterANulAndDeepNesting) {
    const std::string preset = "[{\"Points\": [0, 1, 0.5, 0]}]";
    EXPECT_NO_THROW(TransferFunction::parse_paraview(preset + " \n\t"));
    for (const std::string& tail : {std::string("\0garbage", 8), std::string("\0", 1), std::string(" x")}) {
        try {
            TransferFunction::parse_paraview(preset + tail, {}, "tf.json");
            ADD_FAILURE() << "trailing bytes accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::Format);
            EXPECT_NE(std::string(e.what()).find("tf.json: malformed JSON"), std::string::npos) << e.what();
        }
    }
    // 64 levels parse; deeper is refused as soon as it is met, whatever follows.
    const auto nested = [](int depth) { return std::string(std::size_t(depth), '[') + std::string(std::size_t(depth), ']'); };
    try {
        TransferFunction::parse_paraview(nested(64), {}, "tf.json");
        ADD_FAILURE() << "64 nested empty arrays are not a preset";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("a preset is not a JSON object"), std::string::npos) << e.what();
    }
    for (int depth : {65, 1 << 20}) {
        try {
            TransferFunction::parse_paraview(std::string(std::size_t(depth), '['), {}, "tf.json");
            ADD_FAILURE() << depth << " levels accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("nested deeper than 64 levels"), std::string::npos) << e.what();
        }
    }
    EXPECT_THROW(TransferFunction::parse_paraview("[{\"Points\": [0, 1, 0.5, 0], \"x\": " + nested(70) + "}]"), Error);
}

// Presets as ParaView writes them: a list of objects with Name, ColorSpace,
// RGBPoints (x, r, g, b), NanColor, and for those with opacity Points
// (x, alpha, midpoint, sharpness); built-in colour maps have their points in
// [0, 1] (Remoting/Views/ColorMaps.json), saved ones the data's values.
constexpr const char* kParaViewPresets = R"([
  {"ColorSpace": "Diverging", "Name": "Cool to Warm", "NanColor": [1, 1, 0], "DefaultMap": true,
   "RGBPoints": [0, 0.23137254902, 0.298039215686, 0.752941176471, 0.5, 0.865, 0.865, 0.865,
                 1, 0.705882352941, 0.0156862745098, 0.149019607843]},
  {"ColorSpace": "RGB", "Name": "Bone", "NanColor": [1, 0, 0],
   "Points": [0, 0, 0.5, 0, 0.4, 0, 0.5, 0, 1, 0.8, 0.5, 0],
   "RGBPoints": [0, 0, 0, 0, 0.5, 0.5, 0.5, 0.6, 1, 1, 1, 1]},
  {"ColorSpace": "Lab", "Name": "saved-ct", "NanColor": [0.25, 0, 0],
   "Points": [-1000, 0, 0.5, 0, 200, 0, 0.5, 0, 3000, 1, 0.5, 0],
   "RGBPoints": [-1000, 0, 0, 0, 3000, 1, 1, 1]}
])";

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no error";
    return {};
}

TEST(ParaView, PresetNamesIgnoreCaseAndErrorsListThePresets) {
    const auto bone = TransferFunction::parse_paraview(kParaViewPresets, std::string("bone"), "p.json");
    EXPECT_EQ(bone.name(), "Bone");
    EXPECT_EQ(TransferFunction::parse_paraview(kParaViewPresets, std::string("SAVED-CT")).name(), "saved-ct");
    const std::string listed = R"(presets in p.json: "Cool to Warm" (colour only), "Bone" (opacity), "saved-ct" (opacity))";
    const std::string missing =
        error_of([] { TransferFunction::parse_paraview(kParaViewPresets, std::string("Bones"), "p.json"); });
    EXPECT_NE(missing.find(R"(no preset named "Bones")"), std::string::npos) << missing;
    EXPECT_NE(missing.find(listed), std::string::npos) << missing;
    // The first preset is a colour map without opacity: the error says so and what else there is.
    const std::string colour_only = error_of([] { TransferFunction::parse_paraview(kParaViewPresets, {}, "p.json"); });
    EXPECT_NE(colour_only.find(R"(preset "Cool to Warm" has no opacity "Points")"), std::string::npos) << colour_only;
    EXPECT_NE(colour_only.find(listed), std::string::npos) << colour_only;
    const std::string spaced = error_of([] {
        TransferFunction::parse_paraview(R"([{"Name": "A", "Points": [0, 1, 0.5, 0]}, {"Name": "a", "Points": [0, 1, 0.5, 0]}])",
                                         std::string("A "), "t.json");
    });
    EXPECT_NE(spaced.find("no preset named"), std::string::npos) << spaced;
    const std::string ambiguous = error_of([] {
        TransferFunction::parse_paraview(R"([{"Name": "Ab", "Points": [0, 1, 0.5, 0]}, {"Name": "aB", "Points": [0, 1, 0.5, 0]}])",
                                         std::string("ab"), "t.json");
    });
    EXPECT_NE(ambiguous.find("ignoring case"), std::string::npos) << ambiguous;
    // An exact name wins over a case-folded one.
    EXPECT_EQ(TransferFunction::parse_paraview(R"([{"Name": "ab", "Points": [0, 1, 0.5, 0]}, {"Name": "aB", "Points": [0, 1, 0.5, 0]}])",
                                               std::string("aB"))
                  .name(),
              "aB");
}

TEST(TfRange, ParsesItsFourForms) {
    EXPECT_EQ(TfRange::parse("auto").kind, TfRange::Kind::Auto);
    EXPECT_EQ(TfRange::parse("data").kind, TfRange::Kind::Data);
    EXPECT_EQ(TfRange::parse("preset").kind, TfRange::Kind::Preset);
    const TfRange r = TfRange::parse("-1000:3000");
    EXPECT_EQ(r.kind, TfRange::Kind::Explicit);
    EXPECT_EQ(r.lo, -1000);
    EXPECT_EQ(r.hi, 3000);
    EXPECT_EQ(r.str(), "-1000:3000");
    EXPECT_EQ(TfRange{}.str(), "auto");
    for (const char* bad : {"", "Data", "5", "5:", "3:1", "1:1", "a:b", "0:inf", "1:2:3"}) {
        const std::string what = error_of([&] { TfRange::parse(bad, "--tf-range"); });
        EXPECT_EQ(what.rfind("--tf-range", 0), 0u) << bad << ": " << what;
    }
}

// ParaView's RescaleTransferFunction: each point list from its own
// first..last onto the new range, so alpha and colour at the same relative
// position are unchanged.
TEST(TfRange, RescaleMapsEachListFromItsOwnRange) {
    const auto bone = TransferFunction::parse_paraview(kParaViewPresets, std::string("Bone"));
    EXPECT_TRUE(bone.maps_to_data());
    const auto on_bytes = bone.rescaled(0, 255);
    EXPECT_FALSE(on_bytes.maps_to_data());
    EXPECT_EQ(on_bytes.name(), "Bone");
    for (double t : {0.0, 0.2, 0.4, 0.55, 0.7, 1.0}) {
        EXPECT_NEAR(on_bytes.alpha(255 * t), bone.alpha(t), 1e-12) << t;
        EXPECT_NEAR(on_bytes.color(255 * t)[2], bone.color(t)[2], 1e-12) << t;
    }
    EXPECT_EQ(on_bytes.opacity_points().back().x, 255);
    // Opacity over 10..20 and colour over 0..100: each list keeps its own span.
    const auto split = TransferFunction::from_points({{10, 0}, {20, 1}}, {{0, 0, 0, 0}, {100, 1, 1, 1}}).rescaled(0, 1);
    EXPECT_EQ(split.opacity_points().front().x, 0);
    EXPECT_EQ(split.opacity_points().back().x, 1);
    EXPECT_EQ(split.color_points().back().x, 1);
    // A single point becomes two, at the ends.
    const auto single = TransferFunction::from_points({{0.5, 0.3}}).rescaled(-2, 2);
    ASSERT_EQ(single.opacity_points().size(), 2u);
    EXPECT_EQ(single.opacity_points()[0].x, -2);
    EXPECT_EQ(single.opacity_points()[1].x, 2);
    EXPECT_THROW(bone.rescaled(3, 3), Error);
    EXPECT_THROW(TransferFunction::alpha_range(1, 2).rescaled(0, 1), Error);
}

TEST(TfRange, AutoRescalesOnlyNormalisedPresets) {
    const auto bone = TransferFunction::parse_paraview(kParaViewPresets, std::string("Bone"));
    const auto saved = TransferFunction::parse_paraview(kParaViewPresets, std::string("saved-ct"));
    const std::array<double, 2> bytes{0, 255};
    EXPECT_FALSE(saved.maps_to_data());
    // Auto: the normalised preset spreads over the values, the saved one stays.
    EXPECT_EQ(bone.mapped({}, bytes).opacity_points().back().x, 255);
    EXPECT_EQ(saved.mapped({}, bytes).opacity_points().back().x, 3000);
    // Preset: the file's values as they are, also for a normalised preset.
    const auto kept = bone.mapped({TfRange::Kind::Preset}, bytes);
    EXPECT_EQ(kept.opacity_points().back().x, 1);
    EXPECT_FALSE(kept.maps_to_data()) << "a later Auto must not rescale what Preset kept";
    EXPECT_EQ(kept.mapped({}, bytes).opacity_points().back().x, 1);
    // Data: the saved preset too.
    EXPECT_EQ(saved.mapped({TfRange::Kind::Data}, bytes).opacity_points().front().x, 0);
    // Data without values yet: pending, then Auto with values rescales.
    const auto pending = saved.mapped({TfRange::Kind::Data}, std::nullopt);
    EXPECT_TRUE(pending.maps_to_data());
    EXPECT_EQ(pending.mapped({}, bytes).opacity_points().back().x, 255);
    // Explicit.
    const auto hu = bone.mapped(TfRange::parse("-1000:3000"), bytes);
    EXPECT_EQ(hu.opacity_points().front().x, -1000);
    EXPECT_EQ(hu.opacity_points().back().x, 3000);
    // A constant volume: one unit wide, as ParaView.
    EXPECT_EQ(bone.mapped({}, std::array<double, 2>{7, 7}).opacity_points().back().x, 8);
    // Alpha ranges have no points: Auto and Preset keep them, the others refuse.
    const auto box = TransferFunction::alpha_range(40, 255);
    EXPECT_EQ(box.mapped({}, bytes).visible_set_hash(), box.visible_set_hash());
    EXPECT_EQ(box.mapped({TfRange::Kind::Preset}, bytes).visible_set_hash(), box.visible_set_hash());
    EXPECT_THROW(box.mapped({TfRange::Kind::Data}, bytes), Error);
    EXPECT_THROW(box.mapped(TfRange::parse("0:1"), bytes), Error);
}

TEST(TfRange, WarnsWhenNothingOrEverythingIsVisible) {
    const std::array<double, 2> bytes{0, 255};
    const std::string none = TransferFunction::alpha_range(300, 400).visibility_warning(bytes);
    EXPECT_NE(none.find("nothing visible"), std::string::npos) << none;
    EXPECT_NE(none.find("300..400"), std::string::npos) << none;
    EXPECT_NE(none.find("0..255"), std::string::npos) << none;
    const std::string all = TransferFunction::alpha_range(0, 255).visibility_warning(bytes);
    EXPECT_NE(all.find("every voxel"), std::string::npos) << all;
    EXPECT_EQ(TransferFunction::alpha_range(40, 255).visibility_warning(bytes), "");
    // A ParaView colour map left at 0..1 on bytes: visible, so no warning, but
    // 0..0.4 transparent, and everything above opaque, is exactly the case
    // --tf-range data is for; the rescaled one is fine.
    const auto bone = TransferFunction::parse_paraview(kParaViewPresets, std::string("Bone"));
    EXPECT_EQ(bone.rescaled(0, 255).visibility_warning(bytes), "");
    const std::string empty = TransferFunction().visibility_warning(bytes);
    EXPECT_NE(empty.find("nothing visible"), std::string::npos) << empty;
}

TEST(TfRange, ValueRangeIgnoresNaN) {
    Volume v = Volume::zeros({5, 4, 3}, ScalarType::Float32);
    float* p = v.mutable_as<float>();
    for (std::int64_t i = 0; i < v.voxel_count(); ++i) p[i] = float(i) - 7.5f;
    p[0] = std::nanf("");
    const auto r = value_range(v);
    ASSERT_TRUE(r);
    EXPECT_EQ((*r)[0], 1 - 7.5);
    EXPECT_EQ((*r)[1], double(v.voxel_count() - 1) - 7.5);
    // (Writes after value_range() go through a new mutable_as(), which
    // makes the volume forget the range it scanned.)
    p = v.mutable_as<float>();
    for (std::int64_t i = 0; i < v.voxel_count(); ++i) p[i] = std::nanf("");
    EXPECT_FALSE(value_range(v));
    // Large enough for several parallel chunks.
    Volume big = Volume::zeros({256, 256, 9}, ScalarType::UInt16);
    big.mutable_as<std::uint16_t>()[big.voxel_count() - 1] = 4095;
    big.mutable_as<std::uint16_t>()[300000] = 17;
    EXPECT_EQ(value_range(big), (std::array<double, 2>{0, 4095}));
}

}  // namespace
}  // namespace kdskip
