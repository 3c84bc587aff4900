// SPDX-License-Identifier: Apache-2.0
#include "kdskip/transfer_function.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "kdskip/error.hpp"
#include "tf/text_input.hpp"
#include "util/atomic_file.hpp"
#include "util/format.hpp"
#include "util/text.hpp"

namespace kdskip {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double clamp01(double a) { return a > 0 ? (a < 1 ? a : 1) : 0; }

// Appends `next` to the sorted interval list, merging it with the last
// interval when the two touch and the touching point is visible.
void append_interval(std::vector<Interval>& out, Interval next) {
    if (!out.empty()) {
        Interval& last = out.back();
        if (last.hi == next.lo && (last.hi_closed || next.lo_closed)) {
            last.hi = next.hi;
            last.hi_closed = next.hi_closed;
            return;
        }
    }
    out.push_back(next);
}

}  // namespace

TransferFunction TransferFunction::from_points(std::vector<OpacityPoint> opacity, std::vector<ColorPoint> colors) {
    for (const auto& p : opacity)
        if (!std::isfinite(p.x) || !std::isfinite(p.alpha)) throw Error("transfer function: non-finite opacity point");
    for (const auto& c : colors)
        if (!std::isfinite(c.x) || !std::isfinite(c.r) || !std::isfinite(c.g) || !std::isfinite(c.b))
            throw Error("transfer function: non-finite colour point");
    std::stable_sort(opacity.begin(), opacity.end(), [](auto& a, auto& b) { return a.x < b.x; });
    std::stable_sort(colors.begin(), colors.end(), [](auto& a, auto& b) { return a.x < b.x; });
    for (auto& p : opacity) p.alpha = clamp01(p.alpha);
    TransferFunction tf;
    tf.opacity_ = std::move(opacity);
    tf.colors_ = std::move(colors);
    tf.derive_visible_set();
    return tf;
}

TransferFunction TransferFunction::alpha_range(double lo, double hi) {
    if (!(lo <= hi)) throw Error("alpha range: LO must not exceed HI (and neither may be NaN)");
    TransferFunction tf;
    tf.range_ = {lo, hi};
    tf.visible_ = {Interval{lo, hi, true, true}};
    std::ostringstream name;
    name << "alpha-range " << lo << ':' << hi;
    tf.name_ = name.str();
    return tf;
}

// alpha(v) is a0 left of the first point, a_last right of the last one, and
// linear on [x_i, x_{i+1}) where i is the last point with x_i <= v. So on the
// piece between two consecutive distinct positions the visible part is the
// whole half-open piece if the left opacity is positive, the open piece if
// only the right one is, and nothing otherwise.
void TransferFunction::derive_visible_set() {
    visible_.clear();
    const auto& p = opacity_;
    if (p.empty()) return;
    if (p.front().alpha > 0) append_interval(visible_, {-kInf, p.front().x, false, false});
    for (std::size_t i = 0; i + 1 < p.size(); ++i) {
        if (!(p[i].x < p[i + 1].x)) continue;  // repeated position: a step
        if (p[i].alpha > 0)
            append_interval(visible_, {p[i].x, p[i + 1].x, true, false});
        else if (p[i + 1].alpha > 0)
            append_interval(visible_, {p[i].x, p[i + 1].x, false, false});
    }
    if (p.back().alpha > 0) append_interval(visible_, {p.back().x, kInf, true, false});
}

double TransferFunction::alpha(double v) const {
    if (std::isnan(v)) return 0;
    if (range_) return (v >= (*range_)[0] && v <= (*range_)[1]) ? 1.0 : 0.0;
    const auto& p = opacity_;
    if (p.empty()) return 0;
    if (v < p.front().x) return p.front().alpha;
    // Last point with x <= v.
    auto it = std::upper_bound(p.begin(), p.end(), v, [](double value, const OpacityPoint& q) { return value < q.x; });
    std::size_t i = static_cast<std::size_t>(it - p.begin()) - 1;
    if (i + 1 == p.size()) return p.back().alpha;
    double t = (v - p[i].x) / (p[i + 1].x - p[i].x);
    return p[i].alpha + t * (p[i + 1].alpha - p[i].alpha);
}

std::array<double, 3> TransferFunction::color(double v) const {
    const auto& c = colors_;
    if (c.empty() || std::isnan(v)) return {1, 1, 1};
    if (v <= c.front().x) return {c.front().r, c.front().g, c.front().b};
    if (v >= c.back().x) return {c.back().r, c.back().g, c.back().b};
    auto it = std::upper_bound(c.begin(), c.end(), v, [](double value, const ColorPoint& q) { return value < q.x; });
    const ColorPoint& b = *it;
    const ColorPoint& a = *(it - 1);
    double t = (v - a.x) / (b.x - a.x);
    return {a.r + t * (b.r - a.r), a.g + t * (b.g - a.g), a.b + t * (b.b - a.b)};
}

TransferFunction TransferFunction::tinted(const std::array<double, 3>& rgb) const {
    TransferFunction tf = *this;
    tf.colors_ = {ColorPoint{0, rgb[0], rgb[1], rgb[2]}};  // one point: that colour at every value
    return tf;
}

std::array<double, 3> channel_color(int channel) {
    static constexpr std::array<std::array<double, 3>, 4> kColors{{{0, 1, 0}, {1, 0, 1}, {0, 1, 1}, {1, 1, 0}}};
    return kColors[std::size_t(((channel % 4) + 4) % 4)];
}

std::vector<double> TransferFunction::breakpoints() const {
    if (range_) return {(*range_)[0], (*range_)[1]};
    std::vector<double> b;
    for (const auto& p : opacity_) b.push_back(p.x);
    return b;
}

// FNV-1a over 17 bytes per interval: lo and hi as IEEE-754 bit patterns,
// little-endian (-0 as +0, so equal sets hash equal), then a byte with bit 0
// for lo_closed and bit 1 for hi_closed.
std::uint64_t TransferFunction::visible_set_hash() const {
    std::uint64_t h = 0xcbf29ce484222325ull;
    auto eat = [&](std::uint8_t byte) { h = (h ^ byte) * 0x100000001b3ull; };
    auto eat_double = [&](double d) {
        const auto bits = std::bit_cast<std::uint64_t>(d == 0 ? 0.0 : d);
        for (int i = 0; i < 8; ++i) eat(std::uint8_t(bits >> (8 * i)));
    };
    for (const Interval& i : visible_) {
        eat_double(i.lo);
        eat_double(i.hi);
        eat(std::uint8_t((i.lo_closed ? 1 : 0) | (i.hi_closed ? 2 : 0)));
    }
    return h == 0 ? 1 : h;
}

bool TransferFunction::visible_at(double v) const { return visible_in(v, v); }

bool TransferFunction::visible_in(double lo, double hi) const {
    if (!(lo <= hi)) return false;  // also NaN
    // First interval that does not end strictly before lo.
    auto it = std::lower_bound(visible_.begin(), visible_.end(), lo, [](const Interval& iv, double value) {
        return iv.hi < value || (iv.hi == value && !iv.hi_closed);
    });
    if (it == visible_.end()) return false;
    return it->lo < hi || (it->lo == hi && it->lo_closed);
}

// ---------------------------------------------------------------- ParaView

namespace {

std::vector<double> number_array(const nlohmann::json& preset, const char* key, std::size_t group,
                                 std::string_view source) {
    std::vector<double> out;
    if (!preset.contains(key)) return out;
    const auto& arr = preset.at(key);
    if (!arr.is_array()) throw Error(ErrorCode::Format, std::string(source) + ": \"" + key + "\" is not an array");
    for (const auto& v : arr) {
        if (!v.is_number()) throw Error(ErrorCode::Format, std::string(source) + ": \"" + key + "\" holds a non-number");
        double d = v.get<double>();
        if (!std::isfinite(d)) throw Error(ErrorCode::Format, std::string(source) + ": \"" + key + "\" holds a non-finite number");
        out.push_back(d);
    }
    if (out.size() % group != 0)
        throw Error(ErrorCode::Format, std::string(source) + ": \"" + key + "\" has " + std::to_string(out.size()) +
                    " numbers, not a multiple of " + std::to_string(group));
    return out;
}

std::string preset_name(const nlohmann::json& preset) {
    return preset.contains("Name") && preset["Name"].is_string() ? preset["Name"].get<std::string>() : std::string();
}

std::string describe_name(const nlohmann::json& preset) {
    const std::string n = preset_name(preset);
    return n.empty() ? std::string("(unnamed)") : "\"" + n + "\"";
}

// `presets in FILE: "A" (opacity), "B" (colour only)`: what an error about
// the choice of preset shows, so that the user can pick one. Long lists
// (ParaView's ColorMaps.json has hundreds) are cut after 20.
std::string preset_list(const std::vector<const nlohmann::json*>& presets, const std::string& src) {
    constexpr std::size_t kShown = 20;
    std::string out = "presets in " + src + ": ";
    for (std::size_t i = 0; i < presets.size() && i < kShown; ++i) {
        const auto& p = *presets[i];
        const bool opacity = p.contains("Points") && p["Points"].is_array() && !p["Points"].empty();
        out += (i ? ", " : "") + describe_name(p) + (opacity ? " (opacity)" : " (colour only)");
    }
    if (presets.size() > kShown) out += " and " + std::to_string(presets.size() - kShown) + " more";
    return out;
}

// The first preset unless `name` is given; then the one of that "Name",
// else the only one of that name ignoring case.
const nlohmann::json* choose_preset(const std::vector<const nlohmann::json*>& presets,
                                    const std::optional<std::string>& name, const std::string& src) {
    if (!name) return presets.front();
    std::vector<const nlohmann::json*> folded;
    for (const auto* p : presets) {
        const std::string n = preset_name(*p);
        if (n == *name) return p;
        if (ascii_lower(n) == ascii_lower(*name)) folded.push_back(p);
    }
    if (folded.size() == 1) return folded.front();
    if (folded.size() > 1)
        throw Error(ErrorCode::Argument, src + ": " + std::to_string(folded.size()) + " presets are named \"" + *name +
                                             "\" ignoring case; give the exact name; " + preset_list(presets, src));
    throw Error(ErrorCode::Argument, src + ": no preset named \"" + *name + "\"; " + preset_list(presets, src));
}

bool points_in_unit_range(const TransferFunction& tf) {
    auto in01 = [](double x) { return x >= 0 && x <= 1; };
    for (const auto& p : tf.opacity_points())
        if (!in01(p.x)) return false;
    for (const auto& c : tf.color_points())
        if (!in01(c.x)) return false;
    return true;
}

}  // namespace

TransferFunction TransferFunction::parse_paraview(std::string_view text, const std::optional<std::string>& name,
                                                  std::string_view source) {
    const std::string src(source);
    // A preset is 3 levels deep (array, preset, "Points").
    const nlohmann::json doc = tf_detail::parse_json(text, src, "a preset needs 3");
    std::vector<const nlohmann::json*> presets;
    if (doc.is_array()) {
        for (const auto& p : doc) presets.push_back(&p);
    } else if (doc.is_object()) {
        presets.push_back(&doc);
    } else {
        throw Error(ErrorCode::Format, src + ": expected an array of ParaView presets");
    }
    if (presets.empty()) throw Error(ErrorCode::Format, src + ": no presets in the file");
    for (const auto* p : presets)
        if (!p->is_object()) throw Error(ErrorCode::Format, src + ": a preset is not a JSON object");
    const nlohmann::json& preset = *choose_preset(presets, name, src);
    if (!preset.contains("Points"))
        throw Error(ErrorCode::Format, src + ": preset " + describe_name(preset) + " has no opacity \"Points\"; " +
                                           preset_list(presets, src));
    auto pts = number_array(preset, "Points", 4, src);
    if (pts.empty())
        throw Error(ErrorCode::Format, src + ": preset " + describe_name(preset) + " has no opacity \"Points\"; " +
                                           preset_list(presets, src));
    std::vector<OpacityPoint> opacity;
    for (std::size_t i = 0; i < pts.size(); i += 4) {
        double mid = pts[i + 2], sharp = pts[i + 3];
        if (mid != 0.5 || sharp != 0)
            throw Error(ErrorCode::Format, src + ": opacity point " + std::to_string(i / 4) +
                        " has midpoint/sharpness other than 0.5/0, which kdskip does not interpolate");
        opacity.push_back({pts[i], pts[i + 1]});
    }
    auto rgb = number_array(preset, "RGBPoints", 4, src);
    std::vector<ColorPoint> colors;
    for (std::size_t i = 0; i < rgb.size(); i += 4) colors.push_back({rgb[i], rgb[i + 1], rgb[i + 2], rgb[i + 3]});

    TransferFunction tf = from_points(std::move(opacity), std::move(colors));
    if (preset.contains("Name") && preset["Name"].is_string()) tf.name_ = preset["Name"].get<std::string>();
    tf.maps_to_data_ = points_in_unit_range(tf);  // a ParaView-style normalised preset (TfRange::Kind::Auto)
    return tf;
}

TransferFunction TransferFunction::load_paraview(const std::filesystem::path& path,
                                                 const std::optional<std::string>& name) {
    const std::string text = tf_detail::read_text_file(path, std::uintmax_t{64} << 20, "a transfer function file");
    TransferFunction tf = parse_paraview(text, name, path.string());
    if (tf.name_.empty()) tf.name_ = path.filename().string();
    return tf;
}

}  // namespace kdskip

// ---------------------------------------------------------------- ranges

namespace kdskip {

namespace {

std::string number_string(double v) {
    std::ostringstream o;
    o << v;
    return o.str();
}

// x from [from_lo, from_hi] onto [lo, hi] as ParaView's
// vtkSMTransferFunctionProxy::RescaleTransferFunction maps it (an empty old
// range counts as width 1).
template <class Point>
std::vector<Point> rescale_points(std::vector<Point> points, double lo, double hi) {
    if (points.empty()) return points;
    if (points.size() == 1) {
        Point second = points.front();
        points.front().x = lo;
        second.x = hi;
        points.push_back(second);
        return points;
    }
    const double from_lo = points.front().x, from_hi = points.back().x;  // sorted by from_points
    const double from_width = from_hi > from_lo ? from_hi - from_lo : 1.0;
    const double scale = (hi - lo) / from_width;
    for (auto& p : points) p.x = p.x == from_hi ? hi : lo + (p.x - from_lo) * scale;  // ends exact
    return points;
}

}  // namespace

TfRange TfRange::parse(std::string_view text, std::string_view option) {
    const std::string opt(option);
    if (text == "auto") return {};
    if (text == "data") return {Kind::Data};
    if (text == "preset") return {Kind::Preset};
    const auto colon = text.find(':');
    const auto lo = colon == std::string_view::npos ? std::nullopt : parse_finite(text.substr(0, colon));
    const auto hi = colon == std::string_view::npos ? std::nullopt : parse_finite(text.substr(colon + 1));
    if (!lo || !hi)
        throw Error(opt + ": expected data, preset, auto or LO:HI (finite decimal numbers), got \"" + std::string(text) + "\"");
    if (!(*lo < *hi)) throw Error(opt + ": LO must be less than HI in \"" + std::string(text) + "\"");
    // A preset's points are spread over HI - LO, which must be a number too.
    if (!std::isfinite(*hi - *lo))
        throw Error(opt + ": the range \"" + std::string(text) + "\" is wider than a double holds (HI - LO overflows)");
    return {Kind::Explicit, *lo, *hi};
}

std::string TfRange::str() const {
    switch (kind) {
        case Kind::Auto: return "auto";
        case Kind::Data: return "data";
        case Kind::Preset: return "preset";
        case Kind::Explicit: break;
    }
    return number_string(lo) + ":" + number_string(hi);
}

TransferFunction TransferFunction::rescaled(double lo, double hi) const {
    if (!(lo < hi) || !std::isfinite(lo) || !std::isfinite(hi))
        throw Error("transfer function range: need finite LO < HI, got " + number_string(lo) + ":" + number_string(hi));
    if (range_) throw Error("transfer function range: an alpha range has no control points to rescale");
    TransferFunction tf = from_points(rescale_points(opacity_, lo, hi), rescale_points(colors_, lo, hi));
    tf.name_ = name_;
    return tf;
}

TransferFunction TransferFunction::mapped(const TfRange& range,
                                          const std::optional<std::array<double, 2>>& values) const {
    using Kind = TfRange::Kind;
    if (range_ && (range.kind == Kind::Data || range.kind == Kind::Explicit))
        throw Error("transfer function range \"" + range.str() + "\" is for presets: an alpha range has no control points to move");
    auto to_values = [&] {
        // A constant volume: ParaView's empty-range tweak, one unit wide.
        const double lo = (*values)[0], hi = (*values)[1] > lo ? (*values)[1] : lo + 1;
        return rescaled(lo, hi);
    };
    switch (range.kind) {
        case Kind::Auto:
            if (maps_to_data_ && values) return to_values();
            return *this;
        case Kind::Data:
            if (values) return to_values();
            {
                TransferFunction pending = *this;  // rescaled once the values are known
                pending.maps_to_data_ = true;
                return pending;
            }
        case Kind::Preset: {
            TransferFunction kept = *this;
            kept.maps_to_data_ = false;
            return kept;
        }
        case Kind::Explicit: break;
    }
    return rescaled(range.lo, range.hi);
}

std::string TransferFunction::visibility_warning(const std::array<double, 2>& values) const {
    const double lo = values[0], hi = values[1];
    const std::string span = number_string(lo) + ".." + number_string(hi);
    const std::string who = name_.empty() ? std::string("the transfer function") : "transfer function \"" + name_ + "\"";
    if (!visible_in(lo, hi)) {
        if (visible_.empty()) return who + " makes nothing visible: its opacity is 0 everywhere";
        const double vlo = visible_.front().lo, vhi = visible_.back().hi;
        return who + " makes nothing visible: its visible values " + number_string(vlo) + ".." + number_string(vhi) +
               " lie outside the volume's values " + span;
    }
    // Everything: one interval of the visible set covers [lo, hi].
    for (const Interval& i : visible_) {
        const bool from = i.lo < lo || (i.lo == lo && i.lo_closed);
        const bool to = i.hi > hi || (i.hi == hi && i.hi_closed);
        if (from && to)
            return who + " makes every voxel visible (its opacity is positive on all of the volume's values " + span +
                   "): there is no empty space to skip";
    }
    return {};
}

std::string TransferFunction::to_paraview() const {
    std::vector<OpacityPoint> points = opacity_;
    if (range_) {
        // [lo, hi] closed: a step up at lo (the last point at a repeated x
        // wins there) and down just after hi.
        const auto [lo, hi] = *range_;
        if (!std::isfinite(lo) || !std::isfinite(hi))
            throw Error("a transfer function with an infinite alpha range has no ParaView preset form");
        points = {{lo, 0}, {lo, 1}, {hi, 1}, {std::nextafter(hi, kInf), 0}};
    }
    auto flat = nlohmann::json::array();
    for (const auto& p : points) flat.insert(flat.end(), {p.x, p.alpha, 0.5, 0.0});
    nlohmann::json preset;
    preset["Name"] = name_.empty() ? std::string("kdskip") : name_;
    preset["ColorSpace"] = "RGB";
    preset["Points"] = std::move(flat);
    if (!colors_.empty()) {
        auto rgb = nlohmann::json::array();
        for (const auto& c : colors_) rgb.insert(rgb.end(), {c.x, c.r, c.g, c.b});
        preset["RGBPoints"] = std::move(rgb);
    }
    // Doubles are written with enough digits to read back exactly.
    return nlohmann::json::array({preset}).dump(1) + "\n";
}

void TransferFunction::save_paraview(const std::filesystem::path& path, bool overwrite) const {
    const std::string text = to_paraview();
    AtomicFile file(path, overwrite);
    file.write(text.data(), text.size());
    file.commit();
}

}  // namespace kdskip
