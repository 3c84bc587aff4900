// SPDX-License-Identifier: Apache-2.0
// The ImageDescription of a TIFF file: ImageJ's properties (page order
// t, z, c with c fastest; "spacing=" for z) and OME-XML (parsed by expat:
// the one Image's Pixels, its DimensionOrder, sizes, Type, physical sizes
// and units, and the TiffData that map planes to pages).
#include "io/tiff_description.hpp"

#include <expat.h>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <map>
#include <memory>
#include <type_traits>

#include "io/detail.hpp"

namespace kdskip::io_detail {

namespace {

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' || s.front() == '\n')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n')) s.remove_suffix(1);
    return s;
}

template <class T>
std::optional<T> number(std::string_view s) {
    s = trim(s);
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    T v{};
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
    return v;
}

// 10^k exactly where a double holds it (k <= 22), as the product of tens.
double power_of_ten(int k) {
    double p = 1;
    for (int i = 0; i < k; ++i) p *= 10;
    return p;
}

// `value` in a unit of exponent `from` expressed in one of exponent `to`:
// one multiplication or division by an exact power of ten, so that 1.5 nm
// is 0.0015 µm as that literal reads.
double convert_length(double value, int from, int to) {
    return from >= to ? value * power_of_ten(from - to) : value / power_of_ten(to - from);
}

// The printable name of a unit of that exponent, for the details line.
std::string unit_name(int exponent, std::string_view as_written) {
    if (exponent == -6) return "\u00b5m";
    return std::string(as_written);
}

// --- ImageJ ------------------------------------------------------------------

TiffDescription parse_imagej(std::string_view text, std::int64_t pages, const std::string& where) {
    std::map<std::string, std::string, std::less<>> props;
    for (std::size_t pos = 0; pos < text.size();) {
        std::size_t end = text.find('\n', pos);
        if (end == std::string_view::npos) end = text.size();
        const std::string_view line = trim(text.substr(pos, end - pos));
        if (const std::size_t eq = line.find('='); eq != std::string_view::npos)
            props.emplace(std::string(trim(line.substr(0, eq))), std::string(trim(line.substr(eq + 1))));
        pos = end + 1;
    }
    const auto count = [&](const char* key) -> std::optional<std::int64_t> {
        const auto it = props.find(key);
        if (it == props.end()) return std::nullopt;
        const auto v = number<std::int64_t>(it->second);
        if (!v || *v < 1 || *v > kMaxAxisExtent)
            fail(where, std::string("ImageJ description: ") + key + "=" + quote(it->second) + " is not a positive whole number");
        return v;
    };
    const std::int64_t images = count("images").value_or(pages);
    if (images != pages)
        fail(where, "ImageJ says " + std::to_string(images) + " images, the file has " + std::to_string(pages) +
                        " pages (kdskip reads one page per image)", ErrorCode::Unsupported);
    const std::int64_t channels = count("channels").value_or(1), frames = count("frames").value_or(1);
    // Old ImageJ versions wrote no "slices" for a stack of one kind of planes.
    if (channels > images || frames > images)  // (so that the products below cannot overflow)
        fail(where, "ImageJ says channels=" + std::to_string(channels) + ", frames=" + std::to_string(frames) +
                        ", more than its images=" + std::to_string(images));
    const std::int64_t slices = count("slices").value_or(images % (channels * frames) == 0 ? images / (channels * frames) : 0);
    if (slices == 0 || slices > images || channels * slices > images || channels * slices * frames != images)
        fail(where, "ImageJ says channels=" + std::to_string(channels) + ", slices=" + std::to_string(slices) +
                        ", frames=" + std::to_string(frames) + ", which is not its images=" + std::to_string(images));
    TiffDescription d;
    const auto hyper = props.find("hyperstack");
    d.format = channels > 1 || frames > 1 || (hyper != props.end() && hyper->second == "true") ? "TIFF (ImageJ hyperstack)"
                                                                                               : "TIFF (ImageJ)";
    // ImageJ's page order: t slowest, then z, then c.
    if (frames > 1) d.page_axes.push_back({AxisKind::Time, frames});
    d.page_axes.push_back({AxisKind::Z, slices});
    if (channels > 1) d.page_axes.push_back({AxisKind::Channel, channels});
    if (const auto it = props.find("spacing"); it != props.end())
        if (const auto z = number<double>(it->second); z && std::isfinite(*z) && *z > 0) d.z_spacing = *z;
    if (const auto it = props.find("unit"); it != props.end()) {
        // ImageJ writes the micro sign as the six characters \u00B5.
        const auto e = length_unit_exponent(it->second);
        d.details.push_back("spacing in " + (e ? unit_name(*e, it->second) : quote(it->second)));
    }
    return d;
}

// --- OME-XML -----------------------------------------------------------------

using Attributes = std::map<std::string, std::string, std::less<>>;

struct TiffDataEntry {
    Attributes attributes;
    std::optional<Attributes> uuid;  // its UUID child, if any
    std::string uuid_text;
};

// What the handlers gather: every Image (name, Pixels attributes), and of
// the first one its TiffData and whether its pixels are in the XML.
struct OmeDocument {
    std::vector<std::string> path;  // local names of the open elements
    std::string root_name;
    Attributes root;
    bool binary_only = false;
    std::vector<std::pair<std::string, Attributes>> images;  // Name, Pixels attributes
    std::vector<TiffDataEntry> tiff_data;
    bool bin_data = false;
    bool in_uuid = false;
    XML_Parser parser = nullptr;
};

std::string local_name(const XML_Char* name) {
    const std::string_view n(name);
    const std::size_t colon = n.rfind(':');
    return std::string(colon == std::string_view::npos ? n : n.substr(colon + 1));
}

Attributes attributes_of(const XML_Char** atts) {
    Attributes out;
    for (int i = 0; atts[i] && atts[i + 1]; i += 2) out[local_name(atts[i])] = atts[i + 1];
    return out;
}

void ome_start(void* user, const XML_Char* name_c, const XML_Char** atts) {
    auto& d = *static_cast<OmeDocument*>(user);
    const std::string name = local_name(name_c);
    const std::string parent = d.path.empty() ? "" : d.path.back();
    d.path.push_back(name);
    if (d.path.size() == 1) {
        d.root_name = name;
        d.root = attributes_of(atts);
    } else if (parent == "OME" && d.path.size() == 2 && name == "BinaryOnly") {
        d.binary_only = true;
    } else if (parent == "OME" && d.path.size() == 2 && name == "Image") {
        const Attributes a = attributes_of(atts);
        const auto it = a.find("Name");
        d.images.emplace_back(it == a.end() ? (a.count("ID") ? a.at("ID") : "") : it->second, Attributes{});
    } else if (parent == "Image" && d.path.size() == 3 && name == "Pixels" && !d.images.empty()) {
        d.images.back().second = attributes_of(atts);
    } else if (parent == "Pixels" && d.path.size() == 4 && d.images.size() == 1) {
        if (name == "TiffData") d.tiff_data.push_back({attributes_of(atts), std::nullopt, {}});
        if (name == "BinData") d.bin_data = true;
    } else if (parent == "TiffData" && d.path.size() == 5 && name == "UUID" && d.images.size() == 1 && !d.tiff_data.empty()) {
        d.tiff_data.back().uuid = attributes_of(atts);
        d.in_uuid = true;
    }
}

void ome_end(void* user, const XML_Char*) {
    auto& d = *static_cast<OmeDocument*>(user);
    d.in_uuid = false;
    if (!d.path.empty()) d.path.pop_back();
}

void ome_text(void* user, const XML_Char* s, int len) {
    auto& d = *static_cast<OmeDocument*>(user);
    if (d.in_uuid && d.tiff_data.back().uuid_text.size() < 256) d.tiff_data.back().uuid_text.append(s, std::size_t(len));
}

ScalarType ome_type(const std::string& where, const std::string& type) {
    static const std::map<std::string, ScalarType, std::less<>> kTypes = {
        {"int8", ScalarType::Int8},   {"uint8", ScalarType::UInt8},   {"int16", ScalarType::Int16},
        {"uint16", ScalarType::UInt16}, {"int32", ScalarType::Int32}, {"float", ScalarType::Float32},
        {"double", ScalarType::Float64},
    };
    if (const auto it = kTypes.find(type); it != kTypes.end()) return it->second;
    fail(where, "OME-XML Pixels Type " + quote(type) +
                    " is not one kdskip reads (int8, uint8, int16, uint16, int32, float, double)", ErrorCode::Unsupported);
}

TiffDescription parse_ome(const OmeDocument& doc, std::int64_t pages, const std::string& file_name, const std::string& where) {
    if (doc.binary_only)
        fail(where, "OME-TIFF whose OME-XML is in another file (BinaryOnly); kdskip reads OME-TIFF files that hold their own",
             ErrorCode::Unsupported);
    TiffDescription d;
    d.format = "OME-TIFF";
    if (doc.images.empty()) fail(where, "OME-XML without an Image");
    if (doc.images.size() > 1) {
        for (std::size_t i = 0; i < doc.images.size(); ++i) {
            const Attributes& p = doc.images[i].second;
            const auto get = [&](const char* k) { const auto it = p.find(k); return it == p.end() ? std::string("?") : it->second; };
            d.images.push_back("image " + std::to_string(i) + ": " + quote(doc.images[i].first) + ", " + get("SizeX") + " x " +
                               get("SizeY") + " x " + get("SizeZ") + ", " + get("SizeC") + " channels, " + get("SizeT") +
                               " time steps");
        }
        return d;
    }
    const Attributes& px = doc.images[0].second;
    if (px.empty()) fail(where, "OME-XML Image without Pixels");
    if (doc.bin_data) fail(where, "OME-XML with its pixels in BinData elements; kdskip reads them from the TIFF pages", ErrorCode::Unsupported);
    const auto attr = [&](const Attributes& a, const char* key) -> const std::string* {
        const auto it = a.find(key);
        return it == a.end() ? nullptr : &it->second;
    };
    const auto size_of = [&](const char* key) {
        const std::string* v = attr(px, key);
        const auto n = v ? number<std::int64_t>(*v) : std::nullopt;
        if (!n || *n < 1 || *n > kMaxAxisExtent)
            fail(where, std::string("OME-XML Pixels ") + key + " " + quote(v ? *v : "") + " is not a positive whole number");
        return *n;
    };
    d.width = size_of("SizeX");
    d.height = size_of("SizeY");
    const std::int64_t sz = size_of("SizeZ"), sc = size_of("SizeC"), st = size_of("SizeT");
    const std::string* type = attr(px, "Type");
    if (!type) fail(where, "OME-XML Pixels without a Type");
    d.type = ome_type(where, *type);

    // DimensionOrder: X and Y, then the plane axes fastest first.
    const std::string* order = attr(px, "DimensionOrder");
    static const char* const kOrders[] = {"XYZCT", "XYZTC", "XYCTZ", "XYCZT", "XYTCZ", "XYTZC"};
    if (!order || std::find(std::begin(kOrders), std::end(kOrders), *order) == std::end(kOrders))
        fail(where, "OME-XML DimensionOrder " + quote(order ? *order : "") + " is not one of XYZCT, XYZTC, XYCTZ, XYCZT, XYTCZ, XYTZC");
    const auto size_for = [&](char c) { return c == 'Z' ? sz : c == 'C' ? sc : st; };
    const auto kind_for = [](char c) { return c == 'Z' ? AxisKind::Z : c == 'C' ? AxisKind::Channel : AxisKind::Time; };
    for (int i = 4; i >= 2; --i)  // slowest first
        if (size_for((*order)[i]) > 1 || (*order)[i] == 'Z') d.page_axes.push_back({kind_for((*order)[i]), size_for((*order)[i])});
    if (sz * sc > pages || sz * sc * st > pages)  // (each size below 2^30: no overflow)
        fail(where, "OME-XML says " + std::to_string(sz) + " z x " + std::to_string(sc) + " c x " + std::to_string(st) +
                        " t planes, the file has " + std::to_string(pages) + " pages");
    const std::int64_t planes = sz * sc * st;
    // The plane number of (z, c, t): the order's third letter fastest.
    const auto plane_of = [&](std::int64_t z, std::int64_t c, std::int64_t t) {
        std::int64_t index = 0;
        for (int i = 4; i >= 2; --i) {
            const char a = (*order)[i];
            index = index * size_for(a) + (a == 'Z' ? z : a == 'C' ? c : t);
        }
        return index;
    };

    // TiffData: runs of planes from (FirstZ, FirstC, FirstT) stored in
    // consecutive pages from IFD, PlaneCount long; none: plane i is page i.
    if (doc.tiff_data.empty()) {
        if (planes != pages)
            fail(where, "OME-XML says " + std::to_string(planes) + " planes (" + std::to_string(sz) + " z x " +
                            std::to_string(sc) + " c x " + std::to_string(st) + " t), the file has " + std::to_string(pages) + " pages");
    } else {
        d.page_of_plane.assign(static_cast<std::size_t>(planes), -1);
        const std::string* root_uuid = attr(doc.root, "UUID");
        for (const TiffDataEntry& td : doc.tiff_data) {
            if (td.uuid) {
                const std::string* other = attr(*td.uuid, "FileName");
                const bool here = other ? *other == file_name : root_uuid && std::string(trim(td.uuid_text)) == *root_uuid;
                if (!here)
                    fail(where, "OME-TIFF with its planes in several files (TiffData names " +
                                    quote(other ? *other : td.uuid_text) + "); kdskip reads single-file OME-TIFF",
                         ErrorCode::Unsupported);
            }
            const auto value = [&](const char* key, std::int64_t fallback, std::int64_t limit) {
                const std::string* v = attr(td.attributes, key);
                if (!v) return fallback;
                const auto n = number<std::int64_t>(*v);
                if (!n || *n < 0 || *n >= limit)
                    fail(where, std::string("OME-XML TiffData ") + key + " " + quote(*v) + " is outside 0 to " +
                                    std::to_string(limit - 1));
                return *n;
            };
            const std::int64_t ifd = value("IFD", 0, pages);
            const std::int64_t start = plane_of(value("FirstZ", 0, sz), value("FirstC", 0, sc), value("FirstT", 0, st));
            // PlaneCount's default: 1 where an IFD is named, else every page.
            const bool counted = attr(td.attributes, "PlaneCount") != nullptr;
            std::int64_t count = counted ? value("PlaneCount", 0, kMaxAxisExtent) : attr(td.attributes, "IFD") ? 1 : pages;
            if (!counted) count = std::min(count, std::min(planes - start, pages - ifd));
            if (count > planes - start || count > pages - ifd)
                fail(where, "OME-XML TiffData maps " + std::to_string(count) + " planes from plane " + std::to_string(start) +
                                " to IFD " + std::to_string(ifd) + ", past the " + std::to_string(planes) + " planes or the " +
                                std::to_string(pages) + " pages");
            for (std::int64_t i = 0; i < count; ++i) {
                std::int64_t& page = d.page_of_plane[static_cast<std::size_t>(start + i)];
                if (page >= 0 && page != ifd + i)
                    fail(where, "OME-XML TiffData map plane " + std::to_string(start + i) + " to two IFDs, " +
                                    std::to_string(page) + " and " + std::to_string(ifd + i));
                page = ifd + i;
            }
        }
        for (std::int64_t t = 0; t < st; ++t)
            for (std::int64_t c = 0; c < sc; ++c)
                for (std::int64_t z = 0; z < sz; ++z)
                    if (d.page_of_plane[static_cast<std::size_t>(plane_of(z, c, t))] < 0)
                        fail(where, "OME-XML TiffData map no IFD to the plane of z " + std::to_string(z) + ", c " +
                                        std::to_string(c) + ", t " + std::to_string(t));
        // Planes numbered in DimensionOrder are the page_axes' order (slowest first) too.
    }

    // Physical sizes, each in its unit (default µm), in one unit: the
    // common one, or µm where they differ.
    std::array<std::optional<double>, 3> size;
    std::array<int, 3> exponent{-6, -6, -6};
    std::array<std::string, 3> unit{"\u00b5m", "\u00b5m", "\u00b5m"};
    const char* const keys[] = {"PhysicalSizeX", "PhysicalSizeY", "PhysicalSizeZ"};
    bool any = false;
    for (int a = 0; a < 3; ++a) {
        const std::string* v = attr(px, keys[a]);
        if (!v) continue;
        const auto n = number<double>(*v);
        if (!n || !std::isfinite(*n) || *n <= 0)
            fail(where, std::string("OME-XML ") + keys[a] + " " + quote(*v) + " is not a positive number");
        size[a] = *n;
        any = true;
        if (const std::string* u = attr(px, (std::string(keys[a]) + "Unit").c_str())) {
            const auto e = length_unit_exponent(*u);
            if (!e)
                fail(where, std::string("OME-XML ") + keys[a] + "Unit " + quote(*u) +
                                " is not a length kdskip knows (Ym to ym, \u00c5)", ErrorCode::Unsupported);
            exponent[a] = *e;
            unit[a] = unit_name(*e, *u);
        }
    }
    if (any) {
        const int given = size[0] ? 0 : size[1] ? 1 : 2;  // the first axis with a size
        int target = exponent[given];
        for (int a = 0; a < 3; ++a)
            if (size[a] && exponent[a] != exponent[given]) target = -6;
        std::array<double, 3> s{};
        for (int a = 0; a < 3; ++a)
            if (size[a]) s[a] = convert_length(*size[a], exponent[a], target);
        // Missing ones as a TIFF's: y from x (square pixels), z from x.
        const double xy = size[0] ? s[0] : size[1] ? s[1] : s[2];
        if (!size[0]) s[0] = xy;
        if (!size[1]) s[1] = s[0];
        if (!size[2]) s[2] = s[0];
        d.spacing = s;
        const std::string name = target == -6 ? std::string("\u00b5m") : unit[given];
        d.details.push_back("spacing in " + name + (size[2] ? "" : " (no PhysicalSizeZ: z spacing taken as x's)"));
    }
    return d;
}

}  // namespace

std::optional<int> length_unit_exponent(std::string_view unit) {
    static const std::map<std::string, int, std::less<>> kUnits = {
        {"Ym", 24},  {"Zm", 21},  {"Em", 18},  {"Pm", 15},      {"Tm", 12},        {"Gm", 9},
        {"Mm", 6},   {"km", 3},   {"hm", 2},   {"dam", 1},      {"m", 0},          {"dm", -1},
        {"cm", -2},  {"mm", -3},  {"\u00b5m", -6}, {"\u03bcm", -6}, {"um", -6},     {"micron", -6},
        {"microns", -6}, {"\\u00B5m", -6}, {"\\u00b5m", -6}, {"nm", -9}, {"pm", -12}, {"fm", -15},
        {"am", -18}, {"zm", -21}, {"ym", -24}, {"\u00c5", -10}, {"\u212b", -10},
    };
    const auto it = kUnits.find(trim(unit));
    if (it == kUnits.end()) return std::nullopt;
    return it->second;
}

TiffDescription parse_tiff_description(std::string_view text, std::int64_t pages, const std::string& file_name,
                                       const std::string& where) {
    if (text.starts_with("ImageJ=")) return parse_imagej(text, pages, where);
    const std::string_view body = trim(text);
    const bool ome = body.starts_with("<") && body.find("OME") != std::string_view::npos;
    if (!ome) {
        TiffDescription plain;
        plain.page_axes.push_back({AxisKind::Z, pages});
        return plain;
    }
    std::unique_ptr<std::remove_pointer_t<XML_Parser>, void (*)(XML_Parser)> parser(XML_ParserCreate(nullptr), XML_ParserFree);
    if (!parser) fail(where, "cannot create the XML parser", ErrorCode::OutOfMemory);
    OmeDocument doc;
    doc.parser = parser.get();
    XML_SetUserData(doc.parser, &doc);
    XML_SetElementHandler(doc.parser, ome_start, ome_end);
    XML_SetCharacterDataHandler(doc.parser, ome_text);
    if (body.size() > INT_MAX) fail(where, "ImageDescription longer than 2 GiB", ErrorCode::Unsupported);
    if (XML_Parse(doc.parser, body.data(), static_cast<int>(body.size()), XML_TRUE) != XML_STATUS_OK) {
        // XML that is not OME's (another program's description) says nothing of the pages.
        if (body.find("<OME") == std::string_view::npos && body.find(":OME") == std::string_view::npos) {
            TiffDescription plain;
            plain.page_axes.push_back({AxisKind::Z, pages});
            return plain;
        }
        fail(where, "malformed OME-XML in the ImageDescription at line " +
                        std::to_string(XML_GetCurrentLineNumber(doc.parser)) + ": " +
                        XML_ErrorString(XML_GetErrorCode(doc.parser)));
    }
    if (doc.root_name != "OME") {
        TiffDescription plain;
        plain.page_axes.push_back({AxisKind::Z, pages});
        return plain;
    }
    return parse_ome(doc, pages, file_name, where);
}

}  // namespace kdskip::io_detail
