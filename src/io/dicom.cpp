// SPDX-License-Identifier: Apache-2.0
// DICOM series through GDCM: a folder of slice files (grouped by Series
// Instance UID, one series picked), or one file (multi-frame, or a single
// slice). GDCM decodes every transfer syntax it was built with (JPEG
// baseline and lossless, JPEG-LS, JPEG 2000, RLE) behind one API; the
// geometry is read here from the headers, so that every refusal (mixed
// orientations, gaps, duplicates) names what is wrong.
//
// Slices are ordered along the normal of their orientation (the cross
// product of the row and column directions of Image Orientation (Patient)),
// by their Image Position (Patient) projected on it: x runs along a row, y
// down the columns, z along the normal. The orientation itself is not kept
// (kdskip volumes have none).
#include <gdcmBitmap.h>
#include <gdcmReader.h>
#include <gdcmSequenceOfFragments.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>
#include <gdcmUIDs.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <set>

#include "io/detail.hpp"
#include "io/formats.hpp"

namespace kdskip::io_detail {

namespace {

using Vec3 = std::array<double, 3>;

Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

std::string format_number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

std::string format_vec(const Vec3& v) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%g, %g, %g)", v[0], v[1], v[2]);
    return buf;
}

// GDCM reports what it works around on stderr; a library prints nothing.
void silence_gdcm() {
    static std::once_flag once;
    std::call_once(once, [] {
        gdcm::Trace::DebugOff();
        gdcm::Trace::WarningOff();
        gdcm::Trace::ErrorOff();
    });
}

// The text of an element (trailing spaces and NULs, the DICOM padding,
// removed); nullopt if it is absent or empty.
std::optional<std::string> text(const gdcm::DataSet& ds, gdcm::Tag tag) {
    if (!ds.FindDataElement(tag)) return std::nullopt;
    const gdcm::ByteValue* bv = ds.GetDataElement(tag).GetByteValue();
    if (!bv || !bv->GetPointer() || bv->GetLength() == 0) return std::nullopt;
    std::string s(bv->GetPointer(), bv->GetLength());
    const std::size_t end = s.find_last_not_of(std::string(" \0", 2));
    const std::size_t begin = s.find_first_not_of(' ');
    if (end == std::string::npos || begin > end) return std::nullopt;
    return s.substr(begin, end - begin + 1);
}

std::string tag_name(gdcm::Tag tag, const char* name) {
    char buf[64];
    std::snprintf(buf, sizeof buf, " (%04x,%04x)", tag.GetGroup(), tag.GetElement());
    return name + std::string(buf);
}

// The numbers of a decimal (DS) or integer (IS) string element, `count` of
// them (backslash-separated); nullopt if absent; refused if malformed.
std::optional<std::vector<double>> numbers(const gdcm::DataSet& ds, gdcm::Tag tag, const char* name,
                                           std::size_t count, const std::string& where) {
    const auto s = text(ds, tag);
    if (!s) return std::nullopt;
    std::vector<double> out;
    std::size_t pos = 0;
    while (pos <= s->size() && out.size() <= count) {
        std::size_t end = s->find('\\', pos);
        if (end == std::string::npos) end = s->size();
        std::size_t b = pos, e = end;
        while (b < e && (*s)[b] == ' ') ++b;
        while (e > b && ((*s)[e - 1] == ' ' || (*s)[e - 1] == '\0')) --e;
        if (b < e && (*s)[b] == '+') ++b;
        double v = 0;
        const auto [stop, ec] = std::from_chars(s->data() + b, s->data() + e, v);
        if (b == e || ec != std::errc() || stop != s->data() + e || !std::isfinite(v)) {
            out.clear();
            break;
        }
        out.push_back(v);
        pos = end + 1;
    }
    if (out.size() != count)
        fail(where, "DICOM " + tag_name(tag, name) + " " + quote(*s) + " is not " + std::to_string(count) +
                        (count == 1 ? " number" : " numbers"));
    return out;
}

std::optional<double> number(const gdcm::DataSet& ds, gdcm::Tag tag, const char* name, const std::string& where) {
    const auto v = numbers(ds, tag, name, 1, where);
    return v ? std::optional<double>((*v)[0]) : std::nullopt;
}

// An unsigned short (US) element: GDCM holds binary values in the host's
// byte order whatever the transfer syntax.
std::optional<unsigned> ushort_value(const gdcm::DataSet& ds, gdcm::Tag tag) {
    if (!ds.FindDataElement(tag)) return std::nullopt;
    const gdcm::ByteValue* bv = ds.GetDataElement(tag).GetByteValue();
    if (!bv || !bv->GetPointer() || bv->GetLength() < 2) return std::nullopt;
    std::uint16_t v = 0;
    std::memcpy(&v, bv->GetPointer(), 2);
    return v;
}

// The items of a sequence element (functional groups), kept alive with it.
struct Items {
    gdcm::SmartPointer<gdcm::SequenceOfItems> sq;
    std::size_t size() const { return sq ? sq->GetNumberOfItems() : 0; }
    const gdcm::DataSet* item(std::size_t i) const {  // 0-based
        return i < size() ? &sq->GetItem(i + 1).GetNestedDataSet() : nullptr;
    }
};

Items items(const gdcm::DataSet* ds, gdcm::Tag tag) {
    Items out;
    if (ds && ds->FindDataElement(tag)) out.sq = ds->GetDataElement(tag).GetValueAsSQ();
    return out;
}

// Tags read.
const gdcm::Tag kSeriesUid(0x0020, 0x000e), kSeriesDescription(0x0008, 0x103e), kModality(0x0008, 0x0060),
    kRows(0x0028, 0x0010), kColumns(0x0028, 0x0011), kBitsAllocated(0x0028, 0x0100), kBitsStored(0x0028, 0x0101),
    kPixelRepresentation(0x0028, 0x0103), kSamplesPerPixel(0x0028, 0x0002), kPhotometric(0x0028, 0x0004),
    kNumberOfFrames(0x0028, 0x0008), kPosition(0x0020, 0x0032), kOrientation(0x0020, 0x0037),
    kPixelSpacing(0x0028, 0x0030), kSliceThickness(0x0018, 0x0050), kSpacingBetweenSlices(0x0018, 0x0088),
    kRescaleIntercept(0x0028, 0x1052), kRescaleSlope(0x0028, 0x1053), kTemporalPosition(0x0020, 0x0100),
    kPixelData(0x7fe0, 0x0010),
    // Functional groups of the enhanced (multi-frame) objects, and the
    // sequences in them that hold the per-frame geometry and rescale.
    kSharedGroups(0x5200, 0x9229), kPerFrameGroups(0x5200, 0x9230), kPlanePosition(0x0020, 0x9113),
    kPlaneOrientation(0x0020, 0x9116), kPixelMeasures(0x0028, 0x9110), kValueTransformation(0x0028, 0x9145);

// One z slice: a frame of a file.
struct Slice {
    std::size_t file = 0;  // index into the series' files
    unsigned frame = 0;
    std::optional<Vec3> position;
    std::optional<std::array<double, 6>> orientation;
    std::optional<std::array<double, 2>> pixel_spacing;  // DICOM's order: between rows (y), between columns (x)
    std::optional<double> thickness, between;
    double slope = 1, intercept = 0;
    std::string temporal;  // Temporal Position Identifier, "" if none
};

// What the header of one DICOM image file says.
struct FileHeader {
    fs::path path;
    std::uint64_t size = 0;
    std::string series_uid, description, modality, photometric, syntax;
    std::uint64_t pixel_offset = 0;  // where the value of Pixel Data starts
    unsigned rows = 0, columns = 0, frames = 1, bits_allocated = 0, bits_stored = 0, pixel_representation = 0,
             samples = 1;
    bool compressed = false;
    std::vector<Slice> slices;  // one per frame (Slice::file not set yet)
};

// A value of frame `k` from its functional groups (per-frame, then shared),
// else the top-level element, as `read` gets it from a data set.
template <class Read>
auto grouped(const gdcm::DataSet& ds, const Items& per_frame, const Items& shared, std::size_t k, gdcm::Tag group,
             Read read) -> decltype(read(ds)) {
    for (const gdcm::DataSet* g : {per_frame.item(k), shared.item(0)})
        if (const gdcm::DataSet* in = items(g, group).item(0))
            if (auto v = read(*in)) return v;
    return read(ds);
}

// The header of `path` (nothing of its pixel data is read), or nullopt if
// GDCM does not read it as a DICOM image (no Rows and Columns: DICOMDIR,
// structured reports, other files).
// Little-endian integers of a file read at positions, for the checks below.
struct Bytes {
    std::ifstream in;
    std::uint64_t size;
    bool read(std::uint64_t at, unsigned char* out, std::size_t n) {
        return at + n <= size && in.seekg(std::streamoff(at)) && in.read(reinterpret_cast<char*>(out), std::streamsize(n));
    }
};
// The value representations DICOM defines (GDCM asserts on others).
bool known_vr(const unsigned char* p) {
    static constexpr std::string_view kVRs =
        "AE AS AT CS DA DS DT FL FD IS LO LT OB OD OF OL OV OW PN SH SL SQ SS ST SV TM UC UI UL UN UR US UT UV";
    for (std::size_t i = 0; i + 2 <= kVRs.size(); i += 3)
        if (kVRs[i] == char(p[0]) && kVRs[i + 1] == char(p[1])) return true;
    return false;
}
std::uint32_t le16(const unsigned char* p) { return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8; }
std::uint32_t le32(const unsigned char* p) { return le16(p) | le16(p + 2) << 16; }
bool long_form(const std::string& vr) {  // VRs with a 4-byte length after 2 reserved bytes
    for (const char* v : {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "UC", "UR", "UT", "UN", "SV", "UV"})
        if (vr == v) return true;
    return false;
}

// Whether `path` is a DICOM Part 10 file: "DICM" after the 128-byte
// preamble. Files without it (old ACR-NEMA ones, and every file that is not
// DICOM) are not handed to GDCM, which guesses at them along paths of
// assertions that, as Debian builds it, abort the process. Of a Part 10
// file the element lengths are checked against the file first, as far as
// they can be told without parsing values: GDCM aborts when the file meta
// group runs past the end, and allocates (and zero-fills) each element's
// declared length before it reads it, up to 4 GiB from a corrupt length.
bool is_part10(const fs::path& path, std::uint64_t size, const std::string& where) {
    Bytes f{std::ifstream(path, std::ios::binary), size};
    unsigned char h[12];
    if (!f.read(128, h, 4) || std::memcmp(h, "DICM", 4) != 0) return false;
    const auto malformed = [&](const std::string& what, std::uint64_t at) {
        fail(where, "malformed DICOM file: " + what + " at byte " + std::to_string(at));
    };
    // The file meta group: Explicit VR Little Endian, whatever follows.
    std::uint64_t at = 132;
    std::string syntax;
    while (f.read(at, h, 8) && le16(h) == 0x0002) {
        const std::string vr{char(h[4]), char(h[5])};
        std::uint64_t length = le16(h + 6), header = 8;
        if (long_form(vr)) {
            if (!f.read(at + 8, h + 8, 4)) break;
            length = le32(h + 8);
            header = 12;
        }
        if (!known_vr(h + 4) || length == 0xffffffff || at + header + length > size)
            malformed("a file meta element (group 0002) that runs past the end or is not Explicit VR", at);
        if (le16(h + 2) == 0x0010) {  // Transfer Syntax UID
            std::vector<unsigned char> uid(length);
            if (length && !f.read(at + header, uid.data(), length)) break;
            syntax.assign(uid.begin(), uid.end());
            while (!syntax.empty() && (syntax.back() == '\0' || syntax.back() == ' ')) syntax.pop_back();
        }
        at += header + length;
    }
    if (at + 8 > size) malformed("file meta information without a data set after it", at);
    // The data set, element by element, into sequences and items rather
    // than over them (so nested lengths are checked too), the fragments of
    // encapsulated pixel data over. Deflated and big-endian data sets, and
    // what follows an undefined-length UN (implicit VR inside explicit),
    // are left to GDCM.
    if (syntax == "1.2.840.10008.1.2.1.99" || syntax == "1.2.840.10008.1.2.2") return true;
    const bool implicit = syntax == "1.2.840.10008.1.2";
    // What the walk is inside: sequences, their items, encapsulated pixel
    // data (whose items are fragments, stepped over), each ending at a
    // delimiter (kOpen) or at a byte.
    constexpr std::uint64_t kOpen = ~std::uint64_t{0};
    enum class Kind { Sequence, Item, Fragments };
    struct Open {
        Kind kind;
        std::uint64_t end;
    };
    std::vector<Open> open;
    const auto close_ended = [&] {
        while (!open.empty() && open.back().end != kOpen && at >= open.back().end) {
            if (at > open.back().end) malformed("an element that runs past the end of its sequence or item", at);
            open.pop_back();
        }
    };
    while (at < size) {  // (to the last byte: GDCM asserts on a few bytes left over)
        close_ended();
        if (!f.read(at, h, 8)) malformed("an element cut short", at);
        const std::uint32_t group = le16(h), element = le16(h + 2), length32 = le32(h + 4);
        const Kind inside = open.empty() ? Kind::Item : open.back().kind;  // (the data set: as an item)
        if (group == 0xfffe) {
            if (element == 0xe000 && inside != Kind::Item) {  // an item, or a fragment
                if (inside == Kind::Fragments || length32 != 0xffffffff) {
                    if (at + 8 + length32 > size) malformed("an item that runs past the end", at);
                    if (inside == Kind::Fragments) {
                        at += 8 + length32;
                        continue;
                    }
                }
                open.push_back({Kind::Item, length32 == 0xffffffff ? kOpen : at + 8 + length32});
            } else if (element == 0xe00d && inside == Kind::Item && !open.empty() && open.back().end == kOpen &&
                       length32 == 0) {
                open.pop_back();
            } else if (element == 0xe0dd && inside != Kind::Item && open.back().end == kOpen && length32 == 0) {
                open.pop_back();
            } else {
                malformed("a misplaced or unknown item tag", at);
            }
            at += 8;
            continue;
        }
        if (inside != Kind::Item) malformed("an element outside an item", at);
        std::uint64_t length = length32, header = 8;
        bool sequence = implicit && length32 == 0xffffffff;  // (undefined lengths in implicit VR: sequences)
        if (!implicit) {
            const std::string vr{char(h[4]), char(h[5])};
            if (!known_vr(h + 4)) malformed("an element without a known VR", at);
            length = le16(h + 6);
            if (long_form(vr)) {
                if (!f.read(at + 8, h + 8, 4)) malformed("an element cut short", at);
                length = le32(h + 8);
                header = 12;
            }
            if (vr == "UN" && length == 0xffffffff) return true;  // (implicit VR inside: GDCM's to read)
            sequence = vr == "SQ";
        }
        if (group == 0x7fe0 && element == 0x0010 && length == 0xffffffff) {
            open.push_back({Kind::Fragments, kOpen});
            at += header;
            continue;
        }
        if (length == 0xffffffff && !sequence) malformed("an element of undefined length that is not a sequence", at);
        if (length != 0xffffffff && at + header + length > size)
            malformed("an element of " + std::to_string(length) + " bytes that runs past the end", at);
        if (sequence) {
            open.push_back({Kind::Sequence, length == 0xffffffff ? kOpen : at + header + length});
            at += header;
        } else {
            at += header + length;
        }
    }
    close_ended();
    if (!open.empty()) malformed("a sequence or item not closed by the end of the file", at);
    return true;
}

std::optional<FileHeader> read_header(const fs::path& path, const LoadOptions& options) {
    const std::string where = path.string();
    if (!is_part10(path, checked_file_size(path, where), where)) return std::nullopt;
    gdcm::Reader reader;
    reader.SetFileName(path.c_str());
    bool ok = false;
    try {
        // Up to the pixel data's value, which is skipped: the stream then
        // stands at its first byte.
        ok = reader.ReadUpToTag(kPixelData, {kPixelData});
    } catch (const std::exception&) {
        ok = false;
    }
    if (!ok) return std::nullopt;
    const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
    FileHeader h;
    const auto rows = ushort_value(ds, kRows), columns = ushort_value(ds, kColumns);
    h.size = checked_file_size(path, where);
    h.pixel_offset = reader.GetStreamCurrentPosition();
    // (Read to the end without finding Pixel Data: not an image.)
    if (!rows || !columns || h.pixel_offset >= h.size) return std::nullopt;
    h.path = path;
    h.rows = *rows;
    h.columns = *columns;
    if (h.rows == 0 || h.columns == 0) fail(where, "DICOM image of " + std::to_string(h.rows) + " rows and " +
                                                       std::to_string(h.columns) + " columns");
    h.series_uid = text(ds, kSeriesUid).value_or("");
    h.description = text(ds, kSeriesDescription).value_or("");
    h.modality = text(ds, kModality).value_or("");
    h.photometric = text(ds, kPhotometric).value_or("MONOCHROME2");
    h.bits_allocated = ushort_value(ds, kBitsAllocated).value_or(0);
    h.bits_stored = ushort_value(ds, kBitsStored).value_or(h.bits_allocated);
    h.pixel_representation = ushort_value(ds, kPixelRepresentation).value_or(0);
    h.samples = ushort_value(ds, kSamplesPerPixel).value_or(1);
    const gdcm::TransferSyntax ts = reader.GetFile().GetHeader().GetDataSetTransferSyntax();
    // (A deflated data set: stream positions are in the inflated bytes.)
    h.compressed = ts.IsEncapsulated() || ts.IsEncoded();
    gdcm::UIDs name;
    h.syntax = ts.GetString() && name.SetFromUID(ts.GetString()) && name.GetName() ? name.GetName() : "unknown transfer syntax";
    if (const auto frames = number(ds, kNumberOfFrames, "Number of Frames", where)) {
        if (!(*frames >= 1 && *frames <= double(kMaxAxisExtent) && *frames == std::floor(*frames)))
            fail(where, "DICOM Number of Frames " + format_number(*frames) + " is not a count of frames");
        h.frames = unsigned(*frames);
    }
    // A frame takes at least 8 bytes of the file (the item of its first
    // fragment, compressed; its pixels, uncompressed): a small file cannot
    // declare a frame table of gigabytes.
    if (h.frames > (h.size - h.pixel_offset) / 8 && h.frames > 1)
        fail(where, "DICOM Number of Frames " + std::to_string(h.frames) + " is more than the file's " +
                        std::to_string(h.size) + " bytes hold");
    check_memory(checked_product(h.frames, sizeof(Slice), where, "the frame table"), options, where,
                 "the table of its " + std::to_string(h.frames) + " frames");
    const Items per_frame = items(&ds, kPerFrameGroups), shared = items(&ds, kSharedGroups);
    if (per_frame.size() != 0 && per_frame.size() != h.frames)
        fail(where, "DICOM file of " + std::to_string(h.frames) + " frames with " + std::to_string(per_frame.size()) +
                        " per-frame functional groups");
    const auto position = [&](const gdcm::DataSet& d) { return numbers(d, kPosition, "Image Position (Patient)", 3, where); };
    const auto orientation = [&](const gdcm::DataSet& d) {
        return numbers(d, kOrientation, "Image Orientation (Patient)", 6, where);
    };
    const auto pixel_spacing = [&](const gdcm::DataSet& d) { return numbers(d, kPixelSpacing, "Pixel Spacing", 2, where); };
    const auto thickness = [&](const gdcm::DataSet& d) { return number(d, kSliceThickness, "Slice Thickness", where); };
    const auto between = [&](const gdcm::DataSet& d) {
        return number(d, kSpacingBetweenSlices, "Spacing Between Slices", where);
    };
    const auto slope = [&](const gdcm::DataSet& d) { return number(d, kRescaleSlope, "Rescale Slope", where); };
    const auto intercept = [&](const gdcm::DataSet& d) { return number(d, kRescaleIntercept, "Rescale Intercept", where); };
    const std::string temporal = text(ds, kTemporalPosition).value_or("");
    // A multi-frame file's top-level position is that of its first frame
    // only: later frames have one only in their functional groups.
    const bool top_position_is_every_frames = h.frames == 1;
    for (unsigned k = 0; k < h.frames; ++k) {
        Slice s;
        s.frame = k;
        if (const gdcm::DataSet* in = items(per_frame.item(k), kPlanePosition).item(0))
            if (const auto p = position(*in)) s.position = Vec3{(*p)[0], (*p)[1], (*p)[2]};
        if (!s.position && top_position_is_every_frames)
            if (const auto p = position(ds)) s.position = Vec3{(*p)[0], (*p)[1], (*p)[2]};
        if (const auto o = grouped(ds, per_frame, shared, k, kPlaneOrientation, orientation)) {
            s.orientation.emplace();
            std::copy(o->begin(), o->end(), s.orientation->begin());
        }
        if (const auto p = grouped(ds, per_frame, shared, k, kPixelMeasures, pixel_spacing))
            s.pixel_spacing = std::array<double, 2>{(*p)[0], (*p)[1]};
        s.thickness = grouped(ds, per_frame, shared, k, kPixelMeasures, thickness);
        s.between = grouped(ds, per_frame, shared, k, kPixelMeasures, between);
        s.slope = grouped(ds, per_frame, shared, k, kValueTransformation, slope).value_or(1.0);
        s.intercept = grouped(ds, per_frame, shared, k, kValueTransformation, intercept).value_or(0.0);
        s.temporal = temporal;
        h.slices.push_back(s);
        if (k == 0 && per_frame.size() == 0 && h.frames > 1) {
            // Without functional groups every frame has the first one's values.
            h.slices.resize(h.frames, s);
            for (unsigned j = 0; j < h.frames; ++j) h.slices[j].frame = j;
            break;
        }
    }
    return h;
}

// A series: its files, and its slices in the files' order.
struct Series {
    std::string uid;
    std::vector<FileHeader> files;
    std::size_t slice_count() const {
        std::size_t n = 0;
        for (const FileHeader& f : files) n += f.slices.size();
        return n;
    }
    std::string summary(std::size_t index) const {
        const FileHeader& f = files.front();
        return std::to_string(index) + ": " + (uid.empty() ? "(no Series Instance UID)" : uid) + ", " +
               (f.description.empty() ? "(no description)" : f.description) + ", " + std::to_string(f.rows) + " x " +
               std::to_string(f.columns) + " x " + std::to_string(slice_count()) + ", " +
               (f.modality.empty() ? "(no modality)" : f.modality);
    }
};

// Every DICOM image file of a folder (regular files not hidden), grouped
// by series, the series sorted by UID: the numbers --series takes.
std::vector<Series> scan_folder(const fs::path& folder, const std::string& where, const LoadOptions& options) {
    std::error_code ec;
    std::vector<fs::path> names;
    for (const auto& entry : fs::directory_iterator(folder, ec)) {
        std::error_code entry_ec;
        if (!entry.path().filename().string().starts_with(".") && entry.is_regular_file(entry_ec))
            names.push_back(entry.path());
    }
    if (ec) fail(where, "cannot list the folder: " + ec.message(), ErrorCode::Io);
    std::sort(names.begin(), names.end());
    std::map<std::string, Series> by_uid;
    for (const fs::path& name : names)
        if (auto h = read_header(name, options)) {
            Series& s = by_uid[h->series_uid];
            s.uid = h->series_uid;
            for (Slice& slice : h->slices) slice.file = s.files.size();
            s.files.push_back(std::move(*h));
        }
    std::vector<Series> out;
    for (auto& [uid, s] : by_uid) out.push_back(std::move(s));
    return out;
}

// The series options.series names, or the only one; a refusal listing them
// otherwise.
const Series& pick_series(const std::vector<Series>& all, const std::string& where, const LoadOptions& options) {
    std::string list;
    for (std::size_t i = 0; i < all.size(); ++i) list += (i ? "; " : "") + all[i].summary(i);
    const std::string how = "pick one with --series UID or --series N (Python: series=), N from 0 to " +
                            std::to_string(all.size() - 1);
    if (!options.series) {
        if (all.size() == 1) return all.front();
        VolumeFileInfo info{.format = "DICOM folder of " + std::to_string(all.size()) + " series", .axes = {}};
        for (std::size_t i = 0; i < all.size(); ++i) info.details.push_back(all[i].summary(i));
        pick_plane(where, info, options);  // (inspect_volume stops here, with the list)
        fail(where, std::to_string(all.size()) + " DICOM series (" + list + "): " + how, ErrorCode::Argument);
    }
    const std::string& want = *options.series;
    for (const Series& s : all)
        if (!want.empty() && s.uid == want) return s;
    std::size_t n = 0;
    const auto [end, ec] = std::from_chars(want.data(), want.data() + want.size(), n);
    if (!want.empty() && ec == std::errc() && end == want.data() + want.size() && n < all.size()) return all[n];
    fail(where, "--series " + quote(want) + " is neither the UID nor the number of one of its " +
                    std::to_string(all.size()) + " DICOM series (" + list + "): " + how, ErrorCode::Argument);
}

// The sample type GDCM decodes a file's pixels to.
ScalarType stored_type(const FileHeader& f) {
    const std::string where = f.path.string();
    if (f.samples != 1)
        fail(where, "DICOM image of " + std::to_string(f.samples) + " samples per pixel (" + f.photometric +
                        ", RGB or other colour); kdskip reads greyscale", ErrorCode::Unsupported);
    if (f.photometric == "MONOCHROME1")
        fail(where, "DICOM MONOCHROME1 image (white is the lowest value); kdskip reads MONOCHROME2 only",
             ErrorCode::Unsupported);
    if (f.photometric != "MONOCHROME2")
        fail(where, "DICOM photometric interpretation " + quote(f.photometric) + "; kdskip reads greyscale (MONOCHROME2)",
             ErrorCode::Unsupported);
    if (f.pixel_representation > 1) fail(where, "DICOM Pixel Representation " + std::to_string(f.pixel_representation));
    const bool is_signed = f.pixel_representation == 1;
    if (f.bits_stored == 0 || f.bits_stored > f.bits_allocated)
        fail(where, "DICOM Bits Stored " + std::to_string(f.bits_stored) + " with Bits Allocated " +
                        std::to_string(f.bits_allocated));
    switch (f.bits_allocated) {
        case 8: return is_signed ? ScalarType::Int8 : ScalarType::UInt8;
        case 16: return is_signed ? ScalarType::Int16 : ScalarType::UInt16;
        case 32:
            if (is_signed) return ScalarType::Int32;
            if (f.bits_stored < 32) return ScalarType::Int32;  // (every value fits)
            break;
        default: break;
    }
    fail(where, "DICOM pixels of " + std::to_string(f.bits_allocated) + " bits allocated, " +
                    (is_signed ? "signed" : "unsigned") +
                    "; kdskip reads 8- and 16-bit integers and 32-bit signed integers",
         ErrorCode::Unsupported);
}

// The stored values a file's pixels may take (Bits Stored, Pixel Representation).
std::pair<std::int64_t, std::int64_t> stored_range(const FileHeader& f) {
    const unsigned bits = f.bits_stored;
    if (f.pixel_representation == 1) return {-(std::int64_t{1} << (bits - 1)), (std::int64_t{1} << (bits - 1)) - 1};
    return {0, (std::int64_t{1} << bits) - 1};
}

// The type of the rescaled values (stored * slope + intercept) of every
// slice, decided from the headers alone (so that inspect tells it): with
// slopes of 1 and integer intercepts the smallest of uint8, int8, uint16,
// int16, int32 that holds every value the stored bits allow; else float32
// where it holds each of those values exactly as computed in double (tried
// for 16 stored bits or fewer and up to 16 different slope/intercept pairs),
// else float64.
ScalarType output_type(const std::vector<const Slice*>& slices, const FileHeader& f) {
    const auto [lo, hi] = stored_range(f);
    bool integral = true;
    std::set<std::pair<double, double>> rescales;
    for (const Slice* s : slices) {
        integral = integral && s->slope == 1.0 && s->intercept == std::floor(s->intercept) && std::abs(s->intercept) < 0x1p40;
        rescales.insert({s->slope, s->intercept});
    }
    if (integral) {
        double out_lo = std::numeric_limits<double>::infinity(), out_hi = -out_lo;
        for (const auto& [slope, intercept] : rescales) {
            out_lo = std::min(out_lo, double(lo) + intercept);
            out_hi = std::max(out_hi, double(hi) + intercept);
        }
        const std::pair<ScalarType, std::pair<double, double>> kinds[] = {
            {ScalarType::UInt8, {0, 255}}, {ScalarType::Int8, {-128, 127}}, {ScalarType::UInt16, {0, 65535}},
            {ScalarType::Int16, {-32768, 32767}}, {ScalarType::Int32, {-2147483648.0, 2147483647.0}}};
        for (const auto& [type, range] : kinds)
            if (out_lo >= range.first && out_hi <= range.second) return type;
        return ScalarType::Float64;  // (integers of up to 41 bits: exact)
    }
    if (f.bits_stored > 16 || rescales.size() > 16) return ScalarType::Float64;
    for (const auto& [slope, intercept] : rescales)
        for (std::int64_t v = lo; v <= hi; ++v) {
            const double d = double(v) * slope + intercept;
            if (double(float(d)) != d) return ScalarType::Float64;
        }
    return ScalarType::Float32;
}

struct Geometry {
    std::vector<const Slice*> order;  // z = 0 first
    Vec3 spacing{1.0, 1.0, 1.0};
};

bool same(double a, double b, double tolerance) { return std::abs(a - b) <= tolerance; }

// The slices of one volume in z order and its spacing, checked: one
// orientation and pixel spacing, positions evenly spaced along the normal.
Geometry geometry(const Series& series, std::vector<const Slice*> slices, const std::string& where) {
    const auto slice_name = [&](const Slice* s) {
        const FileHeader& f = series.files[s->file];
        return f.frames > 1 ? f.path.string() + " (frame " + std::to_string(s->frame) + ")" : f.path.string();
    };
    const Slice& first = *slices.front();
    for (const Slice* s : slices) {
        if (s->orientation.has_value() != first.orientation.has_value() ||
            (s->orientation && !std::equal(s->orientation->begin(), s->orientation->end(), first.orientation->begin(),
                                           [](double a, double b) { return same(a, b, 1e-4); })))
            fail(where, "DICOM series of mixed orientations: " + slice_name(s) + " and " + slice_name(&first) +
                            " differ in Image Orientation (Patient) (0020,0037); kdskip reads one orientation per volume",
                 ErrorCode::Unsupported);
        if (s->pixel_spacing.has_value() != first.pixel_spacing.has_value() ||
            (s->pixel_spacing && !(same((*s->pixel_spacing)[0], (*first.pixel_spacing)[0], 1e-6) &&
                                   same((*s->pixel_spacing)[1], (*first.pixel_spacing)[1], 1e-6))))
            fail(where, "DICOM series of mixed pixel spacings: " + slice_name(s) + " and " + slice_name(&first) +
                            " differ in Pixel Spacing (0028,0030)", ErrorCode::Unsupported);
    }
    Geometry g;
    if (first.pixel_spacing) g.spacing = {(*first.pixel_spacing)[1], (*first.pixel_spacing)[0], 1.0};
    // Direction cosines: row (x) and column (y); identity where absent.
    Vec3 row{1, 0, 0}, column{0, 1, 0};
    if (first.orientation) {
        const auto& o = *first.orientation;
        row = {o[0], o[1], o[2]};
        column = {o[3], o[4], o[5]};
        if (!same(dot(row, row), 1, 1e-3) || !same(dot(column, column), 1, 1e-3) || !same(dot(row, column), 0, 1e-3))
            fail(where, slice_name(&first) + ": DICOM Image Orientation (Patient) " + format_vec(row) + " " +
                            format_vec(column) + " is not two perpendicular unit vectors");
    }
    const Vec3 normal = cross(row, column);
    const auto thickness = [](const Slice& s) {
        // The distance between planes, else their thickness, else 1.
        for (const auto& v : {s.between, s.thickness})
            if (v && *v > 0) return *v;
        return 1.0;
    };
    const bool positioned = std::all_of(slices.begin(), slices.end(), [](const Slice* s) { return s->position.has_value(); });
    if (!positioned) {
        // Slices without positions: those of one multi-frame file, in frame
        // order, or a lone slice.
        if (slices.size() > 1 && !std::all_of(slices.begin(), slices.end(), [&](const Slice* s) { return s->file == first.file; }))
            fail(where, slice_name(*std::find_if(slices.begin(), slices.end(),
                                                 [](const Slice* s) { return !s->position; })) +
                            ": DICOM slice without Image Position (Patient) (0020,0032): cannot order the slices");
        std::sort(slices.begin(), slices.end(), [](const Slice* a, const Slice* b) { return a->frame < b->frame; });
        g.order = std::move(slices);
        g.spacing[2] = thickness(first);
        return g;
    }
    std::vector<std::pair<double, const Slice*>> along;
    for (const Slice* s : slices) along.push_back({dot(*s->position, normal), s});
    std::stable_sort(along.begin(), along.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [d, s] : along) g.order.push_back(s);
    if (along.size() == 1) {
        g.spacing[2] = thickness(first);
        return g;
    }
    // The expected gap is the median one (a missing slice stands out from
    // it); the spacing, once every gap is within 1 % (or 1e-3 mm) of it,
    // their mean.
    std::vector<double> gaps;
    for (std::size_t i = 1; i < along.size(); ++i) gaps.push_back(along[i].first - along[i - 1].first);
    std::nth_element(gaps.begin(), gaps.begin() + std::ptrdiff_t(gaps.size() / 2), gaps.end());
    const double median = gaps[gaps.size() / 2];
    const double tolerance = std::max(1e-3, 0.01 * median);
    const double step = (along.back().first - along.front().first) / double(along.size() - 1);
    const Vec3& p0 = *along.front().second->position;
    for (std::size_t i = 1; i < along.size(); ++i) {
        const Slice* a = along[i - 1].second;
        const Slice* b = along[i].second;
        const double gap = along[i].first - along[i - 1].first;
        if (gap <= 1e-3)
            fail(where, "DICOM slices at the same position " + format_vec(*b->position) + ": " + slice_name(a) + " and " +
                            slice_name(b) + " (a series of several volumes? kdskip reads one)");
        if (!same(gap, median, tolerance))
            fail(where, "DICOM slices unevenly spaced: " + format_number(gap) + " mm between " + format_vec(*a->position) +
                            " (" + slice_name(a) + ") and " + format_vec(*b->position) + " (" + slice_name(b) +
                            "), " + format_number(median) + " mm between most slices (a missing slice?)");
        // Positions off the normal line: a sheared volume (gantry tilt).
        const Vec3 d{(*b->position)[0] - p0[0], (*b->position)[1] - p0[1], (*b->position)[2] - p0[2]};
        if (!same(dot(d, row), 0, tolerance) || !same(dot(d, column), 0, tolerance))
            fail(where, "DICOM slice positions are not along the slice normal (" + slice_name(b) + " at " +
                            format_vec(*b->position) + "): a sheared volume (gantry tilt?), which kdskip does not resample",
                 ErrorCode::Unsupported);
    }
    if (!(step > 0)) fail(where, "DICOM slices all at one position");
    g.spacing[2] = step;
    return g;
}

// The slices of the series, and its time steps (Temporal Position
// Identifier) if it has several: each one volume.
std::vector<std::vector<const Slice*>> time_steps(const Series& series, const std::string& where) {
    std::map<std::string, std::vector<const Slice*>> by_time;
    const auto key = [](const std::string& t) {  // numbers in numeric order
        return std::string(std::max<std::size_t>(t.size(), 12) - t.size(), ' ') + t;
    };
    for (const FileHeader& f : series.files)
        for (const Slice& s : f.slices) by_time[key(s.temporal)].push_back(&s);
    std::vector<std::vector<const Slice*>> out;
    for (auto& [t, slices] : by_time) {
        if (!out.empty() && slices.size() != out.front().size())
            fail(where, "DICOM series of " + std::to_string(by_time.size()) +
                            " time steps (Temporal Position Identifier (0020,0100)) of different slice counts");
        out.push_back(std::move(slices));
    }
    return out;
}

// RLE Lossless: one fragment per frame, each a 64-byte header (the number
// of segments, one per byte of a sample, and where each starts) and the
// segments. GDCM's decoder trusts the header and reads outside the
// fragment on a corrupt one (found by fuzz_dicom): checked here.
void check_rle(const gdcm::DataElement& pixel_data, const FileHeader& f) {
    const std::string where = f.path.string();
    const gdcm::SequenceOfFragments* fragments = pixel_data.GetSequenceOfFragments();
    if (!fragments || fragments->GetNumberOfFragments() != f.frames)
        fail(where, "RLE pixel data of " + std::to_string(fragments ? fragments->GetNumberOfFragments() : 0) +
                        " fragments for " + std::to_string(f.frames) + " frames");
    for (unsigned i = 0; i < f.frames; ++i) {
        const gdcm::ByteValue* bv = fragments->GetFragment(i).GetByteValue();
        const std::uint64_t length = bv && bv->GetPointer() ? std::uint64_t(bv->GetLength()) : 0;
        const auto* p = reinterpret_cast<const unsigned char*>(length ? bv->GetPointer() : nullptr);
        bool ok = length >= 64 && le32(p) == f.bits_allocated / 8;
        for (std::uint32_t k = 0, previous = 0; ok && k < le32(p); ++k) {
            const std::uint32_t at = le32(p + 4 + 4 * k);
            ok = (k == 0 ? at == 64 : at > previous) && at < length;
            previous = at;
        }
        if (!ok) fail(where, "RLE fragment " + std::to_string(i) + " with a corrupt header");
    }
}

// out = in * slope + intercept (in integers where `integral`); false if a
// stored value lies outside [lo, hi], the range the output type was chosen
// for.
template <class Out, class In>
bool rescale(const In* in, Out* out, std::size_t n, double slope, double intercept, bool integral, std::int64_t lo,
             std::int64_t hi) {
    bool inside = true;
    if (integral) {
        const auto b = std::int64_t(intercept);
        for (std::size_t i = 0; i < n; ++i) {
            inside = inside && std::int64_t(in[i]) >= lo && std::int64_t(in[i]) <= hi;
            out[i] = Out(std::int64_t(in[i]) + b);
        }
    } else {
        for (std::size_t i = 0; i < n; ++i) {
            inside = inside && std::int64_t(in[i]) >= lo && std::int64_t(in[i]) <= hi;
            out[i] = Out(double(in[i]) * slope + intercept);
        }
    }
    return inside;
}

Volume read_series(const Series& series, const std::string& where, const LoadOptions& options, std::string format) {
    const FileHeader& first = series.files.front();
    const ScalarType stored = stored_type(first);
    for (const FileHeader& f : series.files) {
        const std::string f_where = f.path.string();
        if (f.rows != first.rows || f.columns != first.columns || f.bits_allocated != first.bits_allocated ||
            f.bits_stored != first.bits_stored || f.pixel_representation != first.pixel_representation ||
            f.samples != first.samples || f.photometric != first.photometric)
            fail(f_where, "DICOM image of " + std::to_string(f.columns) + "x" + std::to_string(f.rows) + ", " +
                              std::to_string(f.bits_stored) + " of " + std::to_string(f.bits_allocated) + " bits, but " +
                              first.path.string() + " of its series is " + std::to_string(first.columns) + "x" +
                              std::to_string(first.rows) + ", " + std::to_string(first.bits_stored) + " of " +
                              std::to_string(first.bits_allocated) + " bits (every slice must be alike)");
    }
    std::vector<std::vector<const Slice*>> steps = time_steps(series, where);
    const std::size_t picked_time = options.time && *options.time >= 0 && std::size_t(*options.time) < steps.size()
                                        ? std::size_t(*options.time) : 0;
    Geometry g = geometry(series, steps[picked_time], where);
    std::vector<const Slice*> all;
    for (const auto& step : steps) all.insert(all.end(), step.begin(), step.end());
    const ScalarType type = output_type(all, first);
    const Dims dims{first.columns, first.rows, std::int64_t(g.order.size())};
    VolumeFileInfo info = space_info(std::move(format), dims, type, g.spacing);
    if (steps.size() > 1) info.axes.insert(info.axes.begin(), FileAxis{AxisKind::Time, std::int64_t(steps.size())});
    info.details.push_back("series " + (series.uid.empty() ? std::string("(no Series Instance UID)") : series.uid) +
                           (first.description.empty() ? "" : ", " + first.description) + ", modality " +
                           (first.modality.empty() ? "(none)" : first.modality) + ", " +
                           std::to_string(series.files.size()) + (series.files.size() == 1 ? " file" : " files") +
                           ", " + first.syntax);
    if (const auto why = spacing_problem(g.spacing)) fail(where, "DICOM " + *why);
    const Plane plane = pick_plane(where, info, options);
    if (std::size_t(plane.time) != picked_time) g = geometry(series, steps[std::size_t(plane.time)], where);

    // Sizes, checked before anything is allocated: the volume, and at once
    // one file's decoded frames and the file itself (GDCM reads it whole).
    const std::size_t size = voxel_bytes(dims, type, where);
    std::set<std::size_t> files_used;
    for (const Slice* s : g.order) files_used.insert(s->file);
    std::uint64_t stored_bytes = 0, largest_decoded = 0, largest_file = 0;
    bool compressed = false;
    for (const std::size_t i : files_used) {
        const FileHeader& f = series.files[i];
        stored_bytes = checked_sum(stored_bytes, f.size, where, "the file sizes");
        largest_file = std::max(largest_file, f.size);
        largest_decoded = std::max<std::uint64_t>(largest_decoded, voxel_bytes({f.columns, f.rows, f.frames}, stored, where));
        compressed = compressed || f.compressed;
    }
    const std::uint64_t decoded = voxel_bytes(dims, stored, where);
    const std::string what = describe(dims, type) + " DICOM volume";
    check_memory(checked_sum(size, checked_sum(largest_decoded, largest_file, where, "a file"), where, "a file"), options,
                 where, what + " (with one file read and decoded)");
    check_stored(decoded, stored_bytes, compressed ? kUnboundedExpansion : kPlainExpansion, where, what);
    for (const std::size_t i : files_used) {
        // GDCM takes a file cut inside its uncompressed pixel data for whole
        // ("use file at own risk"): their length is checked here.
        const FileHeader& f = series.files[i];
        const std::uint64_t pixels = voxel_bytes({f.columns, f.rows, f.frames}, stored, where);
        if (!f.compressed && (f.pixel_offset > f.size || f.size - f.pixel_offset < pixels))
            fail(f.path.string(), "truncated: DICOM pixel data of " + std::to_string(pixels) + " bytes, but the file holds " +
                                      std::to_string(f.size - std::min(f.size, f.pixel_offset)) + " after its header");
    }

    std::shared_ptr<std::byte> data = allocate_voxels(size, where);
    const std::size_t plane_voxels = std::size_t(dims[0]) * std::size_t(dims[1]);
    const std::size_t out_plane = plane_voxels * scalar_size(type), in_plane = plane_voxels * scalar_size(stored);
    const std::int64_t lo = stored_range(first).first, hi = stored_range(first).second;
    std::vector<char> buffer;
    for (const std::size_t i : files_used) {
        const FileHeader& f = series.files[i];
        const std::string f_where = f.path.string();
        // The file read whole by gdcm::Reader and its pixels described to a
        // gdcm::Bitmap from the header read above: GDCM's ImageReader would
        // also compute the geometry again, along assertions that abort on
        // a malformed one.
        gdcm::Reader reader;
        reader.SetFileName(f.path.c_str());
        bool ok = false;
        try {
            ok = reader.Read();
        } catch (const std::exception&) {
            ok = false;
        }
        if (!ok) fail(f_where, "GDCM cannot read this DICOM file whole (truncated or corrupt?)");
        const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
        if (!ds.FindDataElement(kPixelData)) fail(f_where, "DICOM file without Pixel Data");
        const gdcm::DataElement& pixel_data = ds.GetDataElement(kPixelData);
        if (!pixel_data.GetByteValue() && !pixel_data.GetSequenceOfFragments())
            fail(f_where, "DICOM file without Pixel Data");
        if (reader.GetFile().GetHeader().GetDataSetTransferSyntax() == gdcm::TransferSyntax::RLELossless)
            check_rle(pixel_data, f);
        gdcm::Bitmap image;
        image.SetNumberOfDimensions(f.frames > 1 ? 3 : 2);
        image.SetDimension(0, f.columns);
        image.SetDimension(1, f.rows);
        if (f.frames > 1) image.SetDimension(2, f.frames);
        image.SetPixelFormat(gdcm::PixelFormat(1, std::uint16_t(f.bits_allocated), std::uint16_t(f.bits_stored),
                                               std::uint16_t(f.bits_stored - 1), std::uint16_t(f.pixel_representation)));
        image.SetPhotometricInterpretation(gdcm::PhotometricInterpretation::MONOCHROME2);
        image.SetTransferSyntax(reader.GetFile().GetHeader().GetDataSetTransferSyntax());
        image.SetDataElement(pixel_data);
        const std::size_t length = std::size_t(f.frames) * in_plane;
        if (image.GetBufferLength() != length) fail(f_where, "DICOM pixel data of an unexpected length");
        buffer.resize(length);
        if (!image.GetBuffer(buffer.data()))
            fail(f_where, "GDCM cannot decode the pixel data (" + f.syntax + "): truncated or corrupt");
        for (std::size_t z = 0; z < g.order.size(); ++z) {
            const Slice* s = g.order[z];
            if (s->file != i) continue;
            const void* in = buffer.data() + std::size_t(s->frame) * in_plane;
            std::byte* out = data.get() + z * out_plane;
            const bool integral = s->slope == 1.0 && s->intercept == std::floor(s->intercept);
            if (type == stored && integral && s->intercept == 0) {
                std::memcpy(out, in, in_plane);
                continue;
            }
            const bool inside = dispatch_scalar(type, [&](auto o) {
                using Out = decltype(o);
                return dispatch_scalar(stored, [&](auto t) {
                    using In = decltype(t);
                    return rescale(static_cast<const In*>(in), reinterpret_cast<Out*>(out), plane_voxels, s->slope,
                                   s->intercept, integral && !std::is_floating_point_v<Out>, lo, hi);
                });
            });
            if (!inside)
                fail(f_where, "DICOM pixel values outside the " + std::to_string(f.bits_stored) + " bits stored");
        }
    }
    return Volume::adopt(dims, type, std::move(data), g.spacing);
}

}  // namespace

Volume load_dicom(const fs::path& path, const std::string& where, const LoadOptions& options) {
    silence_gdcm();
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
        const std::vector<Series> all = scan_folder(path, where, options);
        if (all.empty())
            fail(where, "is a directory without TIFF slices, DICOM files or a Zarr store, not a volume", ErrorCode::Io);
        return read_series(pick_series(all, where, options), where, options, "DICOM series");
    }
    checked_file_size(path, where);
    auto header = read_header(path, options);
    if (!header)
        fail(where, "not a DICOM image file kdskip can read (a DICOM Part 10 file, DICM at byte 128, with Rows, Columns "
                    "and Pixel Data)");
    if (header->frames == 1 && !header->series_uid.empty()) {
        // One slice of a series whose other slices lie beside it: the
        // series is the folder.
        std::size_t others = 0;
        const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
        for (const auto& entry : fs::directory_iterator(folder, ec)) {
            std::error_code entry_ec;
            if (entry.path().filename().string().starts_with(".") || !entry.is_regular_file(entry_ec) ||
                fs::equivalent(entry.path(), path, entry_ec))
                continue;
            try {
                if (const auto h = read_header(entry.path(), options); h && h->series_uid == header->series_uid) ++others;
            } catch (const Error&) {  // (a broken neighbour is not this file's problem)
            }
        }
        if (others > 0)
            fail(where, "one slice of a DICOM series whose " + std::to_string(others) + " other slices lie beside it: give the folder (" +
                            folder.string() + ")", ErrorCode::Argument);
    }
    Series series{.uid = header->series_uid, .files = {}};
    series.files.push_back(std::move(*header));
    std::vector<Series> all;
    all.push_back(std::move(series));
    return read_series(pick_series(all, where, options), where, options,
                       all.front().files.front().frames > 1 ? "DICOM multi-frame file" : "DICOM file");
}

}  // namespace kdskip::io_detail
