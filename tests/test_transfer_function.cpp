// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <random>

#include "kdskip/error.hpp"
#include "kdskip/transfer_function.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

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

}  // namespace
}  // namespace kdskip
