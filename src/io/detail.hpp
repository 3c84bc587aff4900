// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private helpers shared by the raw, NRRD and NIfTI readers: one routine that
// reads a block of bytes from a file, plain or gzip, with every size checked
// before anything is allocated, and one that writes one.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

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

// Whether the file starts with the gzip magic bytes 1f 8b.
bool has_gzip_magic(const fs::path& path);

// Where a block of bytes lies in a file. The plain or gzip data starts at
// `offset`; `skip` bytes of the (decompressed) data precede the block.
struct Payload {
    std::uint64_t offset = 0;
    std::uint64_t skip = 0;
    bool gzip = false;
    bool exact = true;  // data after the block is an error ("longer than expected")
    // gzip: inflate past the block to the end of the stream, so that a cut
    // stream (no trailer, a bad CRC) is refused even when data may follow
    // the block (!exact); false only to peek at a header.
    bool check_end = true;
};

// Reads the `size` bytes of `payload` from `path`. `what` names them for
// messages ("256x256x256 uint8"). Never allocates more than `size` bytes, and
// for gzip only as much as the stream really yields.
std::vector<std::byte> read_payload(const fs::path& path, const std::string& where, const Payload& payload,
                                    std::size_t size, const std::string& what);

// Converts elements `width` bytes wide from the file's byte order to the host's.
void to_host_order(std::vector<std::byte>& data, std::size_t width, bool file_is_little_endian);

// Writes `size` bytes of `width`-byte host-order elements to `path` in
// little-endian order, gzipped if `gzip`, whole or not at all (AtomicFile:
// refuses anything but a regular file, and one of those unless `overwrite`).
// `header` (a NRRD header), if any, is written as it is before the data.
void write_little_endian(const fs::path& path, const std::byte* data, std::size_t size, std::size_t width,
                         bool gzip, bool overwrite, std::string_view header = {});

// write_little_endian of the volume after `header` (an empty volume refused).
void save_little_endian(const Volume& volume, const fs::path& path, bool overwrite, std::string_view header);

Volume load_nrrd(const fs::path& path);
Volume load_nifti(const fs::path& path);

}  // namespace kdskip::io_detail
