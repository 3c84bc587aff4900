// SPDX-License-Identifier: Apache-2.0
// The byte codecs of Zarr chunks: zlib and gzip (zlib), zstd (libzstd),
// blosc (libblosc, whose header says the shuffle and the inner codec) and
// the crc32c checksum. Each decodes into the chunk's place at once, and the
// size a stream declares is checked against the chunk's before anything is
// decoded.
#include <blosc.h>
#include <zlib.h>
#include <zstd.h>
#include <zstd_errors.h>

#include <array>
#include <climits>
#include <cstring>

#include "io/detail.hpp"
#include "io/zarr.hpp"

namespace kdskip::io_detail::zarr {

namespace {

std::string size_text(std::size_t n) { return std::to_string(n) + " bytes"; }

void inflate_into(std::vector<std::byte>& in, std::byte* out, std::size_t size, bool gzip, const std::string& where) {
    const char* name = gzip ? "gzip" : "zlib";
    z_stream z{};
    if (inflateInit2(&z, gzip ? 15 + 16 : 15) != Z_OK) fail(where, "cannot start zlib", ErrorCode::OutOfMemory);
    struct End {
        z_stream* z;
        ~End() { inflateEnd(z); }
    } end{&z};
    // (Chunks are at most 2^36 bytes, kMaxVoxels; zlib counts in 32 bits.)
    std::size_t in_left = in.size(), out_left = size;
    auto* next_in = reinterpret_cast<Bytef*>(in.data());
    auto* next_out = reinterpret_cast<Bytef*>(out);
    int rc = Z_OK;
    while (rc == Z_OK) {
        const uInt in_step = static_cast<uInt>(std::min<std::size_t>(in_left, UINT_MAX));
        const uInt out_step = static_cast<uInt>(std::min<std::size_t>(out_left, UINT_MAX));
        z.next_in = next_in, z.avail_in = in_step, z.next_out = next_out, z.avail_out = out_step;
        rc = inflate(&z, Z_NO_FLUSH);
        next_in += in_step - z.avail_in, in_left -= in_step - z.avail_in;
        next_out += out_step - z.avail_out, out_left -= out_step - z.avail_out;
        if (rc == Z_OK && z.avail_in == in_step && z.avail_out == out_step) rc = Z_BUF_ERROR;  // no progress
    }
    if (rc == Z_STREAM_END) {
        if (out_left != 0)
            fail(where, std::string(name) + " chunk decodes to " + size_text(size - out_left) + ", the chunk has " + size_text(size));
        if (in_left != 0) fail(where, std::string(name) + " chunk has data after its stream");
        return;
    }
    if (rc == Z_BUF_ERROR && out_left == 0)
        fail(where, std::string(name) + " chunk decodes to more than the chunk's " + size_text(size));
    if (rc == Z_BUF_ERROR) fail(where, std::string("truncated ") + name + " chunk (the stream ends early)");
    fail(where, std::string("corrupt ") + name + " chunk" + (z.msg ? std::string(": ") + z.msg : std::string()));
}

void unzstd_into(const std::vector<std::byte>& in, std::byte* out, std::size_t size, const std::string& where) {
    // (numcodecs and zarr write one frame, its content size in its header.)
    const unsigned long long declared = ZSTD_getFrameContentSize(in.data(), in.size());
    if (declared == ZSTD_CONTENTSIZE_ERROR) fail(where, "corrupt zstd chunk (not a zstd frame)");
    if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != size)
        fail(where, "zstd chunk declares " + std::to_string(declared) + " bytes, the chunk has " + size_text(size));
    const std::size_t got = ZSTD_decompress(out, size, in.data(), in.size());
    if (ZSTD_isError(got)) {
        if (ZSTD_getErrorCode(got) == ZSTD_error_dstSize_tooSmall)
            fail(where, "zstd chunk decodes to more than the chunk's " + size_text(size));
        fail(where, std::string("corrupt zstd chunk: ") + ZSTD_getErrorName(got));
    }
    if (got != size) fail(where, "zstd chunk decodes to " + size_text(got) + ", the chunk has " + size_text(size));
}

void unblosc_into(const std::vector<std::byte>& in, std::byte* out, std::size_t size, const std::string& where) {
    std::size_t declared = 0;
    // The header's sizes checked against the bytes present and the chunk
    // before libblosc reads past the header (it trusts them).
    if (in.size() < BLOSC_MIN_HEADER_LENGTH || blosc_cbuffer_validate(in.data(), in.size(), &declared) != 0)
        fail(where, "corrupt blosc chunk (its header does not fit its " + size_text(in.size()) + ")");
    std::size_t nbytes = 0, cbytes = 0, blocksize = 0;
    blosc_cbuffer_sizes(in.data(), &nbytes, &cbytes, &blocksize);
    if (declared != size || nbytes != size)
        fail(where, "blosc chunk declares " + size_text(declared) + ", the chunk has " + size_text(size));
    if (cbytes != in.size()) fail(where, "blosc chunk declares " + size_text(cbytes) + " of stream, the file holds " + size_text(in.size()));
    if (size > std::size_t(INT_MAX)) fail(where, "blosc chunk larger than 2 GiB", ErrorCode::Unsupported);
    // The context variant: thread-safe, no global state, one thread.
    const int got = blosc_decompress_ctx(in.data(), out, size, 1);
    if (got < 0) fail(where, "corrupt blosc chunk (libblosc error " + std::to_string(got) + ")");
    if (std::size_t(got) != size) fail(where, "blosc chunk decodes to " + size_text(std::size_t(got)) + ", the chunk has " + size_text(size));
}

const std::array<std::uint32_t, 256>& crc_table() {
    static const std::array<std::uint32_t, 256> table = [] {
        std::array<std::uint32_t, 256> t{};
        for (std::uint32_t i = 0; i < 256; ++i) {
            std::uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = c & 1 ? 0x82F63B78u ^ (c >> 1) : c >> 1;
            t[i] = c;
        }
        return t;
    }();
    return table;
}

}  // namespace

std::uint32_t crc32c(const std::byte* data, std::size_t size) {
    const auto& t = crc_table();
    std::uint32_t c = 0xFFFFFFFFu;
    for (std::size_t i = 0; i < size; ++i) c = t[(c ^ std::to_integer<std::uint32_t>(data[i])) & 0xFF] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

Codec parse_codec(const nlohmann::json& spec, bool v3, const std::string& where) {
    const char* key = v3 ? "name" : "id";
    if (!spec.is_object() || !spec.contains(key) || !spec[key].is_string())
        fail(where, std::string("a Zarr codec without its \"") + key + "\"");
    std::string name = spec[key].get<std::string>();
    if (v3 && name.starts_with("numcodecs.")) name = name.substr(10);  // numcodecs' own, as zarr 3 names them
    if (name == "zlib") return Codec::Zlib;
    if (name == "gzip") return Codec::Gzip;
    if (name == "zstd") return Codec::Zstd;
    if (name == "crc32c") return Codec::Crc32c;
    if (name == "blosc") {
        // The header of each chunk says its inner codec: one libblosc lacks
        // fails on the chunk; the name is checked here for the message.
        const nlohmann::json& cname = v3 ? spec.value("configuration", nlohmann::json::object()).value("cname", nlohmann::json())
                                         : spec.value("cname", nlohmann::json());
        if (cname.is_string() && blosc_compname_to_compcode(cname.get<std::string>().c_str()) < 0)
            fail(where, "blosc codec " + quote(cname.get<std::string>()) + " is not in this libblosc (" +
                            blosc_list_compressors() + ")", ErrorCode::Unsupported);
        return Codec::Blosc;
    }
    fail(where, "Zarr codec " + quote(name) + " is not one kdskip decodes (zlib, gzip, zstd, blosc" +
                    std::string(v3 ? ", crc32c" : "") + ")", ErrorCode::Unsupported);
}

void decode(std::span<const Codec> codecs, std::vector<std::byte>& stored, std::byte* out, std::size_t size,
            const std::string& where) {
    while (!codecs.empty() && codecs.back() == Codec::Crc32c) {
        if (stored.size() < 4) fail(where, "truncated chunk: no room for its crc32c checksum");
        std::uint32_t want = 0;
        for (int i = 3; i >= 0; --i) want = (want << 8) | std::to_integer<std::uint32_t>(stored[stored.size() - 4 + i]);
        stored.resize(stored.size() - 4);
        if (crc32c(stored.data(), stored.size()) != want) fail(where, "chunk fails its crc32c checksum");
        codecs = codecs.first(codecs.size() - 1);
    }
    if (codecs.size() > 1) fail(where, "several Zarr compressors in a row", ErrorCode::Unsupported);
    if (codecs.empty()) {
        if (stored.size() != size)
            fail(where, "uncompressed chunk of " + size_text(stored.size()) + ", the chunk has " + size_text(size));
        std::memcpy(out, stored.data(), size);
        return;
    }
    switch (codecs[0]) {
        case Codec::Zlib: return inflate_into(stored, out, size, false, where);
        case Codec::Gzip: return inflate_into(stored, out, size, true, where);
        case Codec::Zstd: return unzstd_into(stored, out, size, where);
        case Codec::Blosc: return unblosc_into(stored, out, size, where);
        case Codec::Crc32c: break;
    }
    fail(where, "a crc32c checksum inside a compressor", ErrorCode::Unsupported);
}

}  // namespace kdskip::io_detail::zarr
