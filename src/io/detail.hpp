// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private helpers shared by the raw, NRRD and NIfTI readers: one routine that
// reads a block of bytes from a file, plain or gzip, with every size checked
// before anything is allocated, one that reads the voxels of a volume into
// place (memory.cpp: mapped or inflated, never copied), and one that writes.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "kdskip/io.hpp"
#include "kdskip/volume.hpp"

namespace kdskip::io_detail {

namespace fs = std::filesystem;

// Throws Error(code, "where: what"); `where` is the file path (and for a
// detached NRRD header, the data file too). Most problems a reader finds are
// the file's format (malformed, truncated), so that is the default.
[[noreturn]] void fail(const std::string& where, const std::string& what, ErrorCode code = ErrorCode::Format);

// A printable, one-line, bounded excerpt of untrusted text (a header value)
// for error messages.
std::string quote(std::string_view text);

// "256x256x256 uint8"
std::string describe(const Dims& dims, ScalarType type);

// Checks dims (check_dims) and returns the volume's size in bytes.
std::size_t voxel_bytes(const Dims& dims, ScalarType type, const std::string& where);

// Size of `path`, which must be an existing regular file (not a directory, a
// FIFO that would block, ...).
std::uintmax_t checked_file_size(const fs::path& path, const std::string& where);

// Whether the file holds `magic` at byte `at` (false if it is shorter).
bool has_magic(const fs::path& path, std::uint64_t at, std::string_view magic);
// Whether the file starts with the gzip magic bytes 1f 8b.
inline bool has_gzip_magic(const fs::path& path) { return has_magic(path, 0, "\x1f\x8b"); }

// Where a block of bytes lies in a file. The plain or gzip data starts at
// `offset`; `skip` bytes of the (decompressed) data precede the block.
struct Payload {
    std::uint64_t offset = 0;
    std::uint64_t skip = 0;
    bool gzip = false;
    // With gzip: the data are a zlib stream (RFC 1950: MetaImage's
    // CompressedData), not a gzip one.
    bool zlib = false;
    bool exact = true;  // data after the block is an error ("longer than expected")
    // gzip: inflate past the block to the end of the stream, so that a cut
    // stream (no trailer, a bad CRC) is refused even when data may follow
    // the block (!exact); false only to peek at a header.
    bool check_end = true;
    // Bytes of the (decompressed) data that must be present from `offset`
    // when more than skip + the block: a file of several volumes read for
    // one of them (a picked time step) must still hold all of them. With
    // `exact`, the data are exactly this long.
    std::uint64_t whole = 0;
};

// Reads the `size` bytes of `payload` from `path` (a header: small blocks).
// `what` names them for messages ("the NIfTI-1 header").
std::vector<std::byte> read_payload(const fs::path& path, const std::string& where, const Payload& payload,
                                    std::size_t size, const std::string& what);
// The same into `out` (`size` bytes), for a reader that places several
// blocks in one buffer (a MetaImage volume of one file per slice).
void read_payload_into(const fs::path& path, const std::string& where, const Payload& payload, std::size_t size,
                       std::byte* out, const std::string& what);

// What the voxels of `payload` are.
struct VoxelLayout {
    Dims dims;
    ScalarType type;
    bool little_endian = true;
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
};

// The volume of `payload`: its size checked against options.max_memory (and
// the machine) first; then plain data aligned for its type is mapped
// privately from the file, anything else read or inflated straight into its
// final buffer (allocate_voxels); then converted to the host's byte order.
Volume read_volume(const fs::path& path, const std::string& where, const Payload& payload, const VoxelLayout& layout,
                   const LoadOptions& options);

// locate_voxels (load.cpp): while a probe is set on this thread, read_volume
// records where the voxels are instead of reading them and returns an empty
// volume (a reader must then return at once).
struct VoxelProbe {
    bool found = false, compressed = false, scaled = false;
    VoxelFile file;
};
VoxelProbe*& voxel_probe();

// Converts elements `width` bytes wide from the file's byte order to the host's.
void to_host_order(std::byte* data, std::size_t size, std::size_t width, bool file_is_little_endian);
void to_host_order(std::vector<std::byte>& data, std::size_t width, bool file_is_little_endian);

// memory.cpp. "1.5 GiB".
std::string format_bytes(std::uint64_t bytes);
// Throws OutOfMemory if `size` bytes are more than the limit of `options`
// (default: the memory available) or than the machine has.
void check_memory(std::size_t size, const LoadOptions& options, const std::string& where, const std::string& what);

// At most how many bytes one stored byte of each kind of data becomes.
// Deflate (zlib, gzip, TIFF's Deflate): 1032 (a 258-byte match in 2 bits).
inline constexpr std::uint64_t kPlainExpansion = 1;
inline constexpr std::uint64_t kDeflateExpansion = 1032;
// No bound known (an exotic codec): only the memory limit applies.
inline constexpr std::uint64_t kUnboundedExpansion = 0;

// Every reader's one path from a size its file declares to an allocation:
// `size` bytes (computed with overflow checks: voxel_bytes, checked_size)
// must fit in the memory limit of `options` (check_memory) and in what the
// `stored` bytes actually present can hold when each becomes at most
// `expansion` bytes, before anything of that size is allocated or
// zero-filled. So a file of a few hundred bytes cannot make a reader take
// gigabytes, whatever its header claims.
void check_declared(std::uint64_t size, std::uint64_t stored, std::uint64_t expansion, const LoadOptions& options,
                    const std::string& where, const std::string& what);
// The second half of check_declared alone (for a reader that checked the
// memory already).
void check_stored(std::uint64_t size, std::uint64_t stored, std::uint64_t expansion, const std::string& where,
                  const std::string& what);

// a * b and a + b, or an error naming `what` where they pass 64 bits.
std::uint64_t checked_product(std::uint64_t a, std::uint64_t b, const std::string& where, const std::string& what);
std::uint64_t checked_sum(std::uint64_t a, std::uint64_t b, const std::string& where, const std::string& what);
// Writable memory for `size` bytes: a vector when small, else an anonymous
// mapping whose pages are committed only when written.
std::shared_ptr<std::byte> allocate_voxels(std::size_t size, const std::string& where);
// `size` bytes of `path` from `offset`, mapped private (copy-on-write); null
// when the block is small or the file cannot be mapped (then read it).
std::shared_ptr<std::byte> map_file(const fs::path& path, const std::string& where, std::uint64_t offset,
                                    std::size_t size);

// Writes `size` bytes of `width`-byte host-order elements to `path` in
// little-endian order, gzipped if `gzip`, whole or not at all (AtomicFile:
// refuses anything but a regular file, and one of those unless `overwrite`).
// `header` (a NRRD header), if any, is written as it is before the data.
void write_little_endian(const fs::path& path, const std::byte* data, std::size_t size, std::size_t width,
                         bool gzip, bool overwrite, std::string_view header = {});

// write_little_endian of the volume after `header` (an empty volume refused).
void save_little_endian(const Volume& volume, const fs::path& path, bool overwrite, std::string_view header);

// The channel and time step a reader is to read (indexes along its file's
// channel and time axes; 0 where the file has none).
struct Plane {
    std::int64_t channel = 0;
    std::int64_t time = 0;
};
// Every reader calls this once it has read its header and before it reads
// (or allocates) any voxel, with what the file holds. It checks
// options.channel and options.time against the axes and returns the plane
// to read, or throws the one-line refusal that names the axes and the
// option that picks one (a file with several channels or time steps and
// none picked; an index outside the axis). Under inspect_volume it ends the
// reader there instead (it throws what inspect_volume catches).
Plane pick_plane(const std::string& where, const VolumeFileInfo& info, const LoadOptions& options);
// The volume of `layout` out of elements in host order at `data`: voxel
// (x, y, z) is element first + x * step[0] + y * step[1] + z * step[2] (one
// channel of interleaved data, one time step stored between space axes).
Volume gather_volume(const std::byte* data, const VoxelLayout& layout, std::uint64_t first,
                     const std::array<std::uint64_t, 3>& step, const std::string& where);
// What a file of one scalar volume holds: axes z, y, x of `dims`.
VolumeFileInfo space_info(std::string format, const Dims& dims, ScalarType type, const std::array<double, 3>& spacing);

// The format readers; of `options` they use max_memory only (and load_vti
// the array name).
Volume load_nrrd(const fs::path& path, const LoadOptions& options = {});
Volume load_nifti(const fs::path& path, const LoadOptions& options = {});

}  // namespace kdskip::io_detail
