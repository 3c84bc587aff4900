// SPDX-License-Identifier: Apache-2.0
// Reading and writing blocks of bytes, plain or gzip (zlib inflate/deflate,
// streamed through fixed buffers).
#include <zlib.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <climits>
#include <cstring>
#include <fstream>

#include "io/detail.hpp"
#include "util/atomic_file.hpp"

namespace kdskip::io_detail {

void fail(const std::string& where, const std::string& what, ErrorCode code) { throw Error(code, where + ": " + what); }

std::string quote(std::string_view text) {
    constexpr std::size_t kMax = 60;
    std::string out = "'";
    for (char c : text.substr(0, kMax)) out += (c >= 32 && c < 127) ? c : '?';
    return out + (text.size() > kMax ? "...'" : "'");
}

std::string describe(const Dims& dims, ScalarType type) {
    return std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) + " " +
           std::string(scalar_name(type));
}

std::size_t voxel_bytes(const Dims& dims, ScalarType type, const std::string& where) {
    check_dims(dims, where);
    // <= 2^36 voxels * 8 bytes: fits 64 bits; refuse where size_t is smaller.
    const std::uint64_t bytes = static_cast<std::uint64_t>(dims[0] * dims[1] * dims[2]) * scalar_size(type);
    if (bytes > SIZE_MAX) fail(where, describe(dims, type) + " does not fit in memory on this machine", ErrorCode::OutOfMemory);
    return static_cast<std::size_t>(bytes);
}

std::uintmax_t checked_file_size(const fs::path& path, const std::string& where) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (st.type() == fs::file_type::not_found) fail(where, "no such file", ErrorCode::NotFound);
    if (ec) fail(where, "cannot access: " + ec.message(), ErrorCode::Io);
    if (fs::is_directory(st)) fail(where, "is a directory, not a volume file", ErrorCode::Io);
    if (!fs::is_regular_file(st)) fail(where, "not a regular file", ErrorCode::Io);
    const std::uintmax_t size = fs::file_size(path, ec);
    if (ec) fail(where, "cannot get the file size: " + ec.message(), ErrorCode::Io);
    return size;
}

namespace {

std::ifstream open_for_reading(const fs::path& path, const std::string& where) {
    errno = 0;
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(where, std::string("cannot open: ") + (errno ? std::strerror(errno) : "unknown error"), ErrorCode::Io);
    return in;
}

// Reads into `buf` what is left of the file, up to buf's size; 0 at its end.
std::size_t read_some(std::ifstream& in, char* buf, std::size_t n, const std::string& where) {
    in.read(buf, static_cast<std::streamsize>(n));
    if (in.bad()) fail(where, "read error", ErrorCode::Io);
    return static_cast<std::size_t>(in.gcount());
}

std::string expected_text(std::uint64_t before, std::size_t size, const std::string& what) {
    if (before == 0) return std::to_string(size) + " for " + what;
    return std::to_string(before + size) + " (" + std::to_string(before) + " bytes before the data + " +
           std::to_string(size) + " for " + what + ")";
}

// What a payload must hold: its block, or all the volumes of `whole`.
std::string whole_text(const Payload& p, std::size_t size, const std::string& what) {
    if (p.whole <= p.skip + size) return expected_text(p.skip, size, what);
    return std::to_string(p.whole) + " (" + what + " at byte " + std::to_string(p.skip) + " of them)";
}

// The truncated / longer-than-expected checks of a plain block: offsets come
// from headers, so compare without forming sums that could wrap.
void check_plain_extent(std::uintmax_t file_size, const std::string& where, const Payload& p, std::size_t size,
                        const std::string& what) {
    const bool short_file = p.offset > file_size || p.skip > file_size - p.offset ||
                            size > file_size - p.offset - p.skip || p.whole > file_size - p.offset;
    const std::uint64_t expected = std::max<std::uint64_t>(p.whole, p.skip + size);  // (both within the file if not short)
    if (short_file || (p.exact && file_size - p.offset != expected))
        fail(where, std::string(short_file ? "truncated" : "longer than expected") + ": file has " +
                        std::to_string(file_size - std::min<std::uintmax_t>(p.offset, file_size)) +
                        " bytes" + (p.offset ? " after offset " + std::to_string(p.offset) : "") + ", expected " +
                        whole_text(p, size, what));
}

// One read straight into `out` (size bytes), after check_plain_extent.
void read_plain(std::ifstream& in, const std::string& where, const Payload& p, std::size_t size, std::byte* out) {
    in.seekg(static_cast<std::streamoff>(p.offset + p.skip));
    if (read_some(in, reinterpret_cast<char*>(out), size, where) != size)
        fail(where, "truncated: the file shrank while it was read");
}

struct Inflater {
    z_stream zs{};
    bool ok;
    explicit Inflater(bool zlib) : ok(inflateInit2(&zs, zlib ? MAX_WBITS : 16 + MAX_WBITS) == Z_OK) {}  // 16: gzip wrapper
    ~Inflater() { inflateEnd(&zs); }
};

// Inflates the block into `out` (size bytes). The stream stops at the
// declared size: more data is an error (or, for a non-exact payload, left).
void read_gzip(std::ifstream& in, const std::string& where, const Payload& p, std::size_t size, std::byte* out,
               const std::string& what) {
    Inflater z(p.zlib);
    if (!z.ok) fail(where, "cannot initialise zlib", ErrorCode::OutOfMemory);
    const std::string codec = p.zlib ? "zlib" : "gzip";
    in.seekg(static_cast<std::streamoff>(p.offset));
    std::vector<unsigned char> input(std::size_t{1} << 16);
    std::array<unsigned char, 1 << 14> sink;  // skipped bytes, and the probe for extra data
    std::uint64_t skipped = 0;
    std::size_t produced = 0;
    // Bytes after the block that must be there too (later volumes), and those seen.
    const std::uint64_t rest = p.whole > p.skip + size ? p.whole - p.skip - size : 0;
    std::uint64_t after = 0;
    bool stream_end = false;
    bool eof = false;

    const auto refill = [&] {  // false once the input is used up and the file ends
        if (z.zs.avail_in > 0) return true;
        if (eof) return false;
        const std::size_t n = read_some(in, reinterpret_cast<char*>(input.data()), input.size(), where);
        eof = n == 0;
        z.zs.next_in = input.data();
        z.zs.avail_in = static_cast<uInt>(n);
        return n > 0;
    };

    for (;;) {
        if (stream_end) {
            // Concatenated gzip members form one valid .gz file; anything else
            // after the stream (after a zlib stream, anything) is junk.
            if (!refill()) break;
            if (p.zlib || z.zs.next_in[0] != 0x1f) {
                if (p.exact) fail(where, "broken " + codec + " data: junk after the end of the " + codec + " stream");
                break;
            }
            inflateReset(&z.zs);
            stream_end = false;
        }
        unsigned char* dst = sink.data();
        std::size_t room;
        if (skipped < p.skip) {
            room = static_cast<std::size_t>(std::min<std::uint64_t>(sink.size(), p.skip - skipped));
        } else if (produced < size) {
            // `out` is a lazily committed mapping when large (allocate_voxels):
            // a header promising gigabytes over a tiny stream costs only what
            // the stream really holds.
            dst = reinterpret_cast<unsigned char*>(out) + produced;
            room = size - produced;
        } else if (after < rest) {
            room = static_cast<std::size_t>(std::min<std::uint64_t>(sink.size(), rest - after));
        } else if (p.exact) {
            room = 1;  // everything expected is here: is there more?
        } else {
            // Everything expected is here, and more may follow (later volumes
            // of a 4-D NIfTI): inflate it into the sink, to reach the trailer
            // whose CRC and length tell a complete stream from a cut one.
            if (!p.check_end) break;
            room = sink.size();
        }
        room = std::min<std::size_t>(room, UINT_MAX);
        refill();
        z.zs.next_out = dst;
        z.zs.avail_out = static_cast<uInt>(room);
        const int ret = inflate(&z.zs, Z_NO_FLUSH);
        const std::size_t got = room - z.zs.avail_out;
        if (skipped < p.skip) {
            skipped += got;
        } else if (produced < size) {
            produced += got;
        } else if (after < rest) {
            after += got;
        } else if (got > 0 && p.exact) {
            fail(where, codec + " data longer than expected: more than " + whole_text(p, size, what));
        }
        if (ret == Z_STREAM_END) {
            stream_end = true;
        } else if (ret == Z_BUF_ERROR) {  // no progress possible: input used up
            if (eof && z.zs.avail_in == 0) break;
            if (z.zs.avail_in > 0 && got == 0) fail(where, "broken " + codec + " data: inflate made no progress");
        } else if (ret != Z_OK) {
            fail(where, "broken " + codec + " data: " + (z.zs.msg ? z.zs.msg : "inflate error " + std::to_string(ret)));
        }
    }
    if (skipped < p.skip || produced < size || after < rest)
        fail(where, "truncated " + codec + " data: it holds " + std::to_string(skipped + produced + after) +
                        " bytes, expected " + whole_text(p, size, what));
    if ((p.exact || p.check_end) && !stream_end)
        fail(where, "truncated " + codec + " data: the stream ends before its trailer");
}

}  // namespace

bool has_magic(const fs::path& path, std::uint64_t at, std::string_view magic) {
    std::ifstream in(path, std::ios::binary);
    std::string got(magic.size(), '\0');
    in.seekg(std::streamoff(at));
    in.read(got.data(), std::streamsize(got.size()));
    return in && got == magic;
}

std::vector<std::byte> read_payload(const fs::path& path, const std::string& where, const Payload& payload,
                                    std::size_t size, const std::string& what) {
    std::vector<std::byte> out(size);
    read_payload_into(path, where, payload, size, out.data(), what);
    return out;
}

void read_payload_into(const fs::path& path, const std::string& where, const Payload& payload, std::size_t size,
                       std::byte* out, const std::string& what) {
    const std::uintmax_t file_size = checked_file_size(path, where);
    if (!payload.gzip) check_plain_extent(file_size, where, payload, size, what);
    std::ifstream in = open_for_reading(path, where);
    if (payload.gzip) read_gzip(in, where, payload, size, out, what);
    else read_plain(in, where, payload, size, out);
}

VoxelProbe*& voxel_probe() {
    thread_local VoxelProbe* probe = nullptr;
    return probe;
}

Volume read_volume(const fs::path& path, const std::string& where, const Payload& payload, const VoxelLayout& layout,
                   const LoadOptions& options) {
    const std::string what = describe(layout.dims, layout.type);
    const std::size_t size = voxel_bytes(layout.dims, layout.type, where);
    check_memory(size, options, where, what);  // before anything is allocated
    const std::uintmax_t file_size = checked_file_size(path, where);
    const std::size_t width = scalar_size(layout.type);
    if (VoxelProbe* probe = voxel_probe()) {  // locate_voxels: where, not what
        probe->found = true;
        probe->compressed = payload.gzip;
        if (!payload.gzip) check_plain_extent(file_size, where, payload, size, what);
        probe->file = VoxelFile{path, payload.offset + payload.skip, layout.dims, layout.type, layout.little_endian,
                                layout.spacing};
        return Volume();
    }
    std::shared_ptr<std::byte> voxels;
    if (payload.gzip)  // the skipped bytes and the voxels from what follows the offset
        check_stored(std::max(payload.whole, checked_sum(payload.skip, size, where, "the data's size")),
                     file_size > payload.offset ? file_size - payload.offset : 0, kDeflateExpansion, where, what);
    if (!payload.gzip) {
        check_plain_extent(file_size, where, payload, size, what);
        // Mapped where the voxels are aligned for their type in the file.
        if ((payload.offset + payload.skip) % width == 0)
            voxels = map_file(path, where, payload.offset + payload.skip, size);
    }
    if (!voxels) {
        voxels = allocate_voxels(size, where);
        std::ifstream in = open_for_reading(path, where);
        if (payload.gzip) read_gzip(in, where, payload, size, voxels.get(), what);
        else read_plain(in, where, payload, size, voxels.get());
    }
    to_host_order(voxels.get(), size, width, layout.little_endian);
    return Volume::adopt(layout.dims, layout.type, std::move(voxels), layout.spacing);
}

void to_host_order(std::byte* data, std::size_t size, std::size_t width, bool file_is_little_endian) {
    if (width < 2 || file_is_little_endian == (std::endian::native == std::endian::little)) return;
    for (std::size_t i = 0; i + width <= size; i += width) std::reverse(data + i, data + i + width);
}

void to_host_order(std::vector<std::byte>& data, std::size_t width, bool file_is_little_endian) {
    to_host_order(data.data(), data.size(), width, file_is_little_endian);
}

namespace {

struct Deflater {
    z_stream zs{};
    bool ok = deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY) == Z_OK;
    ~Deflater() { deflateEnd(&zs); }
};

void write_stream(AtomicFile& out, const std::string& where, const std::byte* data, std::size_t size,
                  std::size_t width, bool gzip) {
    Deflater z;
    if (gzip && !z.ok) fail(where, "cannot initialise zlib", ErrorCode::OutOfMemory);
    constexpr std::size_t kChunk = std::size_t{1} << 20;  // a multiple of every scalar size
    std::vector<std::byte> swapped;
    std::vector<unsigned char> packed(gzip ? kChunk : 0);
    const auto put = [&](const void* bytes, std::size_t n) { out.write(bytes, n); };
    for (std::size_t pos = 0;;) {
        const std::size_t n = std::min(kChunk, size - pos);
        const std::byte* chunk = data + pos;
        if (width > 1 && std::endian::native != std::endian::little) {  // the byte-swap path
            swapped.assign(chunk, chunk + n);
            to_host_order(swapped, width, false);  // the swap is its own inverse
            chunk = swapped.data();
        }
        pos += n;
        const bool last = pos == size;
        if (!gzip) {
            put(chunk, n);
        } else {
            z.zs.next_in = reinterpret_cast<Bytef*>(const_cast<std::byte*>(chunk));
            z.zs.avail_in = static_cast<uInt>(n);
            int ret;
            do {  // drain deflate's output until it has taken the whole chunk
                z.zs.next_out = packed.data();
                z.zs.avail_out = static_cast<uInt>(packed.size());
                ret = deflate(&z.zs, last ? Z_FINISH : Z_NO_FLUSH);
                if (ret == Z_STREAM_ERROR) fail(where, "gzip compression failed", ErrorCode::Internal);
                put(packed.data(), packed.size() - z.zs.avail_out);
            } while (z.zs.avail_out == 0 || (last && ret != Z_STREAM_END));
        }
        if (last) break;
    }
}

}  // namespace

void write_little_endian(const fs::path& path, const std::byte* data, std::size_t size, std::size_t width,
                         bool gzip, bool overwrite, std::string_view header) {
    AtomicFile out(path, overwrite);  // whole or not at all: a failure leaves no half-written volume
    out.write(header);
    write_stream(out, path.string(), data, size, width, gzip);
    out.commit();
}

}  // namespace kdskip::io_detail
