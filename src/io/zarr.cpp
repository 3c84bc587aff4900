// SPDX-License-Identifier: Apache-2.0
// Zarr stores in a folder (v2: .zarray, .zgroup, .zattrs; v3: zarr.json) and
// OME-Zarr images (NGFF 0.4 on Zarr v2, 0.5 on Zarr v3): one array's
// metadata, the plane of it that --channel and --time pick, and only the
// chunks that plane needs, each decoded (zarr_codecs.cpp) to exactly its
// size and its in-bounds part copied into place. Missing chunks hold the
// fill value. Sharded v3 arrays read each inner chunk through the shard's
// index.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>

#include "io/detail.hpp"
#include "io/formats.hpp"
#include "io/zarr.hpp"
#include "util/text.hpp"

namespace kdskip::io_detail {

namespace {

using json = nlohmann::json;
using zarr::Array;
using zarr::Codec;
using zarr::read_json;
using zarr::parse_array;
using zarr::axis_kinds;
using zarr::array_info;
using zarr::read_plane;

// Metadata files are small; anything larger is not one.
constexpr std::uintmax_t kMaxMetadataBytes = std::uintmax_t{16} << 20;
// The most chunks one plane may need (a finer grid is not a real store: a
// file, a decode and a copy per voxel or so).
constexpr std::uint64_t kMaxChunks = std::uint64_t{1} << 20;
constexpr std::uint64_t kNoChunk = std::numeric_limits<std::uint64_t>::max();  // a shard index's empty entry

std::string one_line(std::string s) {
    std::replace(s.begin(), s.end(), '\n', ' ');
    return s;
}

std::vector<std::byte> read_bytes(const fs::path& path, std::uint64_t offset, std::uint64_t size) {
    std::ifstream in(path, std::ios::binary);
    std::vector<std::byte> out(size);
    in.seekg(std::streamoff(offset));
    in.read(reinterpret_cast<char*>(out.data()), std::streamsize(size));
    if (!in || std::uint64_t(in.gcount()) != size) fail(path.string(), "cannot read (truncated?)", ErrorCode::Io);
    return out;
}

}  // namespace

json zarr::read_json(const fs::path& path) {
    const std::string where = path.string();
    const std::uintmax_t size = checked_file_size(path, where);
    if (size > kMaxMetadataBytes) fail(where, "Zarr metadata larger than 16 MiB");
    const std::vector<std::byte> bytes = read_bytes(path, 0, size);
    const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    // nlohmann's lexer takes a NUL for the end; deep nesting is no metadata.
    if (text.find('\0') != std::string_view::npos) fail(where, "malformed JSON (a NUL byte)");
    const auto depth_limit = [&](int depth, json::parse_event_t event, json&) {
        if ((event == json::parse_event_t::array_start || event == json::parse_event_t::object_start) && depth > 32)
            fail(where, "malformed JSON (nested deeper than 32 levels)");
        return true;
    };
    try {
        return json::parse(text, depth_limit);
    } catch (const json::exception& e) {
        fail(where, "malformed JSON (" + one_line(e.what()) + ")");
    }
}

namespace {

// The integers of a JSON array ("shape", "chunks"), each in [lo, kMaxAxisExtent].
std::vector<std::int64_t> extents(const json& j, const char* key, std::int64_t lo, const std::string& where) {
    if (!j.is_array()) fail(where, std::string("Zarr \"") + key + "\" is not a list of whole numbers");
    std::vector<std::int64_t> out;
    for (const json& v : j) {
        if (!v.is_number_integer() || v.get<std::int64_t>() < lo || v.get<std::int64_t>() > kMaxAxisExtent)
            fail(where, std::string("Zarr \"") + key + "\" holds " + quote(v.dump()) + " (an extent from " +
                            std::to_string(lo) + " to 2^30)");
        out.push_back(v.get<std::int64_t>());
    }
    if (out.size() > 8) fail(where, "Zarr array of " + std::to_string(out.size()) + " dimensions", ErrorCode::Unsupported);
    return out;
}

constexpr const char* kTypesRead = "uint8, int8, uint16, int16, int32, float32, float64";

[[noreturn]] void refuse_type(const std::string& where, const std::string& named, const std::string& what) {
    fail(where, "Zarr data type " + quote(named) + (what.empty() ? "" : " (" + what + ")") +
                    " is not one kdskip reads (" + kTypesRead + ")", ErrorCode::Unsupported);
}

void v2_dtype(Array& a, const json& dt, const std::string& where) {
    if (!dt.is_string()) refuse_type(where, dt.dump(), "a structured type");
    const std::string s = dt.get<std::string>();
    static const std::map<std::string, std::pair<std::optional<ScalarType>, const char*>> kinds = {
        {"u1", {ScalarType::UInt8, ""}}, {"i1", {ScalarType::Int8, ""}}, {"u2", {ScalarType::UInt16, ""}},
        {"i2", {ScalarType::Int16, ""}}, {"i4", {ScalarType::Int32, ""}}, {"f4", {ScalarType::Float32, ""}},
        {"f8", {ScalarType::Float64, ""}}, {"u4", {std::nullopt, "uint32"}}, {"u8", {std::nullopt, "uint64"}},
        {"i8", {std::nullopt, "int64"}}, {"f2", {std::nullopt, "float16"}}, {"b1", {std::nullopt, "bool"}},
        {"c8", {std::nullopt, "complex64"}}, {"c16", {std::nullopt, "complex128"}}};
    const auto it = s.size() >= 2 ? kinds.find(s.substr(1)) : kinds.end();
    if (it == kinds.end() || (s[0] != '<' && s[0] != '>' && s[0] != '|'))
        refuse_type(where, s, s.size() >= 2 && (s[1] == 'S' || s[1] == 'U' || s[1] == 'O') ? "strings or objects" : "");
    if (!it->second.first) refuse_type(where, s, it->second.second);
    a.type = *it->second.first;
    a.little_endian = s[0] != '>';
}

void v3_dtype(Array& a, const json& dt, const std::string& where) {
    if (!dt.is_string()) refuse_type(where, dt.dump(), "an extension type");
    a.dtype = dt.get<std::string>();
    const auto t = parse_scalar_type(a.dtype);
    if (!t || a.dtype != scalar_name(*t)) refuse_type(where, a.dtype, "");
    a.type = *t;
}

// The fill value, one element in host order: a number, "NaN", "Infinity",
// "-Infinity", v3's "0x..." bit pattern, or null (v2: none; zeros).
void parse_fill(Array& a, const json& f, const std::string& where) {
    const std::size_t width = scalar_size(a.type);
    if (f.is_null()) return;
    if (f.is_string() && f.get<std::string>().starts_with("0x")) {
        const std::string hex = f.get<std::string>().substr(2);
        std::uint64_t bits = 0;
        if (hex.size() != 2 * width || hex.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
            fail(where, "Zarr fill_value " + quote(hex) + " is not a bit pattern of the data type");
        bits = std::stoull(hex, nullptr, 16);
        if (width == 4) {
            const auto b32 = static_cast<std::uint32_t>(bits);
            std::memcpy(a.fill.data(), &b32, 4);
        } else {
            std::memcpy(a.fill.data(), &bits, width);  // (8 bytes, or 1 and 2 little-endian hosts: kdskip's)
        }
        return;
    }
    double v = 0;
    if (f.is_string()) {
        const std::string s = f.get<std::string>();
        if (s == "NaN") v = std::numeric_limits<double>::quiet_NaN();
        else if (s == "Infinity") v = std::numeric_limits<double>::infinity();
        else if (s == "-Infinity") v = -std::numeric_limits<double>::infinity();
        else fail(where, "Zarr fill_value " + quote(s) + " is not a number");
    } else if (f.is_boolean()) {
        v = f.get<bool>() ? 1 : 0;
    } else if (f.is_number()) {
        v = f.get<double>();
    } else {
        fail(where, "Zarr fill_value " + quote(f.dump()) + " is not a number");
    }
    dispatch_scalar(a.type, [&](auto zero) {
        using T = decltype(zero);
        const bool fits = std::is_integral_v<T> ? v == std::floor(v) && v >= double(std::numeric_limits<T>::lowest()) &&
                                                      v <= double(std::numeric_limits<T>::max())
                                                : !std::isfinite(v) || std::fabs(v) <= double(std::numeric_limits<T>::max());
        if (!fits) fail(where, "Zarr fill_value " + quote(f.dump()) + " is not a " + std::string(scalar_name(a.type)));
        const T value = static_cast<T>(v);
        std::memcpy(a.fill.data(), &value, sizeof(T));
    });
}

void v3_codecs(Array& a, const json& list, bool inner, const std::string& where) {
    if (!list.is_array()) fail(where, "Zarr \"codecs\" is not a list");
    bool seen_bytes = false;
    for (const json& c : list) {
        const std::string name = c.is_object() && c.value("name", json()).is_string() ? c["name"].get<std::string>() : "";
        const json config = c.is_object() ? c.value("configuration", json::object()) : json::object();
        if (name == "transpose") {
            const json order = config.value("order", json());
            bool identity = order.is_array() && order.size() == a.shape.size();
            for (std::size_t i = 0; identity && i < order.size(); ++i) identity = order[i] == i;
            if (!identity || seen_bytes)
                fail(where, "Zarr transpose codec (order " + quote(order.dump()) + ") is not read", ErrorCode::Unsupported);
        } else if (name == "bytes" || (name == "sharding_indexed" && !inner)) {
            if (seen_bytes) fail(where, "Zarr codecs with two array-to-bytes codecs");
            seen_bytes = true;
            if (name == "bytes") {
                const std::string endian = config.value("endian", std::string("little"));
                if (endian != "little" && endian != "big") fail(where, "Zarr bytes codec endian " + quote(endian));
                a.little_endian = endian == "little";
                continue;
            }
            a.shard = a.chunks;
            a.chunks = extents(config.value("chunk_shape", json()), "chunk_shape", 1, where);
            for (std::size_t d = 0; d < a.shard.size(); ++d)
                if (a.chunks.size() != a.shard.size() || a.shard[d] % a.chunks[d] != 0)
                    fail(where, "Zarr shard shape is not a multiple of its chunk_shape");
            v3_codecs(a, config.value("codecs", json()), true, where);
            const json index = config.value("index_codecs", json());
            const std::string ix = index.dump();
            a.index_crc = ix.find("crc32c") != std::string::npos;
            if (!(index.is_array() && index.size() == (a.index_crc ? 2u : 1u) && index[0].value("name", "") == "bytes" &&
                  index[0].value("configuration", json::object()).value("endian", "little") == "little" &&
                  (!a.index_crc || index[1].value("name", "") == "crc32c")))
                fail(where, "Zarr shard index_codecs " + quote(ix) + " (kdskip reads bytes, then crc32c)", ErrorCode::Unsupported);
            const std::string at = config.value("index_location", std::string("end"));
            if (at != "end" && at != "start") fail(where, "Zarr shard index_location " + quote(at));
            a.index_at_end = at == "end";
        } else {
            if (!seen_bytes) fail(where, "Zarr codec " + quote(name) + " before the bytes codec", ErrorCode::Unsupported);
            a.codecs.push_back(zarr::parse_codec(c, true, where));
        }
    }
    if (!seen_bytes) fail(where, "Zarr codecs without a bytes codec");
    if (std::count_if(a.codecs.begin(), a.codecs.end(), [](Codec c) { return c != Codec::Crc32c; }) > 1)
        fail(where, "Zarr codecs with several compressors", ErrorCode::Unsupported);
}

std::vector<std::string> string_names(const json& names, const std::string& where) {
    std::vector<std::string> out;
    if (names.is_null() || (names.is_array() && std::all_of(names.begin(), names.end(), [](const json& n) { return n.is_null(); })))
        return out;
    if (!names.is_array()) fail(where, "Zarr dimension names are not a list");
    for (const json& n : names) {
        if (!n.is_string()) fail(where, "Zarr dimension names " + quote(names.dump()) + " are not all names");
        out.push_back(n.get<std::string>());
    }
    return out;
}

}  // namespace

zarr::Array zarr::parse_array(const fs::path& folder, const json* v3_meta) {
    Array a;
    a.folder = folder;
    if (v3_meta) {
        const std::string where = (folder / "zarr.json").string();
        const json& m = *v3_meta;
        a.format = 3;
        a.shape = extents(m.value("shape", json()), "shape", 0, where);
        const json grid = m.value("chunk_grid", json());
        if (grid.value("name", "") != "regular") fail(where, "Zarr chunk_grid " + quote(grid.dump()) + " is not regular", ErrorCode::Unsupported);
        a.chunks = extents(grid.value("configuration", json::object()).value("chunk_shape", json()), "chunk_shape", 1, where);
        v3_dtype(a, m.value("data_type", json()), where);
        const json keys = m.value("chunk_key_encoding", json::object());
        const std::string kind = keys.value("name", std::string("default"));
        if (kind != "default" && kind != "v2") fail(where, "Zarr chunk_key_encoding " + quote(kind), ErrorCode::Unsupported);
        a.v3_prefix = kind == "default";
        const std::string sep = keys.value("configuration", json::object()).value("separator", std::string(a.v3_prefix ? "/" : "."));
        if (sep != "/" && sep != ".") fail(where, "Zarr chunk key separator " + quote(sep));
        a.separator = sep[0];
        if (a.chunks.size() != a.shape.size()) fail(where, "Zarr chunk_shape and shape differ in rank");
        v3_codecs(a, m.value("codecs", json()), false, where);
        parse_fill(a, m.value("fill_value", json()), where);
        a.names = string_names(m.value("dimension_names", json()), where);
    } else {
        const std::string where = (folder / ".zarray").string();
        const json m = read_json(folder / ".zarray");
        if (!m.is_object()) fail(where, "Zarr .zarray is not a JSON object");
        a.shape = extents(m.value("shape", json()), "shape", 0, where);
        a.chunks = extents(m.value("chunks", json()), "chunks", 1, where);
        if (a.chunks.size() != a.shape.size()) fail(where, "Zarr chunks and shape differ in rank");
        v2_dtype(a, m.value("dtype", json()), where);
        a.dtype = m["dtype"].get<std::string>();
        const json compressor = m.value("compressor", json());
        if (!compressor.is_null()) a.codecs.push_back(zarr::parse_codec(compressor, false, where));
        const json filters = m.value("filters", json());
        if (!filters.is_null() && !(filters.is_array() && filters.empty()))
            fail(where, "Zarr filters " + quote(filters.dump()) + " are not read", ErrorCode::Unsupported);
        if (m.value("order", std::string("C")) != "C")
            fail(where, "Zarr order " + quote(m.value("order", json()).dump()) + " (only \"C\" is read)", ErrorCode::Unsupported);
        const std::string sep = m.value("dimension_separator", std::string("."));
        if (sep != "/" && sep != ".") fail(where, "Zarr dimension_separator " + quote(sep));
        a.separator = sep[0];
        parse_fill(a, m.value("fill_value", json()), where);
        std::error_code ec;
        if (fs::exists(folder / ".zattrs", ec)) {  // xarray's dimension names
            const json attrs = read_json(folder / ".zattrs");
            if (attrs.is_object()) a.names = string_names(attrs.value("_ARRAY_DIMENSIONS", json()), (folder / ".zattrs").string());
        }
    }
    for (std::int64_t n : a.shape)
        if (n == 0) fail(folder.string(), "Zarr array of no voxels (an extent of 0)", ErrorCode::Unsupported);
    if (!a.names.empty() && a.names.size() != a.shape.size())
        fail(folder.string(), "Zarr dimension names " + std::to_string(a.names.size()) + " for " + std::to_string(a.shape.size()) + " dimensions");
    return a;
}

// The kind of each axis from its name (OME-NGFF, v3 dimension_names,
// xarray); a 3-D array without names is z, y, x and a 2-D one y, x; more
// dimensions without names are refused, never guessed.
std::vector<AxisKind> zarr::axis_kinds(const std::vector<std::string>& names, std::size_t rank, const std::string& where) {
    if (names.empty()) {
        if (rank == 3) return {AxisKind::Z, AxisKind::Y, AxisKind::X};
        if (rank == 2) return {AxisKind::Y, AxisKind::X};
        fail(where, std::to_string(rank) + "-D array without axis names (kdskip reads a 3-D one as z, y, x; name the "
                                           "axes of others: OME-NGFF axes, dimension_names, _ARRAY_DIMENSIONS)", ErrorCode::Unsupported);
    }
    if (names.size() != rank)
        fail(where, std::to_string(names.size()) + " axis names for a " + std::to_string(rank) + "-D array");
    std::vector<AxisKind> out;
    for (const std::string& n : names) {
        const std::string l = ascii_lower(n);
        if (l == "x") out.push_back(AxisKind::X);
        else if (l == "y") out.push_back(AxisKind::Y);
        else if (l == "z") out.push_back(AxisKind::Z);
        else if (l == "c" || l == "channel") out.push_back(AxisKind::Channel);
        else if (l == "t" || l == "time") out.push_back(AxisKind::Time);
        else fail(where, "axis " + quote(n) + " is not one kdskip reads (x, y, z, c, t)", ErrorCode::Unsupported);
        if (std::count(out.begin(), out.end(), out.back()) > 1) fail(where, "axis " + quote(n) + " twice");
    }
    if (std::count(out.begin(), out.end(), AxisKind::X) == 0 || std::count(out.begin(), out.end(), AxisKind::Y) == 0)
        fail(where, "Zarr array without x and y axes", ErrorCode::Unsupported);
    return out;
}

VolumeFileInfo zarr::array_info(std::string format, const Array& a, const std::vector<AxisKind>& kinds, const std::array<double, 3>& spacing) {
    VolumeFileInfo info{.format = std::move(format), .axes = {}, .type = a.type, .spacing = spacing};
    for (std::size_t d = 0; d < kinds.size(); ++d) info.axes.push_back({kinds[d], a.shape[d]});
    return info;
}

namespace {

std::string chunk_key(const Array& a, const std::vector<std::int64_t>& grid) {
    std::string key = a.v3_prefix ? "c" : "";
    for (std::size_t d = 0; d < grid.size(); ++d) {
        if (d || a.v3_prefix) key += a.separator;
        key += std::to_string(grid[d]);
    }
    return key.empty() ? "0" : key;
}

// Finds each chunk's stored bytes: a file of its own, or a range of its shard.
class ChunkSource {
public:
    ChunkSource(const Array& a, std::uint64_t chunk_bytes, const std::string& where) : a_(a), chunk_bytes_(chunk_bytes) {
        for (std::size_t d = 0; d < a.shard.size(); ++d) {
            ratio_.push_back(a.shard[d] / a.chunks[d]);
            per_shard_ = checked_product(per_shard_, std::uint64_t(ratio_.back()), where, "the chunks of a shard");
        }
        checked_product(per_shard_, 16, where, "the shard index");
    }
    std::uint64_t index_bytes() const { return a_.shard.empty() ? 0 : per_shard_ * 16 + (a_.index_crc ? 4 : 0); }

    // The bytes of chunk `grid`, or nothing (the fill value); `where` names it.
    std::optional<std::vector<std::byte>> read(const std::vector<std::int64_t>& grid, std::string& where) {
        if (a_.shard.empty()) {
            const fs::path path = a_.folder / chunk_key(a_, grid);
            where = path.string();
            std::error_code ec;
            if (!fs::exists(path, ec)) return std::nullopt;
            return range(path, 0, checked_file_size(path, where), where);
        }
        std::vector<std::int64_t> outer(grid.size());
        std::uint64_t inner = 0;
        for (std::size_t d = 0; d < grid.size(); ++d) outer[d] = grid[d] / ratio_[d], inner = inner * ratio_[d] + grid[d] % ratio_[d];
        const fs::path path = a_.folder / chunk_key(a_, outer);
        where = path.string() + " (chunk " + std::to_string(inner) + " of the shard)";
        if (path != shard_path_) load_index(path);
        if (index_.empty()) return std::nullopt;
        const std::uint64_t offset = index_[2 * inner], size = index_[2 * inner + 1];
        if (offset == kNoChunk && size == kNoChunk) return std::nullopt;
        if (offset > shard_size_ || size > shard_size_ - offset) fail(where, "shard index points past the end of the shard");
        return range(path, offset, size, where);
    }

private:
    std::vector<std::byte> range(const fs::path& path, std::uint64_t offset, std::uint64_t size, const std::string& where) const {
        // No codec doubles a chunk: a larger file is not one (and would be
        // read into memory whole).
        if (size > 2 * chunk_bytes_ + 4096)
            fail(where, "chunk of " + std::to_string(size) + " bytes stored, more than any encoding of its " +
                            std::to_string(chunk_bytes_) + " bytes");
        return read_bytes(path, offset, size);
    }
    void load_index(const fs::path& path) {
        shard_path_ = path;
        index_.clear();
        std::error_code ec;
        if (!fs::exists(path, ec)) return;
        shard_size_ = checked_file_size(path, path.string());
        const std::uint64_t n = index_bytes();
        if (shard_size_ < n) fail(path.string(), "truncated shard: shorter than its index of " + std::to_string(n) + " bytes");
        std::vector<std::byte> raw = read_bytes(path, a_.index_at_end ? shard_size_ - n : 0, n);
        if (a_.index_crc) zarr::decode(std::array{Codec::Crc32c}, raw, raw.data(), raw.size() - 4, path.string() + " (shard index)");
        index_.resize(2 * per_shard_);
        std::memcpy(index_.data(), raw.data(), 16 * per_shard_);
        to_host_order(reinterpret_cast<std::byte*>(index_.data()), 16 * per_shard_, 8, true);
    }

    const Array& a_;
    std::uint64_t chunk_bytes_;
    std::vector<std::int64_t> ratio_;
    std::uint64_t per_shard_ = 1;
    fs::path shard_path_;
    std::uint64_t shard_size_ = 0;
    std::vector<std::uint64_t> index_;
};

}  // namespace

// Reads the plane `plane` picks of `a` (axes `kinds`): the chunks it
// touches, one at a time, each decoded whole and its in-bounds part copied.
Volume zarr::read_plane(const Array& a, const std::vector<AxisKind>& kinds, const Plane& plane, const std::array<double, 3>& spacing,
                  const LoadOptions& options, const std::string& where) {
    const std::size_t rank = a.shape.size(), width = scalar_size(a.type);
    Dims dims{1, 1, 1};
    std::vector<std::int64_t> lo(rank), hi(rank), stride(rank, 0);
    for (std::size_t d = 0; d < rank; ++d) {
        const AxisKind k = kinds[d];
        const std::int64_t pick = k == AxisKind::Channel ? plane.channel : k == AxisKind::Time ? plane.time : -1;
        lo[d] = pick < 0 ? 0 : pick;
        hi[d] = pick < 0 ? a.shape[d] : pick + 1;
        if (pick < 0) dims[k == AxisKind::X ? 0 : k == AxisKind::Y ? 1 : 2] = a.shape[d];
    }
    const std::size_t out_bytes = voxel_bytes(dims, a.type, where);
    for (std::size_t d = 0; d < rank; ++d)
        if (kinds[d] == AxisKind::X || kinds[d] == AxisKind::Y || kinds[d] == AxisKind::Z)
            stride[d] = kinds[d] == AxisKind::X ? 1 : kinds[d] == AxisKind::Y ? dims[0] : dims[0] * dims[1];
    std::uint64_t chunk_elems = 1, chunk_count = 1;
    for (std::size_t d = 0; d < rank; ++d) {
        chunk_elems = checked_product(chunk_elems, std::uint64_t(a.chunks[d]), where, "the chunk shape");
        chunk_count = checked_product(chunk_count, std::uint64_t((hi[d] - 1) / a.chunks[d] - lo[d] / a.chunks[d] + 1), where, "the chunk count");
    }
    // The plane first (what --max-memory is about), then one chunk: chunks
    // are decoded one at a time, their stored bytes at most about twice
    // their size (ChunkSource::range).
    check_memory(out_bytes, options, where, describe(dims, a.type));
    const std::uint64_t chunk_bytes = checked_product(chunk_elems, width, where, "the chunk shape");
    check_memory(chunk_bytes, options, where, "one Zarr chunk (" + std::to_string(chunk_elems) + " voxels)");
    if (chunk_count > kMaxChunks)
        fail(where, "the plane needs " + std::to_string(chunk_count) + " Zarr chunks, more than kdskip reads (" +
                        std::to_string(kMaxChunks) + "): rechunk the array", ErrorCode::Unsupported);
    ChunkSource source(a, chunk_bytes, where);
    check_memory(source.index_bytes(), options, where, "a shard index");
    std::shared_ptr<std::byte> out = allocate_voxels(out_bytes, where);
    std::vector<std::byte> chunk(chunk_bytes);
    std::vector<std::int64_t> grid(rank), pos(rank);
    for (std::size_t d = 0; d < rank; ++d) grid[d] = lo[d] / a.chunks[d];
    std::string chunk_where;
    bool filled = false;  // the buffer holds the fill value (of the last missing chunk)
    for (bool more = true; more;) {
        if (auto stored = source.read(grid, chunk_where)) {
            zarr::decode(a.codecs, *stored, chunk.data(), chunk.size(), chunk_where);
            to_host_order(chunk.data(), chunk.size(), width, a.little_endian);
            filled = false;
        } else if (!filled) {
            for (std::size_t i = 0; i < chunk.size(); i += width) std::memcpy(chunk.data() + i, a.fill.data(), width);
            filled = true;
        }
        // The in-bounds part of the chunk: [b, e) along each axis.
        std::vector<std::int64_t> b(rank), e(rank);
        for (std::size_t d = 0; d < rank; ++d) {
            b[d] = std::max(lo[d], grid[d] * a.chunks[d]);
            e[d] = std::min(hi[d], (grid[d] + 1) * a.chunks[d]);
        }
        pos = b;
        const std::size_t last = rank - 1;
        for (bool rows = true; rows;) {
            std::uint64_t src = 0;
            std::int64_t dst = 0;
            for (std::size_t d = 0; d < rank; ++d) {
                src = src * a.chunks[d] + (pos[d] - grid[d] * a.chunks[d]);
                dst += (pos[d] - lo[d]) * stride[d];
            }
            const std::int64_t run = e[last] - b[last];
            std::byte* to = out.get() + dst * width;
            const std::byte* from = chunk.data() + src * width;
            if (stride[last] == 1) std::memcpy(to, from, run * width);
            else for (std::int64_t i = 0; i < run; ++i) std::memcpy(to + i * stride[last] * width, from + i * width, width);
            rows = false;
            for (std::size_t d = last; d-- > 0;)
                if (++pos[d] < e[d]) { rows = true; break; } else pos[d] = b[d];
        }
        more = false;
        for (std::size_t d = rank; d-- > 0;)
            if (++grid[d] <= (hi[d] - 1) / a.chunks[d]) { more = true; break; } else grid[d] = lo[d] / a.chunks[d];
    }
    return Volume::adopt(dims, a.type, std::move(out), spacing);
}

namespace {

// A group that is no OME-Zarr image: its arrays listed, and a refusal.
[[noreturn]] void refuse_group(const fs::path& folder, const std::string& format, const LoadOptions& options) {
    VolumeFileInfo info{.format = format, .axes = {}};
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(folder, ec)) {
        const fs::path p = entry.path();
        if (!fs::exists(p / ".zarray", ec) && !fs::exists(p / "zarr.json", ec)) continue;
        names.push_back(p.filename().string());
    }
    std::sort(names.begin(), names.end());
    for (const std::string& name : names) {
        std::string what;
        try {
            const fs::path p = folder / name;
            const json m = fs::exists(p / "zarr.json", ec) ? read_json(p / "zarr.json") : json();
            if (m.is_object() && m.value("node_type", "") != "array") continue;
            const Array a = parse_array(p, m.is_object() ? &m : nullptr);
            for (std::int64_t s : a.shape) {
                if (!what.empty()) what += 'x';
                what += std::to_string(s);
            }
            what += " " + a.dtype;
        } catch (const std::exception&) {
            what = "not readable";
        }
        info.details.push_back("array " + quote(name) + ": " + what);
    }
    pick_plane(folder.string(), info, options);
    fail(folder.string(), "a Zarr group, not an array: give the folder of one of its " + std::to_string(info.details.size()) +
                              " arrays (kdskip info lists them)", ErrorCode::Argument);
}

}  // namespace

bool is_zarr_store(const fs::path& folder) {
    std::error_code ec;
    return fs::exists(folder / ".zarray", ec) || fs::exists(folder / ".zgroup", ec) || fs::exists(folder / "zarr.json", ec);
}

Volume load_zarr(const fs::path& folder, const LoadOptions& options) {
    const std::string where = folder.string();
    try {
        std::error_code ec;
        if (fs::exists(folder / "zarr.json", ec)) {
            const json m = read_json(folder / "zarr.json");
            const std::string meta = (folder / "zarr.json").string();
            if (!m.is_object() || m.value("zarr_format", json()) != 3) fail(meta, "not Zarr v3 metadata (zarr_format 3)");
            const std::string node = m.value("node_type", std::string());
            if (node == "group") {
                const json attrs = m.value("attributes", json::object());
                const json ome = attrs.is_object() ? attrs.value("ome", json::object()) : json::object();
                if (ome.is_object() && ome.contains("multiscales"))
                    return zarr::load_ome(folder, ome["multiscales"], "OME-Zarr " + ome.value("version", std::string("0.5")) + " (Zarr v3)", true, options);
                refuse_group(folder, "Zarr v3 group", options);
            }
            if (node != "array") fail(meta, "Zarr node_type " + quote(node) + " (neither array nor group)");
            const Array a = parse_array(folder, &m);
            const auto kinds = axis_kinds(a.names, a.shape.size(), where);
            const Plane plane = pick_plane(where, array_info("Zarr v3 array", a, kinds, {1.0, 1.0, 1.0}), options);
            return read_plane(a, kinds, plane, {1.0, 1.0, 1.0}, options, where);
        }
        if (fs::exists(folder / ".zarray", ec)) {
            const Array a = parse_array(folder, nullptr);
            const auto kinds = axis_kinds(a.names, a.shape.size(), where);
            const Plane plane = pick_plane(where, array_info("Zarr v2 array", a, kinds, {1.0, 1.0, 1.0}), options);
            return read_plane(a, kinds, plane, {1.0, 1.0, 1.0}, options, where);
        }
        const json attrs = fs::exists(folder / ".zattrs", ec) ? read_json(folder / ".zattrs") : json::object();
        if (attrs.is_object() && attrs.contains("multiscales")) {
            const json& ms = attrs["multiscales"];
            const std::string version = ms.is_array() && !ms.empty() && ms[0].is_object() ? ms[0].value("version", std::string("0.4")) : "0.4";
            return zarr::load_ome(folder, ms, "OME-Zarr " + version + " (Zarr v2)", false, options);
        }
        refuse_group(folder, "Zarr v2 group", options);
    } catch (const json::exception& e) {  // a value of the wrong JSON type met on the way
        fail(where, "malformed Zarr metadata (" + one_line(e.what()) + ")");
    }
}

}  // namespace kdskip::io_detail
