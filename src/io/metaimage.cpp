// SPDX-License-Identifier: Apache-2.0
// MetaImage reader (ITK's MetaIO: https://itk.org/Wiki/ITK/MetaIO/Documentation):
// .mha (header and data in one file, ElementDataFile = LOCAL) and .mhd (the
// data in the file ElementDataFile names, or one file per slice: LIST, or a
// name%03d.raw pattern), raw or zlib-compressed (CompressedData), either
// byte order, 3-D or 4-D (MetaImage has no axis kinds: the fourth axis is
// time, as ITK writes a 4-D image), interleaved channels
// (ElementNumberOfChannels: c is the fastest axis). Orientation: kdskip
// renders index space, so only an identity TransformMatrix is read.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include "io/detail.hpp"
#include "io/formats.hpp"
#include "io/header_text.hpp"
#include "util/text.hpp"

namespace kdskip::io_detail {

namespace {

// Header and file list together: a LIST of one name per slice of a large
// volume fits easily.
constexpr std::uint64_t kMaxHeaderBytes = std::uint64_t{1} << 20;

struct Header {
    HeaderFields fields;  // by lower-case key
    std::string data_file;           // ElementDataFile's value (the header ends there)
    std::uint64_t data_offset = 0;   // bytes up to and including that line
    std::vector<std::string> list;   // the names after "ElementDataFile = LIST"
};

Header read_header(const fs::path& path, const std::string& where) {
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(where, "cannot open", ErrorCode::Io);
    Header h;
    std::string line;
    const auto next_line = [&] {
        return read_header_line(in, line, h.data_offset, kMaxHeaderBytes, where,
                                "MetaImage header longer than 1 MiB (no ElementDataFile line before the data?)");
    };
    for (int n = 1; next_line(); ++n) {
        if (trim(line).empty()) continue;
        const std::size_t eq = line.find('=');
        const std::string key = ascii_lower(trim(std::string_view(line).substr(0, eq)));
        if (eq == std::string::npos || key.empty())
            fail(where, "malformed MetaImage header line " + std::to_string(n) + " " + quote(line) +
                            " (expected 'Key = Value'; not a MetaImage file?)");
        const std::string value(trim(std::string_view(line).substr(eq + 1)));
        if (key == "elementdatafile") {  // the last field: the data (or the list of files) follow
            h.data_file = value;
            if (ascii_lower(value).starts_with("list"))
                while (next_line())
                    if (!trim(line).empty()) h.list.emplace_back(trim(line));
            return h;
        }
        if (!h.fields.emplace(key, value).second)
            fail(where, "MetaImage field " + quote(trim(std::string_view(line).substr(0, eq))) + " appears twice");
    }
    fail(where, "MetaImage header has no ElementDataFile line (truncated header, or not a MetaImage file?)");
}

// MetaIO's element types; MET_LONG and MET_ULONG are 4 bytes there
// (MET_ValueTypeSize), MET_LONG_LONG 8.
ScalarType element_type(const std::string& where, const std::string& value) {
    static const std::map<std::string, ScalarType, std::less<>> kTypes = {
        {"MET_UCHAR", ScalarType::UInt8},   {"MET_CHAR", ScalarType::Int8},    {"MET_USHORT", ScalarType::UInt16},
        {"MET_SHORT", ScalarType::Int16},   {"MET_INT", ScalarType::Int32},    {"MET_LONG", ScalarType::Int32},
        {"MET_FLOAT", ScalarType::Float32}, {"MET_DOUBLE", ScalarType::Float64},
    };
    if (const auto it = kTypes.find(value); it != kTypes.end()) return it->second;
    static const std::map<std::string, const char*, std::less<>> kRefused = {
        {"MET_UINT", "uint32"},        {"MET_ULONG", "uint32"},        {"MET_LONG_LONG", "int64"},
        {"MET_ULONG_LONG", "uint64"},  {"MET_ASCII_CHAR", "text"},     {"MET_STRING", "text"},
    };
    const auto it = kRefused.find(value);
    fail(where, "unsupported MetaImage ElementType " + quote(value) + (it != kRefused.end() ? std::string(" (") + it->second + ")" : "") +
                    "; supported: MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_INT, MET_LONG (int32), MET_FLOAT, MET_DOUBLE",
         ErrorCode::Unsupported);
}

// Where the data is, and how it is split.
struct DataFiles {
    std::vector<fs::path> files;  // one (LOCAL: the header itself), or one per slice or 3-D block
    bool local = false;
    int file_dims = 0;            // LIST / pattern: the dimensions each file holds
};

// "name%03d.raw 1 10 1 [2]": the files name%03d.raw with 1, 2, ..., 10; or
// nullopt when the value is not of that form.
std::optional<DataFiles> pattern_files(const std::string& where, const std::string& value, const fs::path& folder,
                                       std::uint64_t most) {
    std::vector<std::string_view> w = words(value);
    if (value.find('%') == std::string::npos || w.size() < 4) return std::nullopt;
    std::vector<std::int64_t> n;  // min, max, step[, file dims], from the end
    for (std::size_t k = w.size() - 1; k > 0 && n.size() < 4; --k) {
        const auto v = number<std::int64_t>(w[k]);
        if (!v) break;
        n.insert(n.begin(), *v);
    }
    if (n.size() < 3) return std::nullopt;
    // The name: all words before the numbers, with their spaces.
    const std::size_t name_words = w.size() - n.size();
    const std::string_view name(w[0].data(), static_cast<std::size_t>(w[name_words - 1].data() + w[name_words - 1].size() - w[0].data()));
    DataFiles out;
    if (n.size() == 4) out.file_dims = static_cast<int>(std::clamp<std::int64_t>(n.back(), -1, 100));
    // Exactly one %d (flags 0, a width up to 9), since the name is untrusted text.
    const std::size_t pct = name.find('%');
    std::size_t k = pct + 1;
    const bool zeros = k < name.size() && name[k] == '0';
    k += zeros;
    int width = 0;
    for (; k < name.size() && std::isdigit(static_cast<unsigned char>(name[k])) && width < 10; ++k) width = width * 10 + (name[k] - '0');
    if (k >= name.size() || name[k] != 'd' || width > 9 || name.find('%', k) != std::string_view::npos)
        fail(where, "MetaImage ElementDataFile pattern " + quote(name) + " is not of the form name%03d.raw (one %d)",
             ErrorCode::Unsupported);
    const std::int64_t lo = n[0], hi = n[1], step = n[2];
    if (step <= 0 || hi < lo || lo < 0)
        fail(where, "bad MetaImage ElementDataFile pattern numbers " + quote(value) + " (need 0 <= min <= max, step > 0)");
    if (static_cast<std::uint64_t>((hi - lo) / step) >= most)
        fail(where, "MetaImage ElementDataFile pattern " + quote(value) + " names more files than DimSize needs");
    for (std::int64_t j = 0; j <= (hi - lo) / step; ++j) {
        std::string digits = std::to_string(lo + j * step);
        if (digits.size() < static_cast<std::size_t>(width)) digits.insert(0, std::size_t(width) - digits.size(), zeros ? '0' : ' ');
        out.files.push_back(folder / (std::string(name.substr(0, pct)) + digits + std::string(name.substr(k + 1))));
    }
    return out;
}

DataFiles data_files(const std::string& where, const fs::path& header_path, const Header& h, int ndims,
                     std::uint64_t most) {
    const fs::path folder = header_path.parent_path();
    const std::string lower = ascii_lower(h.data_file);
    DataFiles out;
    if (lower == "local") {
        out.files = {header_path};
        out.local = true;
        return out;
    }
    if (lower.starts_with("list")) {
        // "LIST", "LIST 2", "LIST 2D": the dimensions of each file (default NDims - 1).
        std::string_view rest = trim(std::string_view(lower).substr(4));
        if (rest.ends_with('d')) rest.remove_suffix(1);
        out.file_dims = ndims - 1;
        if (!rest.empty()) {
            const auto d = number<int>(rest);
            if (!d) fail(where, "bad MetaImage ElementDataFile " + quote(h.data_file) + " (expected LIST, or LIST 2D)");
            out.file_dims = *d;
        }
        if (h.list.size() > most)
            fail(where, "MetaImage ElementDataFile LIST names " + std::to_string(h.list.size()) + " files, more than DimSize needs");
        for (const std::string& name : h.list) out.files.push_back(fs::path(name).is_relative() ? folder / name : fs::path(name));
        return out;
    }
    if (auto pattern = pattern_files(where, h.data_file, folder, most)) {
        if (pattern->file_dims == 0) pattern->file_dims = ndims - 1;
        return *pattern;
    }
    if (h.data_file.empty()) fail(where, "MetaImage ElementDataFile is empty");
    const fs::path file(h.data_file);
    out.files = {file.is_relative() ? folder / file : file};
    return out;
}

}  // namespace

Volume load_metaimage(const fs::path& path, const LoadOptions& options) {
    const std::string where = path.string();
    checked_file_size(path, where);
    const Header h = read_header(path, where);
    const auto field = [&](const char* key) { return find_field(h.fields, key); };
    const auto required = [&](const char* key, const char* name) -> const std::string& {
        if (const std::string* v = field(key)) return *v;
        fail(where, std::string("MetaImage header has no ") + name + " field");
    };
    const auto flag = [&](const char* key, const char* name, bool fallback) {
        const std::string* v = field(key);
        if (!v) return fallback;
        const std::string s = ascii_lower(*v);
        if (s == "true" || s == "t" || s == "1") return true;
        if (s == "false" || s == "f" || s == "0") return false;
        fail(where, std::string("MetaImage ") + name + " " + quote(*v) + " is not True or False");
    };
    // `n` numbers of a field ("DimSize = 64 64 32").
    const auto numbers = [&](const std::string& value, const char* name, std::size_t n) {
        std::vector<double> out;
        for (std::string_view w : words(value)) {
            const auto v = number<double>(w);
            if (!v) fail(where, std::string("MetaImage ") + name + " " + quote(value) + " are not numbers");
            out.push_back(*v);
        }
        if (out.size() != n)
            fail(where, std::string("MetaImage ") + name + " " + quote(value) + " does not give " + std::to_string(n) + " values");
        return out;
    };

    if (const std::string* object = field("objecttype"); object && ascii_lower(*object) != "image")
        fail(where, "MetaImage ObjectType " + quote(*object) + " is not supported (only Image)", ErrorCode::Unsupported);
    const auto ndims = number<int>(required("ndims", "NDims"));
    if (!ndims) fail(where, "MetaImage NDims " + quote(required("ndims", "NDims")) + " is not a number");
    if (*ndims != 3 && *ndims != 4)
        fail(where, "MetaImage NDims " + std::to_string(*ndims) + " is not supported (need 3, or 4 with time as the fourth axis)",
             ErrorCode::Unsupported);
    const std::size_t nd = static_cast<std::size_t>(*ndims);
    std::vector<std::int64_t> size;  // x, y, z[, t]
    for (std::string_view w : words(required("dimsize", "DimSize"))) {
        const auto v = number<std::int64_t>(w);
        if (!v) fail(where, "MetaImage DimSize " + quote(required("dimsize", "DimSize")) + " are not whole numbers");
        size.push_back(*v);
    }
    if (size.size() != nd)
        fail(where, "MetaImage DimSize " + quote(required("dimsize", "DimSize")) + " does not give " + std::to_string(nd) + " values");
    const Dims dims{size[0], size[1], size[2]};
    const std::int64_t times = nd == 4 ? size[3] : 1;
    if (times < 1 || times > kMaxAxisExtent) fail(where, "bad MetaImage DimSize: " + std::to_string(times) + " time steps");
    const ScalarType type = element_type(where, required("elementtype", "ElementType"));
    std::int64_t channels = 1;
    if (const std::string* v = field("elementnumberofchannels")) {
        const auto c = number<std::int64_t>(*v);
        if (!c || *c < 1 || *c > kMaxAxisExtent) fail(where, "bad MetaImage ElementNumberOfChannels " + quote(*v));
        channels = *c;
    }
    if (!flag("binarydata", "BinaryData", true))
        fail(where, "MetaImage with BinaryData = False (text voxels) is not supported: write it binary", ErrorCode::Unsupported);
    const bool msb = field("binarydatabyteordermsb") ? flag("binarydatabyteordermsb", "BinaryDataByteOrderMSB", false)
                                                     : flag("elementbyteordermsb", "ElementByteOrderMSB", false);
    const bool compressed = flag("compresseddata", "CompressedData", false);

    // kdskip renders the voxels in index space: a rotated or flipped grid
    // would be shown other than its writer meant.
    for (const char* key : {"transformmatrix", "rotation", "orientation"})
        if (const std::string* v = field(key)) {
            const std::vector<double> m = numbers(*v, "TransformMatrix", nd * nd);
            for (std::size_t i = 0; i < nd * nd; ++i)
                if (!(std::abs(m[i] - (i % (nd + 1) == 0 ? 1.0 : 0.0)) <= 1e-6))
                    fail(where, "MetaImage TransformMatrix " + quote(*v) + " is not the identity: kdskip reads "
                                    "index space only (resample the image to an identity direction first, e.g. "
                                    "SimpleITK's Resample or DICOMOrient)", ErrorCode::Unsupported);
        }

    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    for (const char* key : {"elementspacing", "elementsize"})
        if (const std::string* v = field(key)) {
            const std::vector<double> s = numbers(*v, key == std::string("elementspacing") ? "ElementSpacing" : "ElementSize", nd);
            spacing = {s[0], s[1], s[2]};
            if (const auto why = spacing_problem(spacing)) fail(where, "MetaImage spacing " + quote(*v) + ": " + *why);
            break;  // ElementSpacing wins: ElementSize is the voxel's extent, the spacing when absent
        }

    std::int64_t header_size = 0;
    if (const std::string* v = field("headersize")) {
        const auto n = number<std::int64_t>(*v);
        if (!n || *n < -1) fail(where, "bad MetaImage HeaderSize " + quote(*v) + " (need >= 0, or -1)");
        header_size = *n;
    }

    // The byte sizes: one voxel of all channels, one time step of them (the
    // plane read), the whole image.
    const std::size_t width = scalar_size(type);
    const std::string what = describe(dims, type) + (channels > 1 ? " of " + std::to_string(channels) + " channels" : "");
    const std::uint64_t plane = checked_product(voxel_bytes(dims, type, where), static_cast<std::uint64_t>(channels), where, what);
    const std::uint64_t total = checked_product(plane, static_cast<std::uint64_t>(times), where, "the image");
    VolumeFileInfo info = space_info("MetaImage", dims, type, spacing);
    if (nd == 4) info.axes.insert(info.axes.begin(), FileAxis{AxisKind::Time, times});
    if (channels > 1) info.axes.push_back(FileAxis{AxisKind::Channel, channels});
    const Plane pick = pick_plane(where, info, options);
    if (plane > SIZE_MAX) fail(where, what + " does not fit in memory on this machine", ErrorCode::OutOfMemory);
    // The interleaved channels and the one picked out of them at once.
    if (channels > 1) check_memory(static_cast<std::size_t>(plane + plane / std::uint64_t(channels)), options, where, what + " and one channel of it");

    const std::uint64_t most_files = checked_product(static_cast<std::uint64_t>(dims[2]), static_cast<std::uint64_t>(times), where, "the slices");
    const DataFiles data = data_files(where, path, h, *ndims, most_files);
    const VoxelLayout layout{{dims[0] * channels, dims[1], dims[2]}, type, !msb, spacing};  // the channels as a wider x
    const auto finish = [&](Volume interleaved) {
        if (channels == 1) return interleaved;
        if (VoxelProbe* probe = voxel_probe()) {  // locate_voxels: interleaved channels are no plain block
            probe->scaled = true;
            return interleaved;
        }
        const std::uint64_t c = static_cast<std::uint64_t>(channels), row = c * static_cast<std::uint64_t>(dims[0]);
        return gather_volume(interleaved.data(), VoxelLayout{dims, type, !msb, spacing}, static_cast<std::uint64_t>(pick.channel),
                             {c, row, row * static_cast<std::uint64_t>(dims[1])}, where);
    };

    if (data.files.size() == 1 && data.file_dims == 0) {  // one file holds it all
        const fs::path& file = data.files[0];
        const std::string data_where = data.local ? where : where + ": data file " + file.string();
        const std::uintmax_t file_size = checked_file_size(file, data_where);
        Payload payload{.offset = data.local ? h.data_offset : static_cast<std::uint64_t>(std::max<std::int64_t>(header_size, 0)),
                        .skip = plane * static_cast<std::uint64_t>(pick.time),
                        .gzip = compressed,
                        .zlib = compressed,
                        .whole = total};  // every time step there, whichever is read
        if (data.local && header_size > 0)
            fail(where, "MetaImage HeaderSize with ElementDataFile = LOCAL is not supported", ErrorCode::Unsupported);
        if (compressed) {
            if (header_size == -1) fail(where, "MetaImage HeaderSize -1 with CompressedData is not supported", ErrorCode::Unsupported);
            if (const std::string* v = field("compresseddatasize")) {
                const auto n = number<std::uint64_t>(*v);
                if (!n) fail(where, "bad MetaImage CompressedDataSize " + quote(*v));
                if (payload.offset > file_size || *n > file_size - payload.offset)
                    fail(data_where, "truncated: CompressedDataSize is " + std::to_string(*n) + " bytes, the file holds " +
                                         std::to_string(file_size - std::min<std::uint64_t>(payload.offset, file_size)) +
                                         " after offset " + std::to_string(payload.offset));
            }
        } else if (header_size == -1 && file_size >= total) {
            payload.offset = file_size - total;  // the data end the file
        }
        return finish(read_volume(file, data_where, payload, layout, options));
    }

    // One file per slice (file_dims 2) or per time step (3), plain data only.
    if (compressed) fail(where, "MetaImage CompressedData with ElementDataFile " + quote(h.data_file) + " is not supported", ErrorCode::Unsupported);
    if (header_size != 0) fail(where, "MetaImage HeaderSize with ElementDataFile " + quote(h.data_file) + " is not supported", ErrorCode::Unsupported);
    if (data.file_dims != 2 && !(data.file_dims == 3 && nd == 4))
        fail(where, "MetaImage ElementDataFile " + quote(h.data_file) + " with files of " + std::to_string(data.file_dims) +
                        " dimensions is not supported (2, or 3 for a 4-D image)", ErrorCode::Unsupported);
    const std::uint64_t per_plane = data.file_dims == 2 ? static_cast<std::uint64_t>(dims[2]) : 1;
    const std::uint64_t per_file = plane / per_plane;
    if (data.files.size() != per_plane * static_cast<std::uint64_t>(times))
        fail(where, "MetaImage ElementDataFile " + quote(h.data_file) + " names " + std::to_string(data.files.size()) +
                        " files, DimSize needs " + std::to_string(per_plane * static_cast<std::uint64_t>(times)));
    const std::size_t first = static_cast<std::size_t>(per_plane * static_cast<std::uint64_t>(pick.time));
    const std::string slice_what = data.file_dims == 2 ? "one slice" : "one time step";
    for (std::size_t i = first; i < first + per_plane; ++i) {
        const std::string file_where = where + ": data file " + data.files[i].string();
        const std::uintmax_t n = checked_file_size(data.files[i], file_where);
        if (n != per_file)
            fail(file_where, std::string(n < per_file ? "truncated" : "longer than expected") + ": file has " + std::to_string(n) +
                                 " bytes, expected " + std::to_string(per_file) + " for " + slice_what + " of " + what);
    }
    if (voxel_probe()) return Volume();  // locate_voxels: not one block of one file (nothing found)
    check_memory(static_cast<std::size_t>(plane), options, where, what);
    std::shared_ptr<std::byte> voxels = allocate_voxels(static_cast<std::size_t>(plane), where);
    for (std::size_t i = 0; i < per_plane; ++i)
        read_payload_into(data.files[first + i], where + ": data file " + data.files[first + i].string(), Payload{},
                          static_cast<std::size_t>(per_file), voxels.get() + i * per_file, slice_what + " of " + what);
    to_host_order(voxels.get(), static_cast<std::size_t>(plane), width, !msb);
    return finish(Volume::adopt(layout.dims, type, std::move(voxels), spacing));
}

}  // namespace kdskip::io_detail
