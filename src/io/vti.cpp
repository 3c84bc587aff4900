// SPDX-License-Identifier: Apache-2.0
// VTK XML image data (.vti) as vtkXMLImageDataWriter and ParaView write it:
// one piece, a point-data array (of one component, or the one picked with
// --channel of several) in ascii, binary (base64) or appended (raw or
// base64) form, uncompressed or zlib-compressed (vtkZLibDataCompressor's block
// header), header_type UInt32 or UInt64, either byte order. The XML is parsed
// by expat up to the AppendedData element; the appended bytes after its '_'
// are not XML and are read directly.
#include <expat.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>

#include "io/detail.hpp"
#include "io/formats.hpp"

namespace kdskip::io_detail {

namespace {

// The array kdskip reads, as its DataArray element describes it.
struct ArrayInfo {
    std::string name, type, format = "ascii";
    std::string components = "1";
    std::optional<std::string> offset;
    std::string text;  // inline data (ascii or base64)
};

// What the XML says, gathered by expat's handlers.
struct Document {
    std::optional<std::string> wanted;  // --array
    std::map<std::string, std::string> file, image;
    std::vector<std::string> path;  // the open elements
    int pieces = 0;
    std::string piece_extent;
    std::vector<std::string> point_arrays, cell_arrays;
    std::optional<ArrayInfo> chosen;
    bool collecting = false;
    bool appended = false;
    std::string appended_encoding = "base64";
    std::uint64_t appended_at = 0;  // byte offset of "<AppendedData"
    std::string error;              // set by a handler, which then stops the parser
    XML_Parser parser = nullptr;
};

std::map<std::string, std::string> attributes(const XML_Char** atts) {
    std::map<std::string, std::string> out;
    for (int i = 0; atts[i] && atts[i + 1]; i += 2) out[atts[i]] = atts[i + 1];
    return out;
}

void stop(Document& d, std::string error) {
    d.error = std::move(error);
    XML_StopParser(d.parser, XML_FALSE);
}

void on_start(void* user, const XML_Char* name_c, const XML_Char** atts) {
    auto& d = *static_cast<Document*>(user);
    const std::string name = name_c;
    const std::string parent = d.path.empty() ? "" : d.path.back();
    d.path.push_back(name);
    if (d.path.size() == 1) {
        if (name != "VTKFile") return stop(d, "not a VTK XML file (root element " + quote(name) + ", expected VTKFile)");
        d.file = attributes(atts);
    } else if (name == "ImageData" && parent == "VTKFile") {
        d.image = attributes(atts);
    } else if (name == "Piece" && parent == "ImageData") {
        ++d.pieces;
        const auto a = attributes(atts);
        if (const auto it = a.find("Extent"); it != a.end()) d.piece_extent = it->second;
    } else if (name == "DataArray" && (parent == "PointData" || parent == "CellData") && d.path.size() == 5) {
        auto a = attributes(atts);
        const std::string array_name = a.count("Name") ? a["Name"] : "";
        if (parent == "CellData") {
            d.cell_arrays.push_back(array_name);
            return;
        }
        d.point_arrays.push_back(array_name);
        if (d.chosen || (d.wanted && *d.wanted != array_name)) return;
        ArrayInfo info;
        info.name = array_name;
        info.type = a["type"];
        if (a.count("format")) info.format = a["format"];
        if (a.count("NumberOfComponents")) info.components = a["NumberOfComponents"];
        if (a.count("offset")) info.offset = a["offset"];
        d.chosen = std::move(info);
        d.collecting = true;
    } else if (name == "AppendedData" && parent == "VTKFile") {
        const auto a = attributes(atts);
        if (const auto it = a.find("encoding"); it != a.end()) d.appended_encoding = it->second;
        d.appended = true;
        d.appended_at = static_cast<std::uint64_t>(XML_GetCurrentByteIndex(d.parser));
        XML_StopParser(d.parser, XML_FALSE);  // what follows its '_' is not XML
    }
}

void on_end(void* user, const XML_Char*) {
    auto& d = *static_cast<Document*>(user);
    d.collecting = false;
    if (!d.path.empty()) d.path.pop_back();
}

void on_text(void* user, const XML_Char* s, int len) {
    auto& d = *static_cast<Document*>(user);
    if (d.collecting) d.chosen->text.append(s, static_cast<std::size_t>(len));
}

Document parse_xml(const fs::path& path, const std::string& where, const std::optional<std::string>& wanted) {
    std::unique_ptr<std::remove_pointer_t<XML_Parser>, void (*)(XML_Parser)> parser(XML_ParserCreate(nullptr), XML_ParserFree);
    if (!parser) fail(where, "cannot create the XML parser", ErrorCode::OutOfMemory);
    Document d;
    d.wanted = wanted;
    d.parser = parser.get();
    XML_SetUserData(d.parser, &d);
    XML_SetElementHandler(d.parser, on_start, on_end);
    XML_SetCharacterDataHandler(d.parser, on_text);
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(where, "cannot open", ErrorCode::Io);
    std::vector<char> buf(std::size_t{1} << 16);
    for (;;) {
        in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
        if (in.bad()) fail(where, "read error", ErrorCode::Io);
        const auto n = static_cast<int>(in.gcount());
        const bool last = n == 0;
        if (XML_Parse(d.parser, buf.data(), n, last) != XML_STATUS_OK) {
            if (!d.error.empty()) fail(where, d.error);
            if (d.appended) break;
            fail(where, "malformed XML at line " + std::to_string(XML_GetCurrentLineNumber(d.parser)) + ", column " +
                            std::to_string(XML_GetCurrentColumnNumber(d.parser)) + ": " +
                            XML_ErrorString(XML_GetErrorCode(d.parser)) + (last ? " (truncated file?)" : ""));
        }
        if (last) break;
    }
    return d;
}

ScalarType vtk_type(const std::string& where, const std::string& name) {
    static const std::map<std::string, ScalarType, std::less<>> kTypes = {
        {"Int8", ScalarType::Int8},   {"UInt8", ScalarType::UInt8},     {"Int16", ScalarType::Int16},
        {"UInt16", ScalarType::UInt16}, {"Int32", ScalarType::Int32},   {"Float32", ScalarType::Float32},
        {"Float64", ScalarType::Float64},
    };
    if (const auto it = kTypes.find(name); it != kTypes.end()) return it->second;
    fail(where, "unsupported VTK data type " + quote(name) +
                    " (supported: Int8, UInt8, Int16, UInt16, Int32, Float32, Float64)", ErrorCode::Unsupported);
}

template <class T>
std::optional<T> parse_number(std::string_view s) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    T v{};
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
    return v;
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

// Calls f(word) for each whitespace-separated word of `s` (without a list
// of them: an ascii array may hold millions).
template <class F>
void for_each_word(std::string_view s, F&& f) {
    for (std::size_t i = 0; i < s.size();) {
        while (i < s.size() && is_space(s[i])) ++i;
        std::size_t j = i;
        while (j < s.size() && !is_space(s[j])) ++j;
        if (j > i) f(s.substr(i, j - i));
        i = j;
    }
}

template <class T>
std::vector<T> numbers(const std::string& where, const std::string& what, const std::string& value, std::size_t count) {
    std::vector<T> out;
    for_each_word(value, [&](std::string_view w) {
        const auto v = parse_number<T>(w);
        if (!v || out.size() == count) fail(where, what + " " + quote(value) + " is not " + std::to_string(count) + " numbers");
        out.push_back(*v);
    });
    if (out.size() != count) fail(where, what + " " + quote(value) + " is not " + std::to_string(count) + " numbers");
    return out;
}

// A source of the array's bytes: the raw appended section of the file, or
// base64 text (inline or appended), decoded as it is read. Base64 segments
// each padded to 4 characters (the compressed header, then the blocks)
// decode one after the other.
class Bytes {
public:
    virtual ~Bytes() = default;
    virtual void read(std::byte* dst, std::size_t n) = 0;
    virtual std::uint64_t left() const = 0;  // at most this many bytes remain
};

class FileBytes final : public Bytes {
public:
    FileBytes(const fs::path& path, std::uint64_t offset, std::uint64_t file_size, std::string where)
        : in_(path, std::ios::binary), pos_(offset), size_(file_size), where_(std::move(where)) {
        if (!in_) fail(where_, "cannot open", ErrorCode::Io);
        in_.seekg(static_cast<std::streamoff>(offset));
    }
    void read(std::byte* dst, std::size_t n) override {
        if (n > left()) fail(where_, "truncated: the appended data end " + std::to_string(n - left()) + " bytes early");
        in_.read(reinterpret_cast<char*>(dst), static_cast<std::streamsize>(n));
        if (static_cast<std::size_t>(in_.gcount()) != n) fail(where_, "truncated: the file shrank while it was read");
        pos_ += n;
    }
    std::uint64_t left() const override { return pos_ < size_ ? size_ - pos_ : 0; }

private:
    std::ifstream in_;
    std::uint64_t pos_, size_;
    std::string where_;
};

class Base64Bytes final : public Bytes {
public:
    Base64Bytes(std::string_view text, std::string where) : text_(text), where_(std::move(where)) {}
    void read(std::byte* dst, std::size_t n) override {
        for (std::size_t i = 0; i < n; ++i) {
            if (have_ == next_) refill(n - i);
            dst[i] = quad_[next_++];
        }
    }
    std::uint64_t left() const override { return (text_.size() - pos_) / 4 * 3 + (have_ - next_) + 3; }

private:
    static int value(char c) {
        if (c >= 'A' && c <= 'Z') return c - 'A';
        if (c >= 'a' && c <= 'z') return c - 'a' + 26;
        if (c >= '0' && c <= '9') return c - '0' + 52;
        if (c == '+') return 62;
        if (c == '/') return 63;
        return -1;
    }
    // Decodes the next 4 characters (skipping whitespace) into 1 to 3 bytes.
    void refill(std::size_t wanted) {
        char q[4];
        int got = 0;
        while (got < 4) {
            if (pos_ == text_.size() || text_[pos_] == '<')
                fail(where_, "truncated base64 data: it ends at least " + std::to_string(wanted) + " bytes early");
            const char c = text_[pos_++];
            if (is_space(c)) continue;
            if (c != '=' && value(c) < 0)
                fail(where_, "bad base64 data: character " + quote(std::string_view(&c, 1)) + " at offset " +
                                 std::to_string(pos_ - 1));
            q[got++] = c;
        }
        const int pad = (q[3] == '=') + (q[2] == '=');
        if (q[0] == '=' || q[1] == '=' || (q[2] == '=' && q[3] != '='))
            fail(where_, "bad base64 data: misplaced '=' padding at offset " + std::to_string(pos_ - 4));
        const std::uint32_t bits = (std::uint32_t(value(q[0])) << 18) | (std::uint32_t(value(q[1])) << 12) |
                                   (pad < 2 ? std::uint32_t(value(q[2])) << 6 : 0) | (pad < 1 ? std::uint32_t(value(q[3])) : 0);
        quad_[0] = std::byte(bits >> 16);
        quad_[1] = std::byte((bits >> 8) & 0xff);
        quad_[2] = std::byte(bits & 0xff);
        have_ = 3 - pad;
        next_ = 0;
    }
    std::string_view text_;
    std::string where_;
    std::size_t pos_ = 0;
    std::array<std::byte, 3> quad_{};
    int have_ = 0, next_ = 0;
};

// Reads one header integer of `width` bytes in the file's byte order.
std::uint64_t read_uint(Bytes& in, int width, bool little) {
    std::array<std::byte, 8> b{};
    in.read(b.data(), static_cast<std::size_t>(width));
    std::uint64_t v = 0;
    for (int i = 0; i < width; ++i) {
        const auto byte = std::to_integer<std::uint64_t>(b[static_cast<std::size_t>(little ? i : width - 1 - i)]);
        v |= byte << (8 * i);
    }
    return v;
}

// The array's `size` bytes, after the header that says how many there are
// (uncompressed) or how they are cut into zlib blocks (vtkZLibDataCompressor:
// block count, block size, size of the last block if partial, then the
// compressed size of each block).
std::vector<std::byte> read_binary(Bytes& in, const std::string& where, std::size_t size, bool compressed, int width,
                                   bool little, const std::string& what, const LoadOptions& options) {
    std::vector<std::byte> out;
    if (!compressed) {
        const std::uint64_t n = read_uint(in, width, little);
        if (n != size)
            fail(where, "the array's header says " + std::to_string(n) + " bytes, expected " + std::to_string(size) +
                            " for " + what);
        check_declared(size, in.left(), kPlainExpansion, options, where, what);
        out.resize(size);
        in.read(out.data(), size);
        return out;
    }
    const std::uint64_t blocks = read_uint(in, width, little);
    const std::uint64_t block = read_uint(in, width, little);
    const std::uint64_t last = read_uint(in, width, little);
    // The blocks must add up to exactly the array: (blocks - 1) full blocks
    // and the last one, each term checked so that nothing wraps (a block of
    // 2^63 bytes must not pass as a small total).
    std::uint64_t total = 0;
    const bool adds_up = blocks == 0 ? size == 0
                         : block != 0 && last <= block && blocks - 1 <= size / block &&
                               !__builtin_add_overflow((blocks - 1) * block, last ? last : block, &total) && total == size;
    if (!adds_up)
        fail(where, "bad zlib block header: " + std::to_string(blocks) + " blocks of " + std::to_string(block) +
                        " bytes (last " + std::to_string(last) + "), expected " + std::to_string(size) + " bytes for " +
                        what);
    if (blocks > in.left() / static_cast<std::uint64_t>(width)) fail(where, "truncated: the zlib block header is cut off");
    std::vector<std::uint64_t> packed(blocks);
    std::uint64_t packed_total = 0;
    for (auto& p : packed) {
        p = read_uint(in, width, little);
        if (p > in.left() || packed_total > in.left() - p)
            fail(where, "truncated: the zlib blocks say " + std::to_string(p) + " more compressed bytes than the " +
                            std::to_string(in.left()) + " left for " + what);
        packed_total += p;
    }
    check_declared(size, packed_total, kDeflateExpansion, options, where, what);
    out.resize(size);
    std::vector<std::byte> buf;
    for (std::uint64_t b = 0; b < blocks; ++b) {
        if (packed[b] > in.left())
            fail(where, "truncated: zlib block " + std::to_string(b) + " says " + std::to_string(packed[b]) +
                            " bytes, the data end before");
        buf.resize(packed[b]);
        in.read(buf.data(), buf.size());
        const std::uint64_t want = b + 1 == blocks && last ? last : block;
        // The header check above makes every block lie inside the array; zlib
        // is never told more room than that, whatever a header says.
        if (b * block > out.size() || want > out.size() - b * block)
            fail(where, "zlib block " + std::to_string(b) + " lies outside the " + std::to_string(out.size()) +
                            "-byte array (a header check missed it)", ErrorCode::Internal);
        uLongf got = static_cast<uLongf>(want);
        const int rc = uncompress(reinterpret_cast<Bytef*>(out.data() + b * block), &got,
                                  reinterpret_cast<const Bytef*>(buf.data()), static_cast<uLong>(buf.size()));
        if (rc != Z_OK || got != want)
            fail(where, "bad zlib data in block " + std::to_string(b) + ": " +
                            (rc == Z_OK ? "it holds " + std::to_string(got) + " bytes, expected " + std::to_string(want)
                                        : rc == Z_BUF_ERROR ? std::string("longer than its block") : std::string(zError(rc))));
    }
    return out;
}

// Parses the `count` values of the array into `out`, keeping those of
// component `keep` of `components` (interleaved: the first value's
// components, then the next value's).
template <class T>
void parse_ascii_values(const std::string& where, const std::string& text, std::vector<std::byte>& out, std::size_t count,
                        std::size_t components, std::size_t keep) {
    T* dst = reinterpret_cast<T*>(out.data());
    std::size_t n = 0;
    for_each_word(text, [&](std::string_view w) {
        if (n == count) fail(where, "the ascii array holds more than the " + std::to_string(count) + " values of the extent");
        T value;
        if constexpr (std::is_floating_point_v<T>) {
            const auto v = parse_number<T>(w);
            if (!v) fail(where, "bad ascii value " + quote(w));
            value = *v;
        } else {
            const auto v = parse_number<std::int64_t>(w);
            if (!v || *v < std::numeric_limits<T>::min() || *v > std::numeric_limits<T>::max())
                fail(where, "bad ascii value " + quote(w) + " for this integer type");
            value = static_cast<T>(*v);
        }
        if (n % components == keep) dst[n / components] = value;
        ++n;
    });
    if (n != count)
        fail(where, "truncated: the ascii array holds " + std::to_string(n) + " values, expected " + std::to_string(count));
}

// Where the appended bytes begin: after the '_' that follows the
// AppendedData start tag.
std::uint64_t appended_begin(const fs::path& path, const std::string& where, std::uint64_t tag_at) {
    std::ifstream in(path, std::ios::binary);
    in.seekg(static_cast<std::streamoff>(tag_at));
    std::uint64_t pos = tag_at;
    bool in_tag = true;
    for (int c; (c = in.get()) != std::char_traits<char>::eof();) {
        ++pos;
        if (in_tag) {
            in_tag = c != '>';
        } else if (c == '_') {
            return pos;
        } else if (!is_space(static_cast<char>(c))) {
            break;
        }
    }
    fail(where, "AppendedData does not start with '_'");
}

}  // namespace

Volume load_vti(const fs::path& path, const LoadOptions& options) {
    const std::optional<std::string>& wanted = options.array;
    const std::string where = path.string();
    const std::uintmax_t file_size = checked_file_size(path, where);
    if (file_size == 0) fail(where, "empty file, expected a VTK XML file");
    const Document d = parse_xml(path, where, wanted);
    const auto attr = [&](const std::map<std::string, std::string>& m, const char* key) -> const std::string* {
        const auto it = m.find(key);
        return it == m.end() ? nullptr : &it->second;
    };
    const std::string* kind = attr(d.file, "type");
    if (!kind || *kind != "ImageData")
        fail(where, "VTK XML file of type " + quote(kind ? *kind : "") + "; kdskip reads ImageData (.vti)", ErrorCode::Unsupported);
    if (const std::string* order = attr(d.file, "byte_order"); order && *order != "LittleEndian" && *order != "BigEndian")
        fail(where, "bad byte_order " + quote(*order));
    const bool little = !attr(d.file, "byte_order") || *attr(d.file, "byte_order") == "LittleEndian";
    int width = 4;
    if (const std::string* h = attr(d.file, "header_type")) {
        if (*h != "UInt32" && *h != "UInt64") fail(where, "bad header_type " + quote(*h) + " (UInt32 or UInt64)");
        width = *h == "UInt64" ? 8 : 4;
    }
    bool compressed = false;
    if (const std::string* c = attr(d.file, "compressor"); c && !c->empty()) {
        if (*c != "vtkZLibDataCompressor")
            fail(where, "unsupported compressor " + quote(*c) + " (supported: none, vtkZLibDataCompressor)", ErrorCode::Unsupported);
        compressed = true;
    }
    const std::string* whole = attr(d.image, "WholeExtent");
    if (!whole) fail(where, "no ImageData element with a WholeExtent");
    const auto extent = numbers<std::int64_t>(where, "WholeExtent", *whole, 6);
    Dims dims{};
    for (int a = 0; a < 3; ++a) {
        std::int64_t span = 0;  // (without overflow: the extent's numbers may be anything)
        if (extent[2 * a + 1] < extent[2 * a] || __builtin_sub_overflow(extent[2 * a + 1], extent[2 * a], &span))
            fail(where, "bad WholeExtent " + quote(*whole) + ": axis " + "xyz"[a] + " ends before it begins or spans more than 2^63 voxels");
        if (span >= kMaxAxisExtent)
            fail(where, "bad WholeExtent " + quote(*whole) + ": " + std::to_string(span) + " + 1 voxels on axis " +
                            "xyz"[a] + " (limit " + std::to_string(kMaxAxisExtent) + ")");
        dims[a] = span + 1;
    }
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    if (const std::string* s = attr(d.image, "Spacing")) {
        const auto v = numbers<double>(where, "Spacing", *s, 3);
        // 0 is VTK's "unset"; a negative spacing is a flipped axis, its length the spacing.
        for (int a = 0; a < 3; ++a) spacing[a] = v[a] != 0 ? std::abs(v[a]) : 1.0;
        if (const auto why = spacing_problem(spacing)) fail(where, "Spacing " + quote(*s) + ": " + *why);
    }
    if (d.pieces == 0) fail(where, "ImageData without a Piece (truncated file?)");
    if (d.pieces > 1)
        fail(where, "ImageData in " + std::to_string(d.pieces) + " pieces; kdskip reads one-piece files", ErrorCode::Unsupported);
    if (numbers<std::int64_t>(where, "Piece Extent", d.piece_extent, 6) != extent)
        fail(where, "the Piece's Extent " + quote(d.piece_extent) + " is not the WholeExtent " + quote(*whole),
             ErrorCode::Unsupported);

    if (!d.chosen) {
        std::string names;
        for (const auto& n : d.point_arrays) names += (names.empty() ? "" : ", ") + quote(n);
        if (wanted && !d.point_arrays.empty())
            fail(where, "no PointData array named " + quote(*wanted) + " (it has " + names + ")", ErrorCode::Argument);
        std::string cells;
        for (const auto& n : d.cell_arrays) cells += (cells.empty() ? "" : ", ") + quote(n);
        fail(where, "no PointData arrays" + (cells.empty() ? std::string() : " (its CellData arrays " + cells +
                                                                                  " hold cell values; kdskip reads point data)"));
    }
    const ArrayInfo& a = *d.chosen;
    const std::string array_where = where + ": array " + quote(a.name);
    const auto components = parse_number<std::int64_t>(a.components);
    if (!components || *components < 1 || *components > kMaxAxisExtent)
        fail(array_where, "bad NumberOfComponents " + quote(a.components));
    const ScalarType type = vtk_type(array_where, a.type);
    const std::size_t size = voxel_bytes(dims, type, where);
    const std::string what = describe(dims, type);
    // The components of a point are interleaved: axes z, y, x, c.
    VolumeFileInfo info = space_info("VTK image data", dims, type, spacing);
    if (*components > 1) info.axes.push_back({AxisKind::Channel, *components});
    info.details.push_back("array " + quote(a.name) + (d.point_arrays.size() > 1 ? " (others: --array NAME)" : ""));
    const Plane plane = pick_plane(where, info, options);
    const auto channels = static_cast<std::size_t>(*components);
    const std::size_t all = static_cast<std::size_t>(checked_product(size, channels, where, "the array's size"));
    const std::string all_what = channels == 1 ? what : what + " x " + a.components + " components";

    std::vector<std::byte> data;
    if (a.format == "ascii") {
        const std::size_t count = all / scalar_size(type);  // values, every component
        if (a.text.size() + 1 < 2 * count)  // each value at least a character and a separator
            fail(array_where, "truncated: the ascii array is too short for the " + std::to_string(count) + " values of the extent");
        check_memory(size, options, where, what);
        data.resize(size);
        dispatch_scalar(type, [&](auto t) {
            parse_ascii_values<decltype(t)>(array_where, a.text, data, count, channels, static_cast<std::size_t>(plane.channel));
        });
        return Volume(dims, type, std::move(data), spacing);  // already host order
    }
    // Binary data: the whole array, then its picked component.
    if (channels > 1) check_memory(checked_sum(all, size, where, "the array and its component"), options, where,
                                   all_what + " and one component of it");
    if (a.format == "binary") {
        Base64Bytes in(a.text, array_where);
        data = read_binary(in, array_where, all, compressed, width, little, all_what, options);
    } else if (a.format == "appended") {
        if (!d.appended) fail(array_where, "is appended, but the file has no AppendedData (truncated file?)");
        const auto offset = a.offset ? parse_number<std::uint64_t>(*a.offset) : std::nullopt;
        if (!offset) fail(array_where, "appended array without a valid offset");
        const std::uint64_t begin = appended_begin(path, where, d.appended_at);
        if (d.appended_encoding == "raw") {
            if (*offset > file_size - begin) fail(array_where, "offset " + *a.offset + " lies past the end of the file (truncated?)");
            FileBytes in(path, begin + *offset, file_size, array_where);
            data = read_binary(in, array_where, all, compressed, width, little, all_what, options);
        } else if (d.appended_encoding == "base64") {
            check_memory(static_cast<std::size_t>(file_size - begin), options, where, "the appended base64 data");
            std::string text(static_cast<std::size_t>(file_size - begin), '\0');
            std::ifstream f(path, std::ios::binary);
            f.seekg(static_cast<std::streamoff>(begin));
            f.read(text.data(), static_cast<std::streamsize>(text.size()));
            if (*offset > text.size()) fail(array_where, "offset " + *a.offset + " lies past the end of the file (truncated?)");
            Base64Bytes in(std::string_view(text).substr(static_cast<std::size_t>(*offset)), array_where);
            data = read_binary(in, array_where, all, compressed, width, little, all_what, options);
        } else {
            fail(where, "unsupported AppendedData encoding " + quote(d.appended_encoding) + " (raw or base64)", ErrorCode::Unsupported);
        }
    } else {
        fail(array_where, "unsupported format " + quote(a.format) + " (ascii, binary or appended)", ErrorCode::Unsupported);
    }
    to_host_order(data, scalar_size(type), little);
    if (channels == 1) return Volume(dims, type, std::move(data), spacing);
    const std::uint64_t c = channels;
    return gather_volume(data.data(), VoxelLayout{dims, type, true, spacing}, static_cast<std::uint64_t>(plane.channel),
                         {c, c * std::uint64_t(dims[0]), c * std::uint64_t(dims[0] * dims[1])}, where);
}

}  // namespace kdskip::io_detail
