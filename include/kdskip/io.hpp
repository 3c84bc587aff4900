// SPDX-License-Identifier: Apache-2.0
#pragma once
// Reading volumes from disk. Supported:
//  - raw files named name_XxYxZ_type.raw (Open SciVis naming), optionally
//    gzipped (.raw.gz); any other name with explicit dims and type;
//  - NRRD: attached (.nrrd) and detached (.nhdr) headers, raw and gzip
//    encodings, either endianness, spacings; channel and time axes by kinds;
//  - NIfTI-1: .nii and .nii.gz, either byte order, the stored type, one
//    volume (time step, component) of a 4-D or 5-D file, pixdim spacings;
//  - TIFF stacks (libtiff): one multi-page .tif / .tiff, or a folder or glob
//    pattern of single-slice files (natural order), one greyscale sample per
//    pixel, 8/16-bit integers, 32-bit signed integers, 32/64-bit floats;
//    ImageJ hyperstacks and OME-TIFF with their channels, time steps and
//    physical sizes;
//  - VTK XML image data (.vti): one piece, a point-data array (components
//    are channels) in
//    ascii, binary or appended (raw or base64) form, zlib or uncompressed,
//    either byte order;
//  - DICOM series (a folder or one multi-frame file), MetaImage (.mha,
//    .mhd), HDF5 datasets (FILE.h5:/path), Zarr arrays and OME-Zarr images.
// A file with several channels or time steps is refused unless one of each
// is picked (LoadOptions::channel, ::time): nothing is folded into z.
// inspect_volume tells the axes, type and spacing of a file without reading
// its voxels.
// docs/formats.md says what each one reads and how spacing is found.
// Every failure is a kdskip::Error naming the file and the problem.
// Uncompressed data is memory-mapped (copy-on-write) rather than copied, and
// gzip data is inflated straight into place: a volume costs its size once.
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kdskip/volume.hpp"

namespace kdskip {

// For raw files only: they override what the name says (either one alone
// fills in the other from the name). NRRD and NIfTI headers say for themselves
// and ignore them.
struct LoadOptions {
    std::optional<Dims> dims = std::nullopt;        // for raw files whose name does not say
    std::optional<ScalarType> type = std::nullopt;  // (both or neither)
    // For .vti files only: the point-data array to read (default: the first).
    std::optional<std::string> array = {};  // (every member initialised: designated initialisers warn of nothing)
    // Largest volume, in bytes, a file may ask for; a larger one is an
    // OutOfMemory error before anything is allocated. Unset: the memory
    // available now (available_memory()). Never more than the machine has.
    std::optional<std::uint64_t> max_memory = std::nullopt;
    // The channel and the time step to read of a file that has several
    // (kdskip --channel C, --time T); a file with several and none picked
    // is refused with its axes named. 0 is also accepted for a file that has
    // no such axis (it has one channel, one time step).
    std::optional<std::int64_t> channel = std::nullopt;
    std::optional<std::int64_t> time = std::nullopt;
    // Replaces the file's voxel spacing (x, y, z), for raw files and files
    // whose spacing is wrong (--spacing X,Y,Z).
    std::optional<std::array<double, 3>> spacing = std::nullopt;
    // DICOM: the series of a folder that holds several, by its Series
    // Instance UID or its number in `kdskip info DIR`'s list (--series).
    std::optional<std::string> series = std::nullopt;
    // OME-Zarr: the level of the multiscale pyramid, 0 the finest (--level);
    // unset: the finest level that fits max_memory.
    std::optional<int> level = std::nullopt;
};

// An axis of a volume file as the file stores it.
enum class AxisKind : std::uint8_t { X, Y, Z, Channel, Time };
struct FileAxis {
    AxisKind kind;
    std::int64_t size;
};
// "x", "y", "z", "c", "t".
std::string_view axis_name(AxisKind kind);

// What a volume file holds, read from its header alone.
struct VolumeFileInfo {
    std::string format;           // "NIfTI-1", "TIFF (ImageJ hyperstack)", "DICOM series", ...
    // Slowest first (numpy's order): z, c, y, x for an ImageJ ZCYX stack.
    // Empty when the file holds several volumes and none is picked (the
    // series of a DICOM folder, the datasets of an HDF5 file): `details`
    // lists them.
    std::vector<FileAxis> axes;
    ScalarType type = ScalarType::UInt8;
    std::array<double, 3> spacing{1.0, 1.0, 1.0};  // x, y, z, as the file says (before LoadOptions::spacing)
    // More to tell, one line each: the series of a DICOM folder, the
    // datasets of an HDF5 file, the levels of an OME-Zarr pyramid.
    std::vector<std::string> details = {};

    std::int64_t size(AxisKind kind) const;  // 1 if the file has no such axis
    Dims dims() const { return {size(AxisKind::X), size(AxisKind::Y), size(AxisKind::Z)}; }
    // "z 103, c 2, y 94, x 322"
    std::string axes_text() const;
};

// The file's format, axes, type and spacing as load_volume would find them
// (the same errors for a bad header), without reading the voxels: also for
// files that hold several channels, time steps, series or datasets, which
// load_volume refuses until one is picked.
VolumeFileInfo inspect_volume(const std::filesystem::path& path, const LoadOptions& options = {});

// Bytes of memory available to a new allocation now (MemAvailable of
// /proc/meminfo, else the free physical pages), and the machine's total
// (physical memory plus swap).
std::uint64_t available_memory();
std::uint64_t machine_memory();

// Throws an OutOfMemory kdskip::Error ("where: what needs 4.0 GiB, more
// than ...") if `bytes` are more than `max_memory` (unset: the memory
// available now) or than the machine has: the check every reader makes
// before it allocates a volume, for programs that make volumes of their own.
void check_memory(std::uint64_t bytes, const std::optional<std::uint64_t>& max_memory, const std::string& where,
                  const std::string& what);

// "4G", "512M", "64k", "1.5G", "1000000" (bytes): binary units K, M, G, T,
// an optional trailing "B" or "iB", any case. Nullopt for anything else.
std::optional<std::uint64_t> parse_memory_size(std::string_view text);

Volume load_volume(const std::filesystem::path& path, const LoadOptions& options = {});

// The channels of a multi-channel file, each read as load_volume reads it
// with LoadOptions::channel set (so with the same errors; options.channel
// itself is not used): `channels` the indices along the file's channel axis
// in the order wanted, empty for all of them (a file without a channel axis
// then gives its one volume). At most kMaxChannels; an explicit list for a
// file without a channel axis, an index out of range or repeated, and more
// than kMaxChannels are each a one-line kdskip::Error (code Argument). The
// memory check (options.max_memory) is made for all of them together.
std::vector<Volume> load_channels(const std::filesystem::path& path, const LoadOptions& options = {},
                                  const std::vector<int>& channels = {});

// Throws kdskip::Error (code Argument) naming the first channel that differs
// from channel 0 and how (its dims, type or spacing), or for no channels or
// more than kMaxChannels: for channels loaded from separate files.
void check_channels(const std::vector<Volume>& channels);
void check_channels(const std::vector<const Volume*>& channels);  // (none null)

// Where the voxels of a volume file lie, for programs that read parts of it
// (kdskip-mpi reads one brick per process): raw files and NRRD / NIfTI-1 /
// MetaImage files with uncompressed data in one file (one channel), x
// fastest from `offset` of `data_file`.
struct VoxelFile {
    std::filesystem::path data_file;
    std::uint64_t offset = 0;
    Dims dims{0, 0, 0};
    ScalarType type = ScalarType::UInt8;
    bool little_endian = true;
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
};
// The header read and checked as load_volume does (the same errors, the file
// long enough for its voxels), nothing else; nullopt for volumes that can
// only be loaded whole (gzip data, NIfTI values scaled by scl_slope, TIFF,
// VTI).
std::optional<VoxelFile> locate_voxels(const std::filesystem::path& path, const LoadOptions& options = {});
// The voxels lo <= (x, y, z) < hi of such a file, in host byte order, as a
// volume of dims hi - lo with the file's spacing (positioned reads, one per
// row of voxels, or per slab where whole rows are read).
Volume read_voxel_box(const VoxelFile& file, const Dims& lo, const Dims& hi);

// Parses "name_XxYxZ_type" out of a raw file name (".raw" / ".raw.gz").
struct RawName {
    Dims dims;
    ScalarType type;
};
std::optional<RawName> parse_raw_name(const std::string& filename);

// Writes a little-endian raw file (gzipped if the name ends in .gz), whole or
// not at all (through a temporary file beside it). Refuses to overwrite an
// existing file unless `overwrite`, and never replaces anything but a
// regular file (a device, directory, FIFO or symbolic link: Error Io).
void save_raw(const Volume& volume, const std::filesystem::path& path, bool overwrite = false);

// Writes the format the name says: .nrrd (attached header, raw encoding,
// the volume's spacing) or a raw file named name_XxYxZ_type.raw (.raw.gz);
// any other name is refused (kdskip::Error, code Argument), since the file
// could not be read back without its dims and type. Never over an existing
// file unless `overwrite`.
void save_volume(const Volume& volume, const std::filesystem::path& path, bool overwrite = false);

}  // namespace kdskip
