// SPDX-License-Identifier: Apache-2.0
#pragma once
// The byte codecs of Zarr chunks (zarr_codecs.cpp), for the store reader
// (zarr.cpp): each through its maintained library (zlib, libzstd,
// libblosc), every decoded chunk exactly the size its array says.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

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

}  // namespace kdskip::io_detail::zarr
