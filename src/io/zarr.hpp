// SPDX-License-Identifier: Apache-2.0
#pragma once
// The parts of the Zarr reader: arrays and their chunks (zarr.cpp), the
// byte codecs (zarr_codecs.cpp: each through its maintained library, zlib,
// libzstd, libblosc, every decoded chunk exactly the size its array says)
// and OME-Zarr images (zarr_ome.cpp).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/detail.hpp"

namespace kdskip::io_detail::zarr {

// A bytes-to-bytes codec of a chunk (v2: the compressor; v3: what follows
// the "bytes" codec).
enum class Codec : std::uint8_t { Zlib, Gzip, Zstd, Blosc, Crc32c };

// The codec a v2 compressor object ({"id": "zstd", ...}) or a v3 codec
// ({"name": "zstd", "configuration": ...}) names; a codec kdskip does not
// decode is refused by name (Unsupported).
Codec parse_codec(const nlohmann::json& spec, bool v3, const std::string& where);

// Decodes `stored` through `codecs` (in the order written: decoded last to
// first) into exactly `size` bytes at `out`; a chunk that decodes to more
// or fewer bytes, or does not decode, is an error naming `where` (the chunk
// file).
void decode(std::span<const Codec> codecs, std::vector<std::byte>& stored, std::byte* out, std::size_t size,
            const std::string& where);

// CRC-32C (Castagnoli) of `data`, as the crc32c codec and shard indexes store it.
std::uint32_t crc32c(const std::byte* data, std::size_t size);

// What one Zarr array is: enough to find, decode and place its chunks.
struct Array {
    fs::path folder;
    int format = 2;
    std::vector<std::int64_t> shape, chunks;  // chunks: the grid read (inner chunks when sharded)
    ScalarType type = ScalarType::UInt8;
    std::string dtype;  // as the file names it
    bool little_endian = true;
    std::vector<Codec> codecs;
    std::array<std::byte, 8> fill{};  // one element in host order
    bool v3_prefix = false;           // keys "c/0/0" rather than "0.0"
    char separator = '.';
    std::vector<std::string> names;  // dimension names; empty: none
    std::vector<std::int64_t> shard;  // the shard shape (the chunk grid) of a sharded array
    bool index_at_end = true, index_crc = false;
};

// A metadata file's JSON (malformed JSON: one line naming the file).
nlohmann::json read_json(const fs::path& path);
// The array of `folder`: v3 from its zarr.json `v3_meta`, else v2 (.zarray).
Array parse_array(const fs::path& folder, const nlohmann::json* v3_meta);
// The kind of each of the `rank` axes from their names (none: 3-D z, y, x
// and 2-D y, x; others refused, never guessed).
std::vector<AxisKind> axis_kinds(const std::vector<std::string>& names, std::size_t rank, const std::string& where);
VolumeFileInfo array_info(std::string format, const Array& a, const std::vector<AxisKind>& kinds,
                          const std::array<double, 3>& spacing);
// The volume of `a` that `plane` picks (only the chunks it touches read).
Volume read_plane(const Array& a, const std::vector<AxisKind>& kinds, const Plane& plane,
                  const std::array<double, 3>& spacing, const LoadOptions& options, const std::string& where);
// The OME-Zarr image of `folder` whose "multiscales" are `multiscales`.
Volume load_ome(const fs::path& folder, const nlohmann::json& multiscales, const std::string& format, bool v3,
                const LoadOptions& options);

}  // namespace kdskip::io_detail::zarr
