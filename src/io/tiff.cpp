// SPDX-License-Identifier: Apache-2.0
// TIFF stacks through libtiff: one multi-page file, or a folder or glob of
// single-slice files. Every page is a plane (row 0 of a page is y = 0): of a
// plain stack a z slice; of an ImageJ hyperstack or an OME-TIFF the z slice
// of one channel and time step, as its ImageDescription says
// (tiff_description.cpp), and only the picked ones are decoded. libtiff
// decodes every compression it was built with and returns samples in the
// host's byte order.
#include <glob.h>
#include <tiffio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>

#include "io/detail.hpp"
#include "io/formats.hpp"
#include "io/tiff_description.hpp"
#include "util/text.hpp"

namespace kdskip::io_detail {

namespace {

bool is_tiff_name(const fs::path& p) {
    const std::string ext = ascii_lower(p.extension().string());
    return ext == ".tif" || ext == ".tiff";
}

// "z2.tif" < "z10.tif": runs of digits compare as numbers.
bool natural_less(const std::string& a, const std::string& b) {
    std::size_t i = 0, j = 0;
    const auto digit = [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; };
    while (i < a.size() && j < b.size()) {
        if (digit(a[i]) && digit(b[j])) {
            std::size_t ie = i, je = j;
            while (ie < a.size() && digit(a[ie])) ++ie;
            while (je < b.size() && digit(b[je])) ++je;
            std::size_t is = i, js = j;  // without leading zeros
            while (is + 1 < ie && a[is] == '0') ++is;
            while (js + 1 < je && b[js] == '0') ++js;
            if (ie - is != je - js) return ie - is < je - js;
            if (const int c = a.compare(is, ie - is, b, js, je - js); c != 0) return c < 0;
            if (ie - i != je - j) return ie - i < je - j;  // "07" after "7"
            i = ie;
            j = je;
            continue;
        }
        if (a[i] != b[j]) return a[i] < b[j];
        ++i;
        ++j;
    }
    return a.size() - i < b.size() - j;
}

void sort_naturally(std::vector<fs::path>& files) {
    std::sort(files.begin(), files.end(),
              [](const fs::path& a, const fs::path& b) { return natural_less(a.string(), b.string()); });
}

bool has_wildcards(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

// libtiff reports problems through a handler; this one keeps the first error
// (the cause; later ones follow from it) for the exception, and drops warnings
// (unknown tags and the like, which do not stop the read).
struct Messages {
    std::string first_error;
};

int on_error(TIFF*, void* user, const char* module, const char* fmt, va_list ap) {
    auto* m = static_cast<Messages*>(user);
    if (m->first_error.empty()) {
        char buf[512];
        std::vsnprintf(buf, sizeof buf, fmt, ap);
        m->first_error = buf;
        if (module && *module && m->first_error.find(module) == std::string::npos)
            m->first_error = std::string(module) + ": " + m->first_error;
    }
    return 1;  // handled: nothing on stderr
}

int on_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

struct TiffCloser {
    void operator()(TIFF* t) const { TIFFClose(t); }
};
using TiffHandle = std::unique_ptr<TIFF, TiffCloser>;

TiffHandle open_tiff(const fs::path& path, Messages& messages, const LoadOptions& options) {
    std::unique_ptr<TIFFOpenOptions, void (*)(TIFFOpenOptions*)> opts(TIFFOpenOptionsAlloc(), TIFFOpenOptionsFree);
    if (!opts) fail(path.string(), "cannot allocate libtiff options", ErrorCode::OutOfMemory);
    // libtiff's own buffers (strip offsets, raw strips) within the limit too.
    if (options.max_memory)
        TIFFOpenOptionsSetMaxSingleMemAlloc(opts.get(), static_cast<tmsize_t>(std::min<std::uint64_t>(
                                                            *options.max_memory, std::numeric_limits<tmsize_t>::max())));
    TIFFOpenOptionsSetErrorHandlerExtR(opts.get(), on_error, &messages);
    TIFFOpenOptionsSetWarningHandlerExtR(opts.get(), on_warning, &messages);
    TiffHandle tif(TIFFOpenExt(path.string().c_str(), "r", opts.get()));
    if (!tif) {
        const std::string why = messages.first_error.empty() ? "cannot open" : messages.first_error;
        fail(path.string(), "not a readable TIFF file: " + why);
    }
    return tif;
}

// What one page holds, checked: one sample per pixel of a type kdskip stores.
struct PageFormat {
    std::int64_t width = 0, height = 0;
    ScalarType type = ScalarType::UInt8;
    bool operator==(const PageFormat&) const = default;
};

std::string page_name(const fs::path& file, int page, bool several_files) {
    return several_files ? file.string() + " (page " + std::to_string(page) + ")"
                         : file.string() + ": page " + std::to_string(page);
}

PageFormat page_format(TIFF* tif, const std::string& where) {
    std::uint32_t width = 0, height = 0;
    std::uint16_t bits = 1, samples = 1, format = SAMPLEFORMAT_UINT, photometric = PHOTOMETRIC_MINISBLACK;
    if (!TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &width) || !TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &height))
        fail(where, "TIFF page without image width or length");
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bits);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &samples);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &format);
    TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photometric);
    if (samples != 1)
        fail(where, "TIFF page has " + std::to_string(samples) + " samples per pixel" +
                        (samples >= 3 ? " (RGB or other colour)" : "") +
                        "; kdskip reads single-channel (greyscale) stacks: save one channel per file",
             ErrorCode::Unsupported);
    if (photometric == PHOTOMETRIC_PALETTE)
        fail(where, "TIFF page is a palette (colour-mapped) image; kdskip reads greyscale values", ErrorCode::Unsupported);
    PageFormat f{.width = width, .height = height};
    const auto unsupported = [&]() -> ScalarType {
        const char* kind = format == SAMPLEFORMAT_INT ? "signed integer" : format == SAMPLEFORMAT_IEEEFP ? "floating-point"
                         : format == SAMPLEFORMAT_UINT ? "unsigned integer" : "complex or unknown";
        fail(where, "unsupported TIFF sample type: " + std::to_string(bits) + "-bit " + kind +
                        " (supported: 8- and 16-bit integers, 32-bit signed integers, 32- and 64-bit floats)",
             ErrorCode::Unsupported);
    };
    switch (format) {
        case SAMPLEFORMAT_UINT:
            f.type = bits == 8 ? ScalarType::UInt8 : bits == 16 ? ScalarType::UInt16 : unsupported();
            break;
        case SAMPLEFORMAT_INT:
            f.type = bits == 8 ? ScalarType::Int8 : bits == 16 ? ScalarType::Int16 : bits == 32 ? ScalarType::Int32 : unsupported();
            break;
        case SAMPLEFORMAT_IEEEFP:
            f.type = bits == 32 ? ScalarType::Float32 : bits == 64 ? ScalarType::Float64 : unsupported();
            break;
        default:
            unsupported();
    }
    return f;
}

std::string describe_page(const PageFormat& f) {
    return std::to_string(f.width) + "x" + std::to_string(f.height) + " " + std::string(scalar_name(f.type));
}

[[noreturn]] void fail_read(const std::string& where, const Messages& m) {
    fail(where, "cannot decode the TIFF data" + (m.first_error.empty() ? std::string() : ": " + m.first_error));
}

// At most how many bytes one stored byte of the page's compression decodes
// to: PackBits 128 from 2, LZW at most 4096 from a 9-bit code, Deflate 1032;
// unbounded for the others (then only the memory limit applies).
std::uint64_t expansion_of(TIFF* tif) {
    std::uint16_t compression = COMPRESSION_NONE;
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
    switch (compression) {
        case COMPRESSION_NONE: return kPlainExpansion;
        case COMPRESSION_PACKBITS: return 64;
        case COMPRESSION_LZW: return 4096;
        case COMPRESSION_DEFLATE:
        case COMPRESSION_ADOBE_DEFLATE: return kDeflateExpansion;
        default: return kUnboundedExpansion;
    }
}

// A tiled page's tiles: their dims and the bytes one decodes to (all 0 for
// a stripped page), checked against each other.
struct TileShape {
    std::uint32_t width = 0, height = 0;
    std::uint64_t bytes = 0;
};

TileShape tile_shape(TIFF* tif, const PageFormat& f, const std::string& where) {
    TileShape t;
    if (!TIFFIsTiled(tif)) return t;
    TIFFGetField(tif, TIFFTAG_TILEWIDTH, &t.width);
    TIFFGetField(tif, TIFFTAG_TILELENGTH, &t.height);
    const tmsize_t tile_bytes = TIFFTileSize(tif);
    if (t.width == 0 || t.height == 0 || tile_bytes <= 0 ||
        static_cast<std::uint64_t>(tile_bytes) != std::uint64_t{t.width} * t.height * scalar_size(f.type))
        fail(where, "bad TIFF tile size");
    t.bytes = static_cast<std::uint64_t>(tile_bytes);
    return t;
}

// What decoding the page takes, checked before anything is allocated: its
// strips or tiles decode to `decoded` bytes, which its stored bytes must be
// able to hold under its compression (check_declared), and a tiled page
// needs a tile buffer besides the volume.
std::uint64_t check_page_sizes(TIFF* tif, const PageFormat& f, const std::string& where, std::uint64_t file_size,
                               const LoadOptions& options) {
    const TileShape tile = tile_shape(tif, f, where);
    std::uint64_t decoded = std::uint64_t(f.width) * std::uint64_t(f.height) * scalar_size(f.type);
    if (tile.bytes != 0) {
        const std::uint64_t tiles = ((std::uint64_t(f.width) + tile.width - 1) / tile.width) *
                                    ((std::uint64_t(f.height) + tile.height - 1) / tile.height);
        decoded = checked_product(tiles, tile.bytes, where, "the page's tiles");
    }
    std::uint64_t stored = 0;
    const std::uint32_t striles = TIFFNumberOfStrips(tif);  // (strips or tiles)
    for (std::uint32_t i = 0; i < striles && stored < file_size; ++i)
        stored = checked_sum(stored, TIFFGetStrileByteCount(tif, i), where, "the byte counts");
    stored = std::min(stored, file_size);  // byte counts may claim more than the file has
    check_declared(decoded, stored, expansion_of(tif), options, where,
                   "a " + std::to_string(f.width) + "x" + std::to_string(f.height) + " " + std::string(scalar_name(f.type)) +
                       " TIFF page in " + (tile.bytes ? "tiles" : "strips"));
    return tile.bytes;
}

// Decodes the current page into `dst` (width * height samples, row 0 first),
// through `tile` (of `tile_capacity` bytes) if it is tiled (tile_shape).
void read_page(TIFF* tif, const PageFormat& f, std::byte* dst, std::byte* tile, std::uint64_t tile_capacity,
               const std::string& where, const Messages& m) {
    const std::size_t sample = scalar_size(f.type);
    const std::size_t row_bytes = static_cast<std::size_t>(f.width) * sample;
    if (const TileShape t = tile_shape(tif, f, where); t.bytes != 0) {
        const std::uint32_t tw = t.width, th = t.height;
        const auto tile_bytes = static_cast<tmsize_t>(t.bytes);
        if (t.bytes > tile_capacity) fail(where, "the file changed while it was read", ErrorCode::Io);
        for (std::uint32_t y = 0; y < f.height; y += th)
            for (std::uint32_t x = 0; x < f.width; x += tw) {
                if (TIFFReadEncodedTile(tif, TIFFComputeTile(tif, x, y, 0, 0), tile, tile_bytes) != tile_bytes)
                    fail_read(where, m);
                const std::size_t cols = std::min<std::size_t>(tw, static_cast<std::size_t>(f.width) - x);
                for (std::uint32_t r = 0; r < th && y + r < f.height; ++r)
                    std::memcpy(dst + (y + r) * row_bytes + x * sample, tile + std::size_t{r} * tw * sample,
                                cols * sample);
            }
        return;
    }
    std::uint32_t rows_per_strip = 0;
    TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &rows_per_strip);
    rows_per_strip = std::clamp<std::uint32_t>(rows_per_strip, 1, static_cast<std::uint32_t>(f.height));
    for (std::uint32_t y = 0; y < f.height; y += rows_per_strip) {
        const std::size_t rows = std::min<std::size_t>(rows_per_strip, static_cast<std::size_t>(f.height) - y);
        const auto want = static_cast<tmsize_t>(rows * row_bytes);
        if (TIFFReadEncodedStrip(tif, TIFFComputeStrip(tif, y, 0), dst + y * row_bytes, want) != want)
            fail_read(where, m);
    }
}

// Voxel spacing from the first page: x and y are 1 / XResolution and
// 1 / YResolution (pixels per unit); z the x spacing (cubic voxels) unless
// the description says (ImageJ's "spacing="). Without resolution tags
// 1, 1, 1.
std::array<double, 3> page_spacing(TIFF* tif) {
    std::array<double, 3> s{1.0, 1.0, 1.0};
    float xres = 0, yres = 0;
    const bool has_x = TIFFGetField(tif, TIFFTAG_XRESOLUTION, &xres) && std::isfinite(xres) && xres > 0;
    const bool has_y = TIFFGetField(tif, TIFFTAG_YRESOLUTION, &yres) && std::isfinite(yres) && yres > 0;
    if (has_x) s[0] = 1.0 / xres;
    if (has_y) s[1] = 1.0 / yres;
    if (has_x || has_y) s[2] = has_x ? s[0] : s[1];
    if (!has_x && has_y) s[0] = s[1];
    if (has_x && !has_y) s[1] = s[0];
    return s;
}

std::string page_description(TIFF* tif) {
    char* description = nullptr;
    if (TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &description) && description) return description;
    return {};
}

}  // namespace

bool has_tiff_magic(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    unsigned char m[4] = {};
    in.read(reinterpret_cast<char*>(m), 4);
    if (in.gcount() != 4) return false;
    const bool ii = m[0] == 'I' && m[1] == 'I' && (m[2] == 42 || m[2] == 43) && m[3] == 0;
    const bool mm = m[0] == 'M' && m[1] == 'M' && m[2] == 0 && (m[3] == 42 || m[3] == 43);
    return ii || mm;
}

std::optional<std::vector<fs::path>> tiff_slice_files(const fs::path& path) {
    const std::string where = path.string();
    std::error_code ec;
    std::vector<fs::path> files;
    if (fs::is_directory(path, ec)) {
        for (const auto& entry : fs::directory_iterator(path, ec)) {
            const std::string name = entry.path().filename().string();
            if (!name.starts_with(".") && is_tiff_name(entry.path()) && entry.is_regular_file(ec))
                files.push_back(entry.path());
        }
        if (ec) fail(where, "cannot list the folder: " + ec.message(), ErrorCode::Io);
        if (files.empty()) return std::nullopt;  // (not a TIFF stack: another format's folder, or none)
    } else if (!fs::exists(path, ec) && has_wildcards(where)) {
        glob_t g{};
        const int rc = glob(where.c_str(), 0, nullptr, &g);
        for (std::size_t i = 0; rc == 0 && i < g.gl_pathc; ++i)
            if (fs::is_regular_file(g.gl_pathv[i], ec)) files.emplace_back(g.gl_pathv[i]);
        globfree(&g);
        if (rc == GLOB_ABORTED) fail(where, "cannot read a folder of the pattern", ErrorCode::Io);
        if (files.empty()) fail(where, "no files match this pattern", ErrorCode::NotFound);
    } else {
        return std::nullopt;
    }
    sort_naturally(files);
    return files;
}

Volume load_tiff(const std::vector<fs::path>& files, const std::string& where, const LoadOptions& options) {
    const bool several = files.size() > 1;
    // First pass: every page's format and sizes, checked before anything is
    // allocated.
    std::optional<PageFormat> format;
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    std::string description;  // the first page's
    std::int64_t pages = 0, first_file_pages = 0;
    std::uint64_t tile_bytes = 0;  // the largest tile buffer a page needs
    for (const fs::path& file : files) {
        const std::uint64_t file_size = checked_file_size(file, file.string());
        Messages m;
        TiffHandle tif = open_tiff(file, m, options);
        int page = 0;
        do {
            const std::string page_where = page_name(file, page, several);
            const PageFormat f = page_format(tif.get(), page_where);
            tile_bytes = std::max(tile_bytes, check_page_sizes(tif.get(), f, page_where, file_size, options));
            if (!format) {
                format = f;
                spacing = page_spacing(tif.get());
                description = page_description(tif.get());
            } else if (!(f == *format)) {
                fail(page_where, "is " + describe_page(f) + ", but the stack's first page is " + describe_page(*format) +
                                     " (every slice must have the same size and type)");
            }
            ++page;
            if (++pages > kMaxAxisExtent) fail(where, "too many TIFF pages");
        } while (TIFFReadDirectory(tif.get()));
        if (!m.first_error.empty()) fail(file.string(), "broken TIFF directory chain: " + m.first_error);
        if (first_file_pages == 0) first_file_pages = pages;
    }

    // What the pages are: the description of the first one says.
    TiffDescription layout = parse_tiff_description(description, first_file_pages, files[0].filename().string(),
                                                    files[0].string());
    if (several) {  // slices, one or more pages per file, in order
        for (const FileAxis& a : layout.page_axes)
            if (a.kind != AxisKind::Z && a.size > 1)
                fail(files[0].string(), "is a " + layout.format + " of several channels or time steps; of a stack of "
                                        "several files kdskip reads z slices only: load the file alone", ErrorCode::Unsupported);
        if (!layout.images.empty())
            fail(files[0].string(), "is an OME-TIFF of several images; load the file alone", ErrorCode::Unsupported);
        layout.page_axes = {{AxisKind::Z, pages}};
        layout.page_of_plane.clear();
        layout.format = "TIFF stack of " + std::to_string(files.size()) + " files";
    }
    if (layout.type && *layout.type != format->type)
        fail(where, "OME-XML says Type " + std::string(scalar_name(*layout.type)) + ", the pages hold " +
                        std::string(scalar_name(format->type)));
    if (layout.width && (layout.width != format->width || layout.height != format->height))
        fail(where, "OME-XML says SizeX " + std::to_string(layout.width) + ", SizeY " + std::to_string(layout.height) +
                        ", the pages are " + describe_page(*format));
    if (layout.spacing) spacing = *layout.spacing;
    if (layout.z_spacing) spacing[2] = *layout.z_spacing;
    if (const auto why = spacing_problem(spacing))
        fail(where, std::string(layout.spacing ? "OME-XML physical sizes: " : "TIFF resolution or ImageJ ") + *why);

    VolumeFileInfo info{.format = layout.format, .axes = {}, .type = format->type, .spacing = spacing,
                        .details = layout.details};
    if (!layout.images.empty()) {  // several series: listed, none read
        info.details.insert(info.details.end(), layout.images.begin(), layout.images.end());
        pick_plane(where, info, options);
        fail(where, "OME-TIFF with " + std::to_string(layout.images.size()) +
                        " images (series); kdskip reads files of one image (`kdskip info` lists them)", ErrorCode::Unsupported);
    }
    info.axes = layout.page_axes;
    info.axes.push_back({AxisKind::Y, format->height});
    info.axes.push_back({AxisKind::X, format->width});
    const Plane plane = pick_plane(where, info, options);
    const Dims dims{format->width, format->height, info.size(AxisKind::Z)};

    // The page of each z slice of the picked channel and time step: its
    // plane numbered along the page axes (the last fastest), then mapped.
    std::vector<std::int64_t> z_of_page(static_cast<std::size_t>(pages), -1);
    for (std::int64_t z = 0; z < dims[2]; ++z) {
        std::int64_t index = 0;
        for (const FileAxis& a : layout.page_axes)
            index = index * a.size + (a.kind == AxisKind::Z ? z : a.kind == AxisKind::Channel ? plane.channel : plane.time);
        const std::int64_t page = layout.page_of_plane.empty() ? index : layout.page_of_plane[static_cast<std::size_t>(index)];
        if (page < 0 || page >= pages) fail(where, "internal error: plane " + std::to_string(index) + " has no page", ErrorCode::Internal);
        std::int64_t& slot = z_of_page[static_cast<std::size_t>(page)];
        if (slot >= 0) fail(where, "OME-XML TiffData map two planes to IFD " + std::to_string(page));
        slot = z;
    }

    const std::size_t size = voxel_bytes(dims, format->type, where);
    const std::string what = describe(dims, format->type);
    check_memory(checked_sum(size, tile_bytes, where, "the volume and its tile buffer"), options, where,
                 tile_bytes ? what + " with a " + format_bytes(tile_bytes) + " tile buffer" : what);
    // Lazily committed memory, decoded into in place: pages that never
    // decode (a file cut short) cost nothing, and nothing is zero-filled first.
    std::shared_ptr<std::byte> data = allocate_voxels(size, where);
    const std::shared_ptr<std::byte> tile = tile_bytes ? allocate_voxels(tile_bytes, where) : nullptr;
    const std::size_t slice = static_cast<std::size_t>(format->width * format->height) * scalar_size(format->type);
    std::int64_t seen = 0, read = 0;
    for (const fs::path& file : files) {
        Messages m;
        TiffHandle tif = open_tiff(file, m, options);
        int page = 0;
        do {
            if (seen == pages) fail(file.string(), "the file changed while it was read", ErrorCode::Io);
            if (const std::int64_t z = z_of_page[static_cast<std::size_t>(seen)]; z >= 0) {
                read_page(tif.get(), *format, data.get() + static_cast<std::size_t>(z) * slice, tile.get(), tile_bytes,
                          page_name(file, page, several), m);
                ++read;
            }
            ++seen;
            ++page;
        } while (read < dims[2] && TIFFReadDirectory(tif.get()));
        if (read == dims[2]) break;  // (the later pages are other channels and times)
    }
    if (read != dims[2]) fail(where, "the files changed while they were read", ErrorCode::Io);
    return Volume::adopt(dims, format->type, std::move(data), spacing);
}

}  // namespace kdskip::io_detail
