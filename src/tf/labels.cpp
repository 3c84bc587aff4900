// SPDX-License-Identifier: Apache-2.0
// Label tables: the three file formats (docs/labels.md), the default
// colours, the transfer function a table gives, and the count of a label
// volume's values.
#include "kdskip/labels.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "kdskip/error.hpp"
#include "kdskip/threads.hpp"
#include "tf/text_input.hpp"
#include "util/atomic_file.hpp"
#include "util/format.hpp"
#include "util/parallel.hpp"
#include "util/text.hpp"

namespace kdskip {

namespace {

bool in_unit(double v) { return v >= 0 && v <= 1; }  // false for NaN

// What is wrong with `label` for a table, or nullopt.
std::optional<std::string> label_problem(const Label& label) {
    if (label.id < kMinLabelId || label.id > kMaxLabelId)
        return "id " + std::to_string(label.id) + " is outside the 32-bit integers a label volume holds";
    for (double c : label.color)
        if (!in_unit(c)) return "colour component " + format_number(c) + " of id " + std::to_string(label.id) + " is outside [0, 1]";
    if (!in_unit(label.opacity))
        return "opacity " + format_number(label.opacity) + " of id " + std::to_string(label.id) + " is outside [0, 1]";
    return std::nullopt;
}

// A label read from a file, and where ("line 12", "labels[3]"), for
// messages about it.
struct Located {
    Label label;
    std::string where;
};

[[noreturn]] void fail(const std::string& source, const std::string& where, const std::string& what) {
    throw Error(ErrorCode::Format, source + ": " + where + ": " + what);
}

// `text` as it appears in a message: at most 40 characters.
std::string shown(std::string_view text) {
    constexpr std::size_t kMax = 40;
    return "\"" + std::string(text.substr(0, kMax)) + (text.size() > kMax ? "...\"" : "\"");
}

// The labels sorted by id, or the first problem: a bad value, a repeated id,
// no labels at all.
std::vector<Label> checked_labels(std::vector<Located> read, const std::string& source) {
    if (read.empty()) throw Error(ErrorCode::Format, source + ": holds no labels");
    for (const Located& r : read)
        if (auto problem = label_problem(r.label)) fail(source, r.where, *problem);
    std::stable_sort(read.begin(), read.end(), [](const Located& a, const Located& b) { return a.label.id < b.label.id; });
    std::vector<Label> labels;
    labels.reserve(read.size());
    for (std::size_t i = 0; i < read.size(); ++i) {
        // The sort is stable: read[i - 1] comes first in the file.
        if (i > 0 && read[i].label.id == read[i - 1].label.id)
            fail(source, read[i].where, "id " + std::to_string(read[i].label.id) + " repeats " + read[i - 1].where);
        labels.push_back(std::move(read[i].label));
    }
    return labels;
}

// ---------------------------------------------------------------- text lines

constexpr std::string_view kByteOrderMark = "\xEF\xBB\xBF";

// fn(number, line) for each line of `text` that holds an entry: not blank,
// not a comment ('#' first, after any blanks); the line without its
// leading blanks and "\r\n" end. A control character anywhere (binary data)
// is an error; a UTF-8 byte order mark at the start (Windows editors write
// one) is not part of the first line.
template <class Fn>
void for_each_entry_line(std::string_view text, const std::string& source, Fn&& fn) {
    if (text.starts_with(kByteOrderMark)) text.remove_prefix(kByteOrderMark.size());
    std::size_t number = 0;
    for (std::size_t pos = 0; pos < text.size();) {
        std::size_t end = text.find('\n', pos);
        if (end == std::string_view::npos) end = text.size();
        std::string_view line = text.substr(pos, end - pos);
        pos = end + 1;
        ++number;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        for (const char c : line) {
            const auto byte = static_cast<unsigned char>(c);
            if ((byte < 0x20 && c != '\t') || byte == 0x7f) {
                char hex[8];
                std::snprintf(hex, sizeof hex, "0x%02x", byte);
                fail(source, "line " + std::to_string(number), std::string("binary data (byte ") + hex + "), not a label table");
            }
        }
        const std::size_t first = line.find_first_not_of(" \t");
        if (first != std::string_view::npos && line[first] != '#') fn(number, line.substr(first));
    }
}

// The next blank-separated token of `rest` (empty at its end), which moves past it.
std::string_view next_token(std::string_view& rest) {
    const std::size_t begin = std::min(rest.find_first_not_of(" \t"), rest.size());
    const std::size_t end = std::min(rest.find_first_of(" \t", begin), rest.size());
    const std::string_view token = rest.substr(begin, end - begin);
    rest = rest.substr(end);
    return token;
}

// The integer `token` spells in decimal, or nullopt.
std::optional<std::int64_t> parse_integer(std::string_view token) {
    std::int64_t v = 0;
    const char* end = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(token.data(), end, v);
    if (token.empty() || ec != std::errc() || ptr != end) return std::nullopt;
    return v;
}

// The fields of one entry line, read in order, each problem naming the line
// and the field as the format's header calls it.
class LineFields {
public:
    LineFields(std::string_view line, const std::string& source, std::size_t number, const char* layout)
        : rest_(line), source_(source), where_("line " + std::to_string(number)), layout_(layout) {}

    std::string_view token(const char* field) {
        const std::string_view t = next_token(rest_);
        if (t.empty()) problem(std::string("no ") + field + "; expected " + layout_);
        return t;
    }
    std::int64_t integer(const char* field, std::int64_t lo, std::int64_t hi) {
        const std::string_view t = token(field);
        const auto v = parse_integer(t);
        if (!v) problem(std::string(field) + " " + shown(t) + " is not an integer");
        if (*v < lo || *v > hi)
            problem(std::string(field) + " " + std::to_string(*v) + " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
        return *v;
    }
    double fraction(const char* field) {
        const std::string_view t = token(field);
        const auto v = parse_finite(t);
        if (!v) problem(std::string(field) + " " + shown(t) + " is not a number");
        if (!in_unit(*v)) problem(std::string(field) + " " + shown(t) + " is outside 0..1");
        return *v;
    }
    // What is left, without leading blanks.
    std::string_view rest() const {
        const std::size_t begin = rest_.find_first_not_of(" \t");
        return begin == std::string_view::npos ? std::string_view() : rest_.substr(begin);
    }
    [[noreturn]] void problem(const std::string& what) const { fail(source_, where_, what); }
    const std::string& where() const { return where_; }

private:
    std::string_view rest_;
    const std::string& source_;
    std::string where_;
    const char* layout_;
};

std::array<double, 3> rgb255(std::int64_t r, std::int64_t g, std::int64_t b) {
    return {double(r) / 255, double(g) / 255, double(b) / 255};
}

// ---------------------------------------------------------------- default colours

// sRGB's transfer function, linear light to the encoded value.
double srgb_encode(double linear) {
    linear = std::clamp(linear, 0.0, 1.0);
    return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1 / 2.4) - 0.055;
}

// The default colour of `id`: a golden-angle walk in hue over the ids in
// OKLCh (Ottosson's OKLab in polar form, a perceptual space: equal steps
// look about equally different), at a fixed chroma and three lightnesses in
// turn. Chosen over a fixed palette (glasbey's, ITK-SNAP's 130 colours)
// because it needs no table, never wraps around to repeat a colour, and
// gives each id a colour of its own whatever other ids the volume holds;
// consecutive ids, often neighbouring structures, differ by 137.5 degrees of
// hue and in lightness. Rounded to 8 bits, as the files store colours.
std::array<double, 3> default_color(std::int64_t id) {
    constexpr double kGoldenFraction = 0.6180339887498949;
    constexpr double kPi = 3.141592653589793;
    constexpr double kLightness[3] = {0.72, 0.58, 0.86};
    constexpr double kChroma = 0.12;
    const double turn = double(id) * kGoldenFraction;
    const double hue = 2 * kPi * (turn - std::floor(turn));
    const double L = kLightness[((id % 3) + 3) % 3], a = kChroma * std::cos(hue), b = kChroma * std::sin(hue);
    // OKLab to linear sRGB (Ottosson 2020, "A perceptual color space for image processing").
    const double l = std::pow(L + 0.3963377774 * a + 0.2158037573 * b, 3);
    const double m = std::pow(L - 0.1055613458 * a - 0.0638541728 * b, 3);
    const double s = std::pow(L - 0.0894841775 * a - 1.2914855480 * b, 3);
    const double linear[3] = {+4.0767416621 * l - 3.3077115913 * m + 0.2309699292 * s,
                              -1.2684380046 * l + 2.6097574011 * m - 0.3413193965 * s,
                              -0.0041960863 * l - 0.7034186147 * m + 1.7076147010 * s};
    std::array<double, 3> rgb{};
    for (int c = 0; c < 3; ++c) rgb[c] = std::round(srgb_encode(linear[c]) * 255) / 255;
    return rgb;
}

}  // namespace

// ---------------------------------------------------------------- the table

LabelTable::LabelTable(std::vector<Label> labels) {
    for (const Label& l : labels)
        if (auto problem = label_problem(l)) throw Error("label table: " + *problem);
    std::stable_sort(labels.begin(), labels.end(), [](const Label& a, const Label& b) { return a.id < b.id; });
    for (std::size_t i = 1; i < labels.size(); ++i)
        if (labels[i].id == labels[i - 1].id) throw Error("label table: id " + std::to_string(labels[i].id) + " appears twice");
    labels_ = std::move(labels);
}

Label LabelTable::default_label(std::int64_t id) {
    if (id == 0) return Label{0, "background", {0, 0, 0}, 1, false};
    return Label{id, "label " + std::to_string(id), default_color(id), 1, true};
}

LabelTable LabelTable::for_ids(const std::vector<std::int64_t>& ids) { return LabelTable().completed(ids); }

namespace {
// For lower_bound over labels sorted by id.
bool id_below(const Label& label, std::int64_t id) { return label.id < id; }
}  // namespace

const Label* LabelTable::find(std::int64_t id) const {
    const auto it = std::lower_bound(labels_.begin(), labels_.end(), id, id_below);
    return it != labels_.end() && it->id == id ? &*it : nullptr;
}

Label& LabelTable::entry(std::int64_t id, const char* what) {
    const auto it = std::lower_bound(labels_.begin(), labels_.end(), id, id_below);
    if (it == labels_.end() || it->id != id)
        throw Error(std::string(what) + ": the label table has no id " + std::to_string(id));
    return *it;
}

void LabelTable::set_visible(std::int64_t id, bool visible) { entry(id, "set_visible").visible = visible; }

void LabelTable::set_opacity(std::int64_t id, double opacity) {
    if (!in_unit(opacity)) throw Error("set_opacity: opacity " + format_number(opacity) + " is outside [0, 1]");
    entry(id, "set_opacity").opacity = opacity;
}

void LabelTable::set_color(std::int64_t id, const std::array<double, 3>& color) {
    for (double c : color)
        if (!in_unit(c)) throw Error("set_color: colour component " + format_number(c) + " is outside [0, 1]");
    entry(id, "set_color").color = color;
}

void LabelTable::show_only(const std::vector<std::int64_t>& ids) {
    std::vector<std::int64_t> sorted = ids;
    std::sort(sorted.begin(), sorted.end());
    for (Label& l : labels_) l.visible = std::binary_search(sorted.begin(), sorted.end(), l.id);
}

std::vector<std::int64_t> LabelTable::visible_ids() const {
    std::vector<std::int64_t> ids;
    for (const Label& l : labels_)
        if (l.visible && l.opacity > 0) ids.push_back(l.id);
    return ids;
}

LabelTable LabelTable::completed(const std::vector<std::int64_t>& present) const {
    std::vector<Label> all = labels_;
    std::vector<std::int64_t> ids = present;
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    for (std::int64_t id : ids)
        if (!find(id)) all.push_back(default_label(id));
    return LabelTable(std::move(all));
}

TransferFunction LabelTable::transfer_function(const std::vector<std::int64_t>* present) const {
    std::vector<OpacityPoint> opacity;
    std::vector<ColorPoint> colors;
    std::size_t shown_ids = 0;
    const auto add = [&](const Label& l) {
        if (!l.visible || !(l.opacity > 0)) return;
        const double x = double(l.id);  // exact: ids are 32-bit, and so are x +- 0.5
        opacity.insert(opacity.end(), {{x - 0.5, 0}, {x, l.opacity}, {x + 0.5, 0}});
        colors.push_back({x, l.color[0], l.color[1], l.color[2]});
        ++shown_ids;
    };
    std::size_t considered = labels_.size();
    if (present) {
        std::vector<std::int64_t> ids = *present;
        std::sort(ids.begin(), ids.end());
        ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
        considered = ids.size();
        for (std::int64_t id : ids)
            if (const Label* l = find(id)) add(*l);
    } else {
        for (const Label& l : labels_) add(l);
    }
    TransferFunction tf = TransferFunction::from_points(std::move(opacity), std::move(colors));
    tf.set_name("labels: " + std::to_string(shown_ids) + " of " + std::to_string(considered) + " visible");
    return tf;
}

// ---------------------------------------------------------------- kdskip JSON

LabelTable LabelTable::parse_json(std::string_view text, std::string_view source) {
    const std::string src(source);
    const nlohmann::json doc = tf_detail::parse_json(text, src, "a label table needs 3");
    if (!doc.is_object() || !doc.contains("labels"))
        throw Error(ErrorCode::Format, src + ": expected a JSON object {\"labels\": [...]} (docs/labels.md)");
    for (const auto& item : doc.items())
        if (item.key() != "labels") throw Error(ErrorCode::Format, src + ": unknown key " + shown(item.key()) + " (only \"labels\")");
    const nlohmann::json& entries = doc["labels"];
    if (!entries.is_array()) throw Error(ErrorCode::Format, src + ": \"labels\" is not an array");
    std::vector<Located> read;
    for (std::size_t i = 0; i < entries.size(); ++i) {
        const std::string where = "labels[" + std::to_string(i) + "]";
        const nlohmann::json& e = entries[i];
        if (!e.is_object()) fail(src, where, "not an object");
        const auto id_field = e.find("id");
        if (id_field == e.end()) fail(src, where, "no \"id\"");
        if (!id_field->is_number_integer()) fail(src, where, "\"id\" " + shown(id_field->dump()) + " is not an integer");
        const bool too_big = id_field->is_number_unsigned() && id_field->get<std::uint64_t>() > std::uint64_t(kMaxLabelId);
        if (too_big) fail(src, where, "id " + id_field->dump() + " is outside the 32-bit integers a label volume holds");
        Label label = default_label(id_field->get<std::int64_t>());  // what the entry leaves out
        for (const auto& field : e.items()) {
            const std::string& key = field.key();
            const nlohmann::json& v = field.value();
            if (key == "id") continue;
            if (key == "name") {
                if (!v.is_string()) fail(src, where, "\"name\" is not a string");
                label.name = v.get<std::string>();
            } else if (key == "color") {
                if (!v.is_array() || v.size() != 3 || !std::all_of(v.begin(), v.end(), [](auto& c) { return c.is_number(); }))
                    fail(src, where, "\"color\" is not an array of 3 numbers");
                for (int c = 0; c < 3; ++c) label.color[c] = v[c].get<double>();
            } else if (key == "opacity") {
                if (!v.is_number()) fail(src, where, "\"opacity\" is not a number");
                label.opacity = v.get<double>();
            } else if (key == "visible") {
                if (!v.is_boolean()) fail(src, where, "\"visible\" is not true or false");
                label.visible = v.get<bool>();
            } else {
                fail(src, where, "unknown key " + shown(key) + " (id, name, color, opacity, visible)");
            }
        }
        read.push_back({std::move(label), where});
    }
    LabelTable table;
    table.labels_ = checked_labels(std::move(read), src);
    return table;
}

std::string LabelTable::to_json() const {
    std::string out = "{\"labels\": [\n";
    for (std::size_t i = 0; i < labels_.size(); ++i) {
        const Label& l = labels_[i];
        nlohmann::ordered_json e;
        e["id"] = l.id;
        e["name"] = l.name;
        e["color"] = l.color;
        e["opacity"] = l.opacity;
        e["visible"] = l.visible;
        // Doubles with digits enough to read back exactly; a name that is not
        // UTF-8 (a Latin-1 file) with U+FFFD where it is not.
        out += "  " + e.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + (i + 1 < labels_.size() ? ",\n" : "\n");
    }
    return out + "]}\n";
}

void LabelTable::save_json(const std::filesystem::path& path, bool overwrite) const {
    write_file_atomically(path, to_json(), overwrite);
}

// ---------------------------------------------------------------- ITK-SNAP

// ITK-SNAP's ColorLabelTable::LoadFromFile (Logic/Common/ColorLabelTable.cxx):
// IDX R G B A VIS MSH "LABEL", '#' comments; A is the opacity (SetAlpha(255 *
// A), though the header calls it transparency), VIS the visibility; id 0 is
// always ITK-SNAP's clear label, never drawn.
LabelTable LabelTable::parse_itksnap(std::string_view text, std::string_view source) {
    const std::string src(source);
    constexpr std::int64_t kMaxItkSnapId = 65535;  // ITK-SNAP's LabelType is unsigned short
    std::vector<Located> read;
    for_each_entry_line(text, src, [&](std::size_t number, std::string_view line) {
        LineFields f(line, src, number, "IDX -R- -G- -B- -A-- VIS MSH \"LABEL\"");
        Label label;
        label.id = f.integer("IDX", 0, kMaxItkSnapId);
        const std::int64_t r = f.integer("-R-", 0, 255), g = f.integer("-G-", 0, 255), b = f.integer("-B-", 0, 255);
        label.color = rgb255(r, g, b);
        label.opacity = f.fraction("-A-");
        label.visible = f.integer("VIS", 0, 1) == 1 && label.id != 0;
        f.integer("MSH", 0, 1);  // mesh visibility: ITK-SNAP's 3-D view only
        const std::string_view quoted = f.rest();
        if (quoted.empty() || quoted.front() != '"') f.problem("expected the label in double quotes after MSH");
        const std::size_t close = quoted.find('"', 1);
        if (close == std::string_view::npos) f.problem("the label " + shown(quoted) + " has no closing quote");
        if (quoted.find_first_not_of(" \t", close + 1) != std::string_view::npos)
            f.problem("text after the quoted label: " + shown(quoted.substr(close + 1)));
        label.name = std::string(quoted.substr(1, close - 1));
        read.push_back({std::move(label), f.where()});
    });
    LabelTable table;
    table.labels_ = checked_labels(std::move(read), src);
    return table;
}

// ---------------------------------------------------------------- FreeSurfer

// FreeSurfer's CTABreadASCII (utils/colortab.cpp): No. Label-Name R G B A and
// an optional tissue type, '#' comments. A is a transparency: FreeSurfer
// stores alpha = 255 - A, so the usual 0 is opaque. Id 0 ("Unknown") is the
// background, hidden.
LabelTable LabelTable::parse_freesurfer(std::string_view text, std::string_view source) {
    const std::string src(source);
    std::vector<Located> read;
    for_each_entry_line(text, src, [&](std::size_t number, std::string_view line) {
        LineFields f(line, src, number, "No. Label-Name R G B A");
        Label label;
        label.id = f.integer("No.", 0, kMaxLabelId);
        label.name = std::string(f.token("Label-Name"));
        const std::int64_t r = f.integer("R", 0, 255), g = f.integer("G", 0, 255), b = f.integer("B", 0, 255);
        label.color = rgb255(r, g, b);
        label.opacity = double(255 - f.integer("A", 0, 255)) / 255;
        label.visible = label.id != 0;
        if (!f.rest().empty()) f.integer("tissue type", std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
        if (!f.rest().empty()) f.problem("more columns than No. Label-Name R G B A and a tissue type: " + shown(f.rest()));
        read.push_back({std::move(label), f.where()});
    });
    LabelTable table;
    table.labels_ = checked_labels(std::move(read), src);
    return table;
}

// ---------------------------------------------------------------- any format

LabelTable LabelTable::parse(std::string_view text, std::string_view source) {
    const std::size_t first = text.find_first_not_of(" \t\r\n", text.starts_with(kByteOrderMark) ? kByteOrderMark.size() : 0);
    if (first != std::string_view::npos && text[first] == '{') return parse_json(text, source);  // (nlohmann skips the mark)
    // The first entry line tells ITK-SNAP's quoted names from FreeSurfer's.
    bool quoted = false, seen = false;
    try {
        for_each_entry_line(text, std::string(source), [&](std::size_t, std::string_view line) {
            if (seen) return;
            seen = true;
            quoted = line.find('"') != std::string_view::npos;
        });
    } catch (const Error&) {
        // Binary data: the parser below reports it with its line.
    }
    return quoted ? parse_itksnap(text, source) : parse_freesurfer(text, source);
}

LabelTable LabelTable::load(const std::filesystem::path& path) {
    const std::string text = tf_detail::read_text_file(path, std::uintmax_t{64} << 20, "a label table");
    if (ends_with_nocase(path.string(), ".json")) return parse_json(text, path.string());
    return parse(text, path.string());
}

// ---------------------------------------------------------------- counts

namespace {

constexpr std::int64_t kCountBlock = std::int64_t{1} << 20;  // voxels per task

// Sorted by id, equal ids merged.
void merge_equal_ids(std::vector<LabelCount>& counts) {
    std::sort(counts.begin(), counts.end(), [](const LabelCount& a, const LabelCount& b) { return a.id < b.id; });
    std::size_t kept = 0;
    for (const LabelCount& c : counts) {
        if (kept > 0 && counts[kept - 1].id == c.id)
            counts[kept - 1].voxels += c.voxels;
        else
            counts[kept++] = c;
    }
    counts.resize(kept);
}

// Values in [lowest, lowest + bins): a histogram per thread, summed.
template <class T>
std::vector<LabelCount> count_by_histogram(const T* voxels, std::int64_t n, int threads, std::int64_t lowest,
                                           std::size_t bins) {
    std::vector<std::vector<std::int64_t>> histograms(static_cast<std::size_t>(threads));
    par::parallel_for(0, (n + kCountBlock - 1) / kCountBlock, threads, [&](std::int64_t block) {
        auto& h = histograms[static_cast<std::size_t>(par::this_worker())];
        if (h.empty()) h.assign(bins, 0);
        const std::int64_t end = std::min(n, (block + 1) * kCountBlock);
        for (std::int64_t i = block * kCountBlock; i < end; ++i) ++h[std::size_t(std::int64_t(voxels[i]) - lowest)];
    });
    std::vector<LabelCount> counts;
    for (std::size_t bin = 0; bin < bins; ++bin) {
        std::int64_t total = 0;
        for (const auto& h : histograms) total += h.empty() ? 0 : h[bin];
        if (total) counts.push_back({std::int64_t(bin) + lowest, total});
    }
    return counts;
}

// Any values: per block, runs of equal voxels (label volumes are mostly
// long runs) sorted and merged; then the blocks' lists merged.
std::vector<LabelCount> count_by_runs(const std::int32_t* voxels, std::int64_t n, int threads) {
    const std::int64_t blocks = (n + kCountBlock - 1) / kCountBlock;
    std::vector<std::vector<LabelCount>> per_block(static_cast<std::size_t>(blocks));
    par::parallel_for(0, blocks, threads, [&](std::int64_t block) {
        auto& runs = per_block[static_cast<std::size_t>(block)];
        const std::int64_t end = std::min(n, (block + 1) * kCountBlock);
        for (std::int64_t i = block * kCountBlock; i < end;) {
            std::int64_t j = i + 1;
            while (j < end && voxels[j] == voxels[i]) ++j;
            runs.push_back({voxels[i], j - i});
            i = j;
        }
        merge_equal_ids(runs);
    });
    std::vector<LabelCount> counts;
    for (const auto& b : per_block) counts.insert(counts.end(), b.begin(), b.end());
    merge_equal_ids(counts);
    return counts;
}

}  // namespace

std::vector<LabelCount> label_counts(const Volume& volume, int threads) {
    check_threads(threads);
    return dispatch_scalar(volume.type(), [&](auto t) -> std::vector<LabelCount> {
        using T = decltype(t);
        if constexpr (std::is_floating_point_v<T>) {
            throw Error(ErrorCode::Unsupported,
                        "labels need an integer volume (this one is " + std::string(scalar_name(volume.type())) + ")");
        } else if constexpr (sizeof(T) <= 2) {
            return count_by_histogram(volume.as<T>(), volume.voxel_count(), threads, std::numeric_limits<T>::min(),
                                      std::size_t{1} << (8 * sizeof(T)));
        } else {
            // int32: a histogram too where the values span few enough bins
            // for one per thread (most atlases: ids below 20000), else runs.
            constexpr std::int64_t kMaxBins = std::int64_t{1} << 24;  // 128 MiB of counts, all threads together
            const auto range = value_range(volume);
            const std::int64_t bins = range ? std::int64_t((*range)[1] - (*range)[0]) + 1 : 0;
            if (range && bins * threads <= kMaxBins)
                return count_by_histogram(volume.as<T>(), volume.voxel_count(), threads, std::int64_t((*range)[0]),
                                          std::size_t(bins));
            return count_by_runs(volume.as<T>(), volume.voxel_count(), threads);
        }
    });
}

std::vector<std::int64_t> label_ids(const std::vector<LabelCount>& counts) {
    std::vector<std::int64_t> ids;
    ids.reserve(counts.size());
    for (const LabelCount& c : counts) ids.push_back(c.id);
    return ids;
}

}  // namespace kdskip
