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

// Where a preset's control points lie on the volume's values (`--tf-range`,
// Python's `tf_range=`). ParaView's "Apply preset" rescales a preset to the
// data range unless "Use preset range" is checked; its built-in presets have
// their points in [0, 1]. kdskip's default, Auto, does the same for presets
// whose points all lie in [0, 1] (Data) and keeps every other preset's own
// values (Preset): a file written for a volume's values works as written,
// a ParaView colour map is spread over the volume's values.
struct TfRange {
    enum class Kind { Auto, Data, Preset, Explicit };
    Kind kind = Kind::Auto;
    double lo = 0, hi = 0;  // Explicit: the values the points are spread over

    // "auto", "data", "preset" or "LO:HI" (LO < HI, finite); throws
    // kdskip::Error naming `option`.
    static TfRange parse(std::string_view text, std::string_view option = "--tf-range");
    // "auto", "data", "preset" or "LO:HI".
    std::string str() const;
};
// "auto": Data for presets whose points lie in [0, 1], else Preset.
inline constexpr TfRange::Kind kDefaultTfRange = TfRange::Kind::Auto;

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
    // The TF as a ParaView JSON preset file (an array of one preset: Name,
    // Points with midpoint 0.5 and sharpness 0, RGBPoints if any, ColorSpace
    // RGB), which parse_paraview reads back to the same points. An alpha
    // range is written as its points (nothing outside [lo, hi] visible).
    std::string to_paraview() const;
    // to_paraview() to `path` (atomically; an existing file only with
    // `overwrite`); kdskip::Error when it cannot be written.
    void save_paraview(const std::filesystem::path& path, bool overwrite = false) const;
    // (`name` matches a preset's "Name" exactly, else ignoring case. Errors
    // about the choice list the file's presets and which have opacity.)

    // ParaView's RescaleTransferFunction: the opacity points and the colour
    // points, each list from its own first..last position linearly onto
    // [lo, hi] (a single point becomes two, at lo and hi). lo < hi.
    TransferFunction rescaled(double lo, double hi) const;
    // The TF `range` asks for on a volume whose values span `values` (min,
    // max; nullopt if unknown or all NaN): rescaled to them (Data, or Auto
    // for a preset whose points lie in [0, 1]), to LO:HI (Explicit), or as
    // it is (Preset, Auto otherwise). Data without known values keeps the
    // request, so that a later call with the values rescales (Auto). An
    // alpha range has no points to move: only Auto and Preset accept it.
    TransferFunction mapped(const TfRange& range, const std::optional<std::array<double, 2>>& values) const;
    // Whether mapped(Auto, values) rescales to the values: a preset whose
    // points all lie in [0, 1], or a Data request made without values.
    bool maps_to_data() const { return maps_to_data_; }

    // A one-line explanation when, over the values [lo, hi], the TF makes
    // nothing visible or everything visible (then there is no empty space
    // to skip); empty otherwise. For `kdskip: warning:` lines.
    std::string visibility_warning(const std::array<double, 2>& values) const;

    // The same TF in one colour: its colour points replaced by `rgb`
    // everywhere (opacity and visible set as they are). How a multi-channel
    // volume's channel without colours of its own gets channel_color().
    TransferFunction tinted(const std::array<double, 3>& rgb) const;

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
    bool maps_to_data_ = false;                    // see maps_to_data()
    std::string name_;
};

// The colour of channel `channel` (0 to 3; cycled beyond) of a
// multi-channel volume whose TF brings none (an alpha range, a preset
// without RGBPoints): green, magenta, cyan, yellow, as fluorescence viewers
// show them (green and magenta stay apart for red-green colour blindness).
std::array<double, 3> channel_color(int channel);

}  // namespace kdskip
