// SPDX-License-Identifier: Apache-2.0
// NRRD reader (http://teem.sourceforge.net/nrrd/format.html): attached
// (.nrrd) and detached (.nhdr + data file) headers, raw and gzip encodings,
// either endianness, spacings or space directions, byte and line skips;
// files of more than 3 axes whose "kinds" say which are channel and time
// (the picked channel and time step read; nothing folded into z).
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>

#include "io/detail.hpp"
#include "io/header_text.hpp"
#include "util/text.hpp"

namespace kdskip::io_detail {

namespace {

constexpr std::uint64_t kMaxHeaderBytes = std::uint64_t{1} << 20;

// The words of `s` lower-cased and joined by single spaces: "Short  Int" is
// "short int".
std::string normalized(std::string_view s) {
    std::string out;
    for (std::string_view w : words(s)) {
        if (!out.empty()) out += ' ';
        out.append(w);
    }
    return ascii_lower(out);
}

// All the spellings the NRRD format allows, and the ones we cannot store.
ScalarType nrrd_type(const std::string& where, std::string_view value) {
    const std::string name = normalized(value);
    static const std::map<std::string, ScalarType, std::less<>> kTypes = {
        {"signed char", ScalarType::Int8},       {"int8", ScalarType::Int8},
        {"int8_t", ScalarType::Int8},            {"uchar", ScalarType::UInt8},
        {"unsigned char", ScalarType::UInt8},    {"uint8", ScalarType::UInt8},
        {"uint8_t", ScalarType::UInt8},          {"short", ScalarType::Int16},
        {"short int", ScalarType::Int16},        {"signed short", ScalarType::Int16},
        {"signed short int", ScalarType::Int16}, {"int16", ScalarType::Int16},
        {"int16_t", ScalarType::Int16},          {"ushort", ScalarType::UInt16},
        {"unsigned short", ScalarType::UInt16},  {"unsigned short int", ScalarType::UInt16},
        {"uint16", ScalarType::UInt16},          {"uint16_t", ScalarType::UInt16},
        {"int", ScalarType::Int32},              {"signed int", ScalarType::Int32},
        {"int32", ScalarType::Int32},            {"int32_t", ScalarType::Int32},
        {"float", ScalarType::Float32},          {"double", ScalarType::Float64},
    };
    if (const auto it = kTypes.find(name); it != kTypes.end()) return it->second;
    fail(where, "unsupported NRRD type " + quote(value) +
                    " (supported: 8-, 16- and signed 32-bit integers, float, double)", ErrorCode::Unsupported);
}

struct Header {
    HeaderFields fields;
    bool blank_line = false;       // the header ended with the blank line before attached data
    std::uint64_t data_offset = 0;  // bytes up to and including that blank line
};

Header read_header(const fs::path& path, const std::string& where) {
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(where, "cannot open", ErrorCode::Io);
    Header h;
    std::string line;
    const auto next_line = [&] {
        return read_header_line(in, line, h.data_offset, kMaxHeaderBytes, where,
                                "NRRD header longer than 1 MiB (no blank line before the data?)");
    };
    if (!next_line()) fail(where, "empty file, expected a NRRD header");
    if (line.size() != 8 || line.rfind("NRRD000", 0) != 0 || !std::isdigit(static_cast<unsigned char>(line[7])))
        fail(where, "bad magic " + quote(line) + ": not a NRRD file (expected NRRD000X)");
    for (int n = 2; next_line(); ++n) {
        if (line.empty()) {
            h.blank_line = true;
            break;
        }
        if (line[0] == '#') continue;
        const std::size_t colon = line.find(": ");
        const std::size_t pair = line.find(":=");
        if (pair != std::string::npos && (colon == std::string::npos || pair < colon)) continue;  // key:=value
        if (colon == std::string::npos)
            fail(where, "malformed NRRD header line " + std::to_string(n) + " " + quote(line) +
                            " (expected 'field: value')");
        std::string key = normalized(std::string_view(line).substr(0, colon));
        if (key == "datafile") key = "data file";
        const std::string value(trim(std::string_view(line).substr(colon + 2)));
        if (!h.fields.emplace(key, value).second) fail(where, "NRRD field " + quote(key) + " appears twice");
        // "data file: LIST" ends the header: the lines after it name the
        // data files (load_nrrd refuses them with its own message).
        if (key == "data file" && value.starts_with("LIST")) break;
    }
    return h;
}

// One value per axis: "1.5 1.5 nan" (spacings) or "(1,0,0) (0,1,0) none"
// (space directions: each vector's length is the spacing).
std::vector<double> per_axis(const std::string& where, const std::string& field, std::string_view value) {
    std::vector<double> out;
    if (field == "spacings") {
        for (std::string_view w : words(value)) {
            const auto v = number<double>(w);
            if (!v) fail(where, "NRRD spacings " + quote(value) + " are not numbers");
            out.push_back(*v);
        }
        return out;
    }
    for (value = trim(value); !value.empty(); value = trim(value)) {
        if (value.starts_with("none")) {
            out.push_back(NAN);
            value.remove_prefix(4);
            continue;
        }
        const std::size_t close = value.find(')');
        if (value.front() != '(' || close == std::string_view::npos)
            fail(where, "NRRD space directions " + quote(value) + " are not (x,y,z) vectors");
        double sum = 0;
        double length = 0;  // by hypot, for when the squares overflow: (1e200,0,0)
        for (std::string_view inner = value.substr(1, close - 1); ;) {
            const std::size_t comma = inner.find(',');
            const auto v = number<double>(inner.substr(0, comma));
            if (!v) fail(where, "NRRD space directions " + quote(value) + " are not (x,y,z) vectors");
            sum += *v * *v;
            length = std::hypot(length, *v);
            if (comma == std::string_view::npos) break;
            inner.remove_prefix(comma + 1);
        }
        out.push_back(std::isfinite(sum) ? std::sqrt(sum) : length);
        value.remove_prefix(close + 1);
    }
    return out;
}

// What the "kinds" of an axis make it: a space axis (domain, space, or
// unknown), a channel axis (vector, list, RGB-color, ...: the NRRD spec's
// kinds of non-spatial samples) or time.
AxisKind kind_role(const std::string& where, std::string_view kind) {
    const std::string k = ascii_lower(std::string(kind));
    if (k == "domain" || k == "space" || k == "???" || k == "none") return AxisKind::Z;
    if (k == "time") return AxisKind::Time;
    static const char* const kChannels[] = {
        "list", "point", "vector", "covariant-vector", "normal", "stub", "scalar", "complex", "2-vector", "3-color",
        "rgb-color", "hsv-color", "xyz-color", "4-color", "rgba-color", "3-vector", "3-gradient", "3-normal",
        "4-vector", "quaternion", "2d-symmetric-matrix", "2d-masked-symmetric-matrix", "2d-matrix", "2d-masked-matrix",
        "3d-symmetric-matrix", "3d-masked-symmetric-matrix", "3d-matrix", "3d-masked-matrix"};
    for (const char* c : kChannels)
        if (k == c) return AxisKind::Channel;
    fail(where, "unknown NRRD kind " + quote(kind));
}

// The role of each NRRD axis (first fastest): three space axes x, y, z in
// axis order, at most one channel and one time axis of size > 1; axes of
// size 1 are dropped (a one-component "vector", a single time step).
struct NrrdAxes {
    std::array<std::size_t, 3> space{};
    std::optional<std::size_t> channel, time;
};

NrrdAxes nrrd_axes(const std::string& where, const std::vector<std::int64_t>& sizes, const std::string* kinds_field) {
    const std::size_t n = sizes.size();
    std::vector<AxisKind> role(n, AxisKind::Z);
    std::vector<bool> declared_space(n, false);
    if (kinds_field) {
        const auto kinds = words(*kinds_field);
        if (kinds.size() != n)
            fail(where, "NRRD kinds " + quote(*kinds_field) + " do not give " + std::to_string(n) + " values");
        for (std::size_t i = 0; i < n; ++i) {
            role[i] = kind_role(where, kinds[i]);
            const std::string k = ascii_lower(std::string(kinds[i]));
            declared_space[i] = k == "domain" || k == "space";
        }
    }
    NrrdAxes out;
    std::vector<std::size_t> space;
    for (std::size_t i = 0; i < n; ++i) {
        if (role[i] == AxisKind::Z) {
            space.push_back(i);
            continue;
        }
        if (sizes[i] == 1) continue;
        std::optional<std::size_t>& slot = role[i] == AxisKind::Channel ? out.channel : out.time;
        if (slot)
            fail(where, std::string("NRRD axes ") + std::to_string(*slot) + " and " + std::to_string(i) + " are both " +
                            (role[i] == AxisKind::Channel ? "channel" : "time") + " axes (kinds " + quote(*kinds_field) +
                            "); kdskip picks one channel and one time step, along one axis each",
                 ErrorCode::Unsupported);
        slot = i;
    }
    // More than three space axes: drop those of size 1, the undeclared ones first.
    for (bool undeclared_only : {true, false})
        for (std::size_t j = 0; j < space.size() && space.size() > 3;)
            if (sizes[space[j]] == 1 && (!undeclared_only || !declared_space[space[j]])) space.erase(space.begin() + std::ptrdiff_t(j));
            else ++j;
    if (space.size() > 3) {
        if (!kinds_field)
            fail(where, std::to_string(n) + "-D NRRD without kinds: say which axis is channel or time (a 'kinds' field: "
                        "domain for x, y and z; time; list, vector, RGB-color, ... for channels)", ErrorCode::Unsupported);
        fail(where, "NRRD has " + std::to_string(space.size()) + " axes of size > 1 that its kinds " + quote(*kinds_field) +
                        " do not make channel or time; kdskip reads 3 space axes", ErrorCode::Unsupported);
    }
    if (space.size() < 3)
        fail(where, "NRRD has " + std::to_string(space.size()) + " space axes (kinds " + quote(*kinds_field) +
                        "); kdskip reads 3-D volumes", ErrorCode::Unsupported);
    std::copy(space.begin(), space.end(), out.space.begin());
    return out;
}

}  // namespace

Volume load_nrrd(const fs::path& path, const LoadOptions& options) {
    const std::string where = path.string();
    checked_file_size(path, where);
    const Header h = read_header(path, where);
    const auto field = [&](const char* key) { return find_field(h.fields, key); };
    const auto required = [&](const char* key) -> const std::string& {
        if (const std::string* v = field(key)) return *v;
        fail(where, std::string("NRRD header has no '") + key + "' field" +
                        (h.blank_line || field("data file") ? "" : " (truncated header?)"));
    };

    const ScalarType type = nrrd_type(where, required("type"));
    const auto dimension = number<int>(required("dimension"));
    if (!dimension) fail(where, "NRRD dimension " + quote(required("dimension")) + " is not a number");
    std::vector<std::int64_t> sizes;
    for (std::string_view w : words(required("sizes"))) {
        const auto v = number<std::int64_t>(w);
        if (!v) fail(where, "NRRD sizes " + quote(required("sizes")) + " are not whole numbers");
        sizes.push_back(*v);
    }
    if (*dimension < 3 || *dimension > 16)  // (16: the format's limit)
        fail(where, "NRRD dimension " + std::to_string(*dimension) + " is not supported (need 3, or more with kinds)",
             ErrorCode::Unsupported);
    if (sizes.size() != static_cast<std::size_t>(*dimension))
        fail(where, "NRRD sizes " + quote(required("sizes")) + " do not give " + std::to_string(*dimension) + " values");
    const NrrdAxes axes = nrrd_axes(where, sizes, field("kinds"));
    const Dims dims{sizes[axes.space[0]], sizes[axes.space[1]], sizes[axes.space[2]]};
    const std::size_t size = voxel_bytes(dims, type, where);
    // Every axis's stride in elements (the first fastest), and all the elements.
    std::vector<std::uint64_t> stride(sizes.size());
    std::uint64_t elements = 1;
    for (std::size_t i = 0; i < sizes.size(); ++i) {
        if (sizes[i] < 1 || sizes[i] > kMaxAxisExtent)
            fail(where, "NRRD sizes " + quote(required("sizes")) + ": extent " + std::to_string(sizes[i]) + " on axis " +
                            std::to_string(i));
        stride[i] = elements;
        elements = checked_product(elements, static_cast<std::uint64_t>(sizes[i]), where, "the NRRD sizes");
    }
    const std::uint64_t data_bytes = checked_product(elements, scalar_size(type), where, "the NRRD data's size");

    const std::string& encoding = required("encoding");
    const bool gzip = encoding == "gzip" || encoding == "gz";
    if (!gzip && encoding != "raw")
        fail(where, "unsupported NRRD encoding " + quote(encoding) + " (supported: raw, gzip)", ErrorCode::Unsupported);

    bool little = true;
    if (const std::string* endian = field("endian")) {
        if (*endian != "little" && *endian != "big") fail(where, "bad NRRD endian " + quote(*endian));
        little = *endian == "little";
    } else if (scalar_size(type) > 1) {
        fail(where, "NRRD header has no 'endian' field (needed for " + std::string(scalar_name(type)) + ")");
    }

    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    for (const char* key : {"spacings", "space directions"}) {
        const std::string* value = field(key);
        if (!value) continue;
        const std::vector<double> s = per_axis(where, key, *value);
        if (s.size() != static_cast<std::size_t>(*dimension))
            fail(where, "NRRD " + std::string(key) + " " + quote(*value) + " do not give " +
                            std::to_string(*dimension) + " values");
        for (int a = 0; a < 3; ++a) {
            const double v = std::abs(s[axes.space[a]]);
            spacing[a] = std::isnan(v) || v == 0 ? 1.0 : v;  // nan, "none", 0: no spacing; inf is refused below
        }
        if (const auto why = spacing_problem(spacing))
            fail(where, "NRRD " + std::string(key) + " " + quote(*value) + ": " + *why);
        break;  // spacings win over space directions (the format allows only one)
    }

    std::int64_t byte_skip = 0, line_skip = 0;
    if (const std::string* v = field("byte skip")) {
        const auto n = number<std::int64_t>(*v);
        if (!n || *n < -1 || (*n == -1 && gzip))
            fail(where, "unsupported NRRD byte skip " + quote(*v) + " (need >= 0, or -1 with raw encoding)", ErrorCode::Unsupported);
        byte_skip = *n;
    }
    if (const std::string* v = field("line skip")) {
        const auto n = number<std::int64_t>(*v);
        if (!n || *n < 0) fail(where, "bad NRRD line skip " + quote(*v));
        line_skip = *n;
    }

    // Where the data is: after the header, or in the detached data file,
    // relative to the header's folder.
    fs::path data_path = path;
    std::string data_where = where;
    Payload payload{.gzip = gzip};
    if (const std::string* file = field("data file")) {
        if (file->starts_with("LIST") || file->find('%') != std::string::npos)
            fail(where, "NRRD data file " + quote(*file) + ": data split over several files is not supported", ErrorCode::Unsupported);
        data_path = fs::path(*file);
        if (data_path.is_relative()) data_path = path.parent_path() / data_path;
        data_where = where + ": data file " + data_path.string();
    } else if (normalized(path.extension().string()) == ".nhdr") {
        fail(where, "detached NRRD header (.nhdr) has no 'data file' field");
    } else if (!h.blank_line) {
        fail(where, "truncated NRRD header: it ends before the blank line that precedes the data");
    } else {
        payload.offset = h.data_offset;
    }
    const std::uintmax_t file_size = checked_file_size(data_path, data_where);
    if (line_skip > 0) {  // skipped in the file, before any decompression
        std::ifstream in(data_path, std::ios::binary);
        in.seekg(static_cast<std::streamoff>(payload.offset));
        for (std::int64_t lines = 0; lines < line_skip;) {
            const int c = in.get();
            if (c == std::char_traits<char>::eof())
                fail(data_where, "truncated: fewer lines than the NRRD line skip of " + std::to_string(line_skip));
            ++payload.offset;
            lines += c == '\n';
        }
    }
    if (byte_skip == -1) {  // the data are the last bytes of the file
        if (file_size >= data_bytes && file_size - data_bytes > payload.offset) payload.offset = file_size - data_bytes;
    } else {
        payload.skip = static_cast<std::uint64_t>(byte_skip);  // counted in the decompressed data
    }
    payload.whole = checked_sum(payload.skip, data_bytes, where, "the NRRD data's size");

    // The file's axes, slowest first: NRRD's last axis is the slowest.
    VolumeFileInfo info{.format = "NRRD", .axes = {}, .type = type, .spacing = spacing};
    for (std::size_t i = sizes.size(); i-- > 0;) {
        if (i == axes.space[2]) info.axes.push_back({AxisKind::Z, dims[2]});
        else if (i == axes.space[1]) info.axes.push_back({AxisKind::Y, dims[1]});
        else if (i == axes.space[0]) info.axes.push_back({AxisKind::X, dims[0]});
        else if (i == axes.channel) info.axes.push_back({AxisKind::Channel, sizes[i]});
        else if (i == axes.time) info.axes.push_back({AxisKind::Time, sizes[i]});
    }
    const Plane plane = pick_plane(where, info, options);
    const std::size_t width = scalar_size(type);
    std::uint64_t first = 0;  // the picked volume's first element
    if (axes.channel) first += static_cast<std::uint64_t>(plane.channel) * stride[*axes.channel];
    if (axes.time) first += static_cast<std::uint64_t>(plane.time) * stride[*axes.time];
    const std::array<std::uint64_t, 3> steps{stride[axes.space[0]], stride[axes.space[1]], stride[axes.space[2]]};
    const VoxelLayout layout{dims, type, little, spacing};
    if (steps == std::array<std::uint64_t, 3>{1, std::uint64_t(dims[0]), std::uint64_t(dims[0] * dims[1])}) {
        // The volume's voxels are one block (channel and time slower than z): read it alone.
        payload.skip += first * width;
        return read_volume(data_path, data_where, payload, layout, options);
    }
    // Interleaved (a channel axis faster than x, say): all the data, then
    // the picked voxels out of them; never in parts (locate_voxels).
    if (voxel_probe()) return Volume();
    const Dims whole{static_cast<std::int64_t>(steps[1]), static_cast<std::int64_t>(steps[2] / steps[1]),
                     static_cast<std::int64_t>(elements / steps[2])};
    check_memory(checked_sum(data_bytes, size, where, "the data and the volume"), options, where,
                 "all " + std::to_string(elements) + " " + std::string(scalar_name(type)) + " values of the file and " +
                     describe(dims, type) + " out of them");
    const Volume all = read_volume(data_path, data_where, payload, VoxelLayout{whole, type, little, spacing}, options);
    return gather_volume(all.data(), layout, first, steps, where);
}

}  // namespace kdskip::io_detail
