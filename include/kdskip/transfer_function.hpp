// SPDX-License-Identifier: Apache-2.0
#pragma once
// Transfer functions: opacity (and colour) as a function of the scalar value.
//
// Opacity is piecewise linear between control points and clamped outside
// them, as in ParaView. What the k-d tree needs is the *visible set*
// {s : alpha(s) > 0}, a union of intervals that we derive exactly from the
// control points, so that classification is exact for every scalar type
// (including float values between integers, and ranges in `cell` mode).
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kdskip {

struct OpacityPoint {
    double x = 0, alpha = 0;
};
struct ColorPoint {
    double x = 0, r = 0, g = 0, b = 0;
};

// One interval of the visible set; each end open or closed. lo may be -inf
// and hi +inf (then open).
struct Interval {
    double lo, hi;
    bool lo_closed, hi_closed;
};

class TransferFunction {
public:
    TransferFunction() = default;  // nothing visible

    // Opacity points in any order (sorted stably by x); at a repeated x the
    // last point given wins at exactly x. Opacities are clamped to [0, 1].
    static TransferFunction from_points(std::vector<OpacityPoint> opacity,
                                        std::vector<ColorPoint> colors = {});
    // Opacity 1 for lo <= value <= hi, else 0 (white).
    static TransferFunction alpha_range(double lo, double hi);
    // ParaView JSON presets: a top-level array of presets (or one preset
    // object); the first unless `name` picks one. `source` names the input in
    // error messages.
    static TransferFunction parse_paraview(std::string_view json, const std::optional<std::string>& name = {},
                                           std::string_view source = "transfer function");
    static TransferFunction load_paraview(const std::filesystem::path& path,
                                          const std::optional<std::string>& name = {});

    // alpha(value); NaN is never visible.
    double alpha(double value) const;
    // RGB in [0, 1], linearly interpolated over RGBPoints (white if none).
    std::array<double, 3> color(double value) const;

    // The visible set, sorted and disjoint.
    const std::vector<Interval>& visible() const { return visible_; }
    // Is alpha(s) > 0 for s == value?  (Exact, from the visible set.)
    bool visible_at(double value) const;
    // Is alpha(s) > 0 for some s in [lo, hi]? (lo <= hi; NaN gives false.)
    bool visible_in(double lo, double hi) const;

    // A 64-bit FNV-1a hash of the visible set, the only part of a TF a tree
    // depends on: two TFs with the same visible set give the same tree (and
    // hash), a colour or nonzero-opacity edit changes neither. Never 0 (tree
    // files use 0 for "unknown"); docs/tree-format.md gives the algorithm.
    std::uint64_t visible_set_hash() const;

    // Values where alpha may bend or jump (control points, range ends); alpha
    // is linear between consecutive ones. Sorted.
    std::vector<double> breakpoints() const;

    const std::vector<OpacityPoint>& opacity_points() const { return opacity_; }
    const std::vector<ColorPoint>& color_points() const { return colors_; }
    // The preset name, or "alpha-range LO:HI"; reports use it.
    const std::string& name() const { return name_; }
    void set_name(std::string n) { name_ = std::move(n); }

private:
    void derive_visible_set();
    std::vector<OpacityPoint> opacity_;
    std::vector<ColorPoint> colors_;
    std::vector<Interval> visible_;
    std::optional<std::array<double, 2>> range_;  // set by alpha_range
    std::string name_;
};

}  // namespace kdskip
