// SPDX-License-Identifier: Apache-2.0
// load_volume and save_volume (format dispatch, raw files), parse_raw_name,
// save_raw.
#include <fcntl.h>
#include <unistd.h>
#include <cerrno>
#include <cstring>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>

#include "io/detail.hpp"
#include "io/formats.hpp"
#include "kdskip/io.hpp"
#include "util/text.hpp"

namespace kdskip {

using namespace io_detail;
namespace fs = std::filesystem;

namespace {

// A whole, non-negative decimal number, nothing else.
std::optional<std::int64_t> parse_extent(std::string_view s) {
    std::int64_t v = 0;
    if (s.empty() || !std::isdigit(static_cast<unsigned char>(s[0]))) return std::nullopt;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
    return v;
}

// parse_raw_name, saying in `why` what is wrong when it fails, so that
// load_volume can tell the user more than "bad name".
std::optional<RawName> parse_raw_name_why(const std::string& filename, std::string& why) {
    std::string stem = ascii_lower(std::filesystem::path(filename).filename().string());
    if (stem.ends_with(".gz")) stem.resize(stem.size() - 3);
    if (!stem.ends_with(".raw")) {
        why = "the name does not end in .raw or .raw.gz";
        return std::nullopt;
    }
    stem.resize(stem.size() - 4);
    // The dims and the type are the last two '_' fields; the name itself may
    // hold more underscores (bonsai_hazeremoved_256x256x256_uint8.raw).
    const std::size_t type_sep = stem.rfind('_');
    if (type_sep == std::string::npos || type_sep == 0) {
        why = "the name has no _XxYxZ_type part";
        return std::nullopt;
    }
    const std::size_t dims_sep = stem.rfind('_', type_sep - 1);
    const std::size_t dims_begin = dims_sep == std::string::npos ? 0 : dims_sep + 1;
    const std::string_view dims_field = std::string_view(stem).substr(dims_begin, type_sep - dims_begin);
    const std::string type_field = stem.substr(type_sep + 1);

    RawName out{};
    std::size_t pos = 0;
    for (int a = 0; a < 3; ++a) {
        const std::size_t x = a < 2 ? dims_field.find('x', pos) : dims_field.size();
        const auto extent = x == std::string_view::npos ? std::nullopt : parse_extent(dims_field.substr(pos, x - pos));
        if (!extent) {
            why = "dims " + quote(dims_field) + " in the name are not XxYxZ whole numbers";
            return std::nullopt;
        }
        out.dims[a] = *extent;
        pos = x + 1;
    }
    const auto type = parse_scalar_type(type_field);
    if (!type) {
        why = "unknown scalar type " + quote(type_field) +
              " in the name (known: uint8, int8, uint16, int16, int32, float32, float64)";
        return std::nullopt;
    }
    out.type = *type;
    return out;
}

Volume load_raw(const std::filesystem::path& path, const std::string& where, const LoadOptions& options,
                std::uintmax_t file_size) {
    std::optional<Dims> dims = options.dims;
    std::optional<ScalarType> type = options.type;
    if (!dims || !type) {  // options override the name; the name fills in the rest
        std::string why;
        const auto named = parse_raw_name_why(path.filename().string(), why);
        if (!named)
            fail(where, "cannot tell the dims and type: " + why +
                            "; name it name_XxYxZ_type.raw or give its dims and type"
                            " (kdskip: --dims X,Y,Z --type T; Python: dims=, dtype=)", ErrorCode::Argument);
        if (!dims) dims = named->dims;
        if (!type) type = named->type;
    }
    const std::size_t size = voxel_bytes(*dims, *type, where);
    // A plain file of exactly the right size is taken as raw even if its
    // first two voxels happen to be 1f 8b.
    const bool gzip = ends_with_nocase(path.filename().string(), ".gz") ||
                      (file_size != size && has_gzip_magic(path));
    pick_plane(where, space_info("raw volume", *dims, *type, {1.0, 1.0, 1.0}), options);
    return read_volume(path, where, Payload{.gzip = gzip}, VoxelLayout{*dims, *type}, options);
}


}  // namespace

std::optional<RawName> parse_raw_name(const std::string& filename) {
    std::string why;
    return parse_raw_name_why(filename, why);
}

namespace {

// What kdskip reads, for the message that refuses anything else.
constexpr const char* kFormatsRead =
    "raw (name_XxYxZ_type.raw, .raw.gz; any other name with --dims X,Y,Z --type T), NRRD (.nrrd, .nhdr), NIfTI-1 (.nii, "
    ".nii.gz), MetaImage (.mha, .mhd), TIFF and OME-TIFF (.tif, .tiff, a folder or pattern of slices), VTK image "
    "data (.vti), HDF5 (FILE.h5:/dataset), Zarr and OME-Zarr (a store folder), DICOM (a folder of a series, .dcm)";

// "FILE.h5:/group/data": the file and the dataset path, when FILE exists and
// the whole name does not.
std::optional<std::pair<fs::path, std::string>> split_dataset(const fs::path& path) {
    std::error_code ec;
    const std::string s = path.string();
    if (fs::exists(path, ec)) return std::nullopt;
    for (std::size_t colon = s.find(':'); colon != std::string::npos; colon = s.find(':', colon + 1))
        if (colon > 0 && fs::is_regular_file(s.substr(0, colon), ec)) return std::pair{fs::path(s.substr(0, colon)), s.substr(colon + 1)};
    return std::nullopt;
}

// The lower-case extension of a name, ".nii.gz" and ".raw.gz" whole.
std::string extension_of(const std::string& lower_name) {
    for (const char* two : {".nii.gz", ".raw.gz"})
        if (lower_name.ends_with(two)) return two;
    const std::size_t dot = lower_name.rfind('.');
    return dot == std::string::npos || dot == 0 ? std::string() : lower_name.substr(dot);
}

Volume load_folder(const fs::path& path, const std::string& where, const LoadOptions& options) {
    if (is_zarr_store(path)) return load_zarr(path, options);
    if (const auto slices = tiff_slice_files(path)) return load_tiff(*slices, where, options);
    return load_dicom(path, where, options);
}

Volume load_by_format(const fs::path& path, const LoadOptions& options) {
    const std::string where = path.empty() ? std::string("(empty path)") : path.string();
    const std::string name = ascii_lower(path.filename().string());
    const std::string ext = extension_of(name);
    if (options.array && ext != ".vti") fail(where, "an array name (--array) is only for .vti files", ErrorCode::Argument);
    if (const auto split = split_dataset(path)) return load_hdf5(split->first, split->second, options);
    std::error_code ec;
    if (!path.empty() && fs::is_directory(path, ec)) return load_folder(path, where, options);
    // A glob pattern is a stack of TIFF slices.
    if (!path.empty())
        if (const auto slices = tiff_slice_files(path)) return load_tiff(*slices, where, options);
    const std::uintmax_t file_size = checked_file_size(path, where);
    if (ext == ".vti") return load_vti(path, options);
    if (ext == ".tif" || ext == ".tiff") return load_tiff({path}, where, options);
    if (ext == ".nrrd" || ext == ".nhdr") return load_nrrd(path, options);
    if (ext == ".nii" || ext == ".nii.gz") return load_nifti(path, options);
    if (ext == ".mha" || ext == ".mhd") return load_metaimage(path, options);
    if (ext == ".h5" || ext == ".hdf5" || ext == ".he5" || ext == ".hdf") return load_hdf5(path, {}, options);
    if (ext == ".dcm" || ext == ".dicom") return load_dicom(path, where, options);
    if (ext == ".raw" || ext == ".raw.gz" || (options.dims && options.type)) return load_raw(path, where, options, file_size);
    // Names that say nothing: the first bytes.
    if (has_magic(path, 0, "NRRD")) return load_nrrd(path, options);
    if (has_tiff_magic(path)) return load_tiff({path}, where, options);
    if (has_magic(path, 0, "\x89HDF\r\n\x1a\n")) return load_hdf5(path, {}, options);
    if (has_magic(path, 128, "DICM")) return load_dicom(path, where, options);
    if (ext.empty() || ext == ".gz") return load_raw(path, where, options, file_size);
    fail(where, "unsupported volume format " + quote(ext) + "; kdskip reads " + kFormatsRead, ErrorCode::Unsupported);
}

}  // namespace

Volume load_volume(const std::filesystem::path& path, const LoadOptions& options) {
    if (options.spacing) check_spacing(*options.spacing, "--spacing");
    Volume volume = load_by_format(path, options);
    if (options.spacing) volume.set_spacing(*options.spacing);
    return volume;
}

std::optional<VoxelFile> locate_voxels(const std::filesystem::path& path, const LoadOptions& options) {
    const std::string ext = extension_of(ascii_lower(path.filename().string()));
    std::error_code ec;
    for (const char* whole : {".vti", ".tif", ".tiff", ".h5", ".hdf5", ".he5", ".hdf", ".dcm", ".dicom"})
        if (ext == whole) return std::nullopt;  // (their readers do not go through read_volume)
    if (fs::is_directory(path, ec) || path.string().find_first_of("*?[") != std::string::npos || split_dataset(path))
        return std::nullopt;
    VoxelProbe probe;
    struct Scope {  // the probe is this thread's until locate_voxels returns or throws
        explicit Scope(VoxelProbe* p) { voxel_probe() = p; }
        ~Scope() { voxel_probe() = nullptr; }
    } scope(&probe);
    load_volume(path, options);
    if (!probe.found || probe.compressed || probe.scaled) return std::nullopt;
    if (options.spacing) probe.file.spacing = *options.spacing;
    return probe.file;
}

Volume read_voxel_box(const VoxelFile& file, const Dims& lo, const Dims& hi) {
    const std::string where = file.data_file.string();
    Dims n{};
    for (std::size_t a = 0; a < 3; ++a) {
        if (!(lo[a] >= 0 && lo[a] < hi[a] && hi[a] <= file.dims[a]))
            fail(where, "voxel box outside the volume", ErrorCode::Argument);
        n[a] = hi[a] - lo[a];
    }
    const std::size_t width = scalar_size(file.type);
    const std::size_t bytes = voxel_bytes(n, file.type, where);
    std::shared_ptr<std::byte> voxels = allocate_voxels(bytes, where);
    const int fd = ::open(file.data_file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(where, std::string("cannot open: ") + std::strerror(errno), ErrorCode::Io);
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    // Whole rows of whole slices are one read per slab of z; else one per row.
    const bool whole_rows = n[0] == file.dims[0];
    const std::size_t row = std::size_t(n[0]) * width;
    const std::size_t chunk = whole_rows && n[1] == file.dims[1] ? row * std::size_t(n[1]) * std::size_t(n[2]) : row;
    std::byte* out = voxels.get();
    for (std::int64_t z = lo[2]; z < hi[2]; ++z)
        for (std::int64_t y = lo[1]; y < hi[1]; ++y) {
            const std::uint64_t at =
                file.offset + (std::uint64_t(z) * std::uint64_t(file.dims[1]) * std::uint64_t(file.dims[0]) +
                               std::uint64_t(y) * std::uint64_t(file.dims[0]) + std::uint64_t(lo[0])) * width;
            for (std::size_t done = 0; done < chunk;) {
                const ssize_t got = ::pread(fd, out + done, chunk - done, off_t(at + done));
                if (got < 0 && errno == EINTR) continue;
                if (got <= 0)
                    fail(where, got < 0 ? std::string("read failed: ") + std::strerror(errno)
                                        : std::string("truncated: the file ends inside the voxels"),
                         got < 0 ? ErrorCode::Io : ErrorCode::Format);
                done += std::size_t(got);
            }
            out += chunk;
            if (chunk != row) {  // the whole box at once
                z = hi[2];
                break;
            }
        }
    to_host_order(voxels.get(), bytes, width, file.little_endian);
    return Volume::adopt(n, file.type, std::move(voxels), file.spacing);
}

namespace io_detail {

void save_little_endian(const Volume& volume, const std::filesystem::path& path, bool overwrite, std::string_view header) {
    const std::string where = path.string();
    if (volume.empty()) fail(where, "cannot save an empty volume", ErrorCode::Argument);
    write_little_endian(path, volume.data(), volume.byte_size(), scalar_size(volume.type()),
                        ends_with_nocase(path.filename().string(), ".gz"), overwrite, header);
}

}  // namespace io_detail

void save_raw(const Volume& volume, const std::filesystem::path& path, bool overwrite) {
    save_little_endian(volume, path, overwrite, {});
}

void save_volume(const Volume& volume, const std::filesystem::path& path, bool overwrite) {
    const std::string name = ascii_lower(path.filename().string());
    if (name.ends_with(".nrrd")) return save_nrrd(volume, path, overwrite);
    const auto named = parse_raw_name(name);
    if (!named)
        fail(path.string(), "cannot tell the format to write: name it .nrrd, or name_XxYxZ_type.raw (.raw.gz)",
             ErrorCode::Argument);
    if (named->dims != volume.dims() || named->type != volume.type())
        fail(path.string(), "the name says " + describe(named->dims, named->type) + ", the volume is " +
                                describe(volume.dims(), volume.type()), ErrorCode::Argument);
    save_raw(volume, path, overwrite);
}

}  // namespace kdskip
