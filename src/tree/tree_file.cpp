// SPDX-License-Identifier: Apache-2.0
// Tree files (docs/tree-format.md): a 160-byte little-endian header, then the
// nodes exactly as they lie in memory. Reading trusts nothing: every size is
// checked against the bytes really there before anything is allocated or
// read, both checksums are verified, and the tree is checked (Tree::check)
// before it is returned.
#include <zlib.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "io/detail.hpp"
#include "kdskip/error.hpp"
#include "kdskip/tree.hpp"
#include "util/atomic_file.hpp"

namespace kdskip {

namespace {

namespace fs = std::filesystem;
using io_detail::fail;  // fail(where, what, code = ErrorCode::Format)

constexpr std::size_t kHeaderSize = sizeof(TreeFileHeader);
constexpr std::size_t kHeaderCrcOffset = offsetof(TreeFileHeader, header_crc32);
constexpr bool kLittleEndianHost = std::endian::native == std::endian::little;

// CRC-32 of zlib (and PNG, gzip, Python's zlib.crc32).
std::uint32_t crc32_of(const void* data, std::size_t size) {
    return static_cast<std::uint32_t>(crc32_z(0, static_cast<const Bytef*>(data), size));
}

// The file is little-endian; a big-endian host swaps every field in place
// (a no-op on the little-endian hosts kdskip targets).
template <class T>
void swap_field(T& v) {
    if constexpr (!kLittleEndianHost && sizeof(T) > 1) {
        auto* b = reinterpret_cast<unsigned char*>(&v);
        for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    }
}
void swap_header(TreeFileHeader& h) {
    swap_field(h.version), swap_field(h.header_size), swap_field(h.node_size), swap_field(h.flags);
    swap_field(h.dl), swap_field(h.leaf_div), swap_field(h.gain_div), swap_field(h.node_crc32);
    for (int a = 0; a < 3; ++a) swap_field(h.grid_dims[a]), swap_field(h.volume_dims[a]);
    swap_field(h.node_count), swap_field(h.leaf_count), swap_field(h.occupied), swap_field(h.tf_hash);
    swap_field(h.depth), swap_field(h.header_crc32);
}
void swap_nodes(Node* nodes, std::size_t count) {
    if constexpr (!kLittleEndianHost) {
        auto* words = reinterpret_cast<std::int32_t*>(nodes);
        for (std::size_t i = 0; i < count * (sizeof(Node) / 4); ++i) swap_field(words[i]);
    }
}

// Checks the header, given the first bytes of the input (up to the header's
// size) and the input's total size, and returns it in host order.
TreeFileHeader read_header(std::span<const std::byte> prefix, std::uint64_t total, const std::string& where) {
    const auto truncated = [&] {
        fail(where, "truncated: " + std::to_string(total) + " bytes, but the header alone has " +
                        std::to_string(kHeaderSize));
    };
    if (total == 0) fail(where, "empty, not a kdskip tree file");
    const std::size_t magic_seen = std::min(prefix.size(), kTreeFileMagic.size());
    if (std::memcmp(prefix.data(), kTreeFileMagic.data(), magic_seen) != 0)
        fail(where, "not a kdskip tree file (it does not start with \"KDSKTREE\")");
    TreeFileHeader h{};
    std::memcpy(&h, prefix.data(), std::min(prefix.size(), kHeaderSize));
    swap_header(h);
    if (prefix.size() < offsetof(TreeFileHeader, node_size)) truncated();  // also a part of the magic
    if (h.version != kTreeFormatVersion)
        fail(where, "tree format version " + std::to_string(h.version) + " is not supported (this kdskip reads version " +
                        std::to_string(kTreeFormatVersion) + ")",
             ErrorCode::Unsupported);
    if (h.header_size != kHeaderSize)
        fail(where, "header size " + std::to_string(h.header_size) + ", but version 1 has " + std::to_string(kHeaderSize));
    if (prefix.size() < kHeaderSize) truncated();
    if (crc32_of(prefix.data(), kHeaderCrcOffset) != h.header_crc32)
        fail(where, "header checksum mismatch: the file is corrupt");
    // The checksum holds; what follows catches a writer that broke the rules.
    const auto corrupt = [&](const std::string& what) { fail(where, "corrupt header: " + what); };
    if (h.node_size != sizeof(Node))
        corrupt("node size " + std::to_string(h.node_size) + ", expected " + std::to_string(sizeof(Node)));
    if (h.flags != 0) corrupt("unknown flags " + std::to_string(h.flags));
    for (std::uint8_t r : h.reserved)
        if (r != 0) corrupt("reserved bytes are not zero");
    if (h.mode > 2) corrupt("mode " + std::to_string(h.mode) + " (0 voxel, 1 cell, 2 label)");
    if (h.volume_type > std::uint8_t(ScalarType::Float64) && h.volume_type != kUnknownVolumeType)
        corrupt("volume type " + std::to_string(h.volume_type));
    if (h.node_count > (UINT64_MAX - kHeaderSize) / sizeof(Node) || h.node_count > std::uint64_t(INT32_MAX))
        corrupt("node count " + std::to_string(h.node_count) + " is impossible");
    const std::uint64_t expected = kHeaderSize + h.node_count * sizeof(Node);
    if (total < expected)
        fail(where, "truncated: " + std::to_string(total) + " bytes, but " + std::to_string(h.node_count) +
                        " nodes need " + std::to_string(expected));
    if (total > expected)
        fail(where, std::to_string(total - expected) + " trailing bytes after the " + std::to_string(h.node_count) +
                        " nodes (" + std::to_string(expected) + " bytes expected)");
    if (h.leaf_count > h.node_count || h.depth > h.node_count)
        corrupt(std::to_string(h.leaf_count) + " leaves and depth " + std::to_string(h.depth) + " for " +
                std::to_string(h.node_count) + " nodes");
    return h;
}

// The tree of a checked header and its nodes (file byte order, checksum not
// yet verified), checked as a whole.
Tree finish(const TreeFileHeader& h, std::vector<Node>&& nodes, const std::string& where) {
    if (crc32_of(nodes.data(), nodes.size() * sizeof(Node)) != h.node_crc32)
        fail(where, "node checksum mismatch: the file is corrupt");
    swap_nodes(nodes.data(), nodes.size());
    Tree t;
    for (int a = 0; a < 3; ++a) {
        t.grid_dims[std::size_t(a)] = h.grid_dims[a];
        t.built_with.volume_dims[std::size_t(a)] = h.volume_dims[a];
    }
    t.occupied = h.occupied;
    t.nodes = std::move(nodes);
    t.derive_leaves();
    t.built_with.mode = Mode(h.mode);  // (the enum's values are the file's)
    t.built_with.params = {h.dl, h.leaf_div, h.gain_div};
    t.built_with.tf_hash = h.tf_hash;
    if (h.volume_type != kUnknownVolumeType) t.built_with.volume_type = ScalarType(h.volume_type);
    t.check(where);
    if (h.leaf_count != t.leaves.size())
        fail(where, "the header says " + std::to_string(h.leaf_count) + " leaves, the nodes hold " +
                        std::to_string(t.leaves.size()));
    if (h.depth != std::uint32_t(t.depth()))
        fail(where, "the header says depth " + std::to_string(h.depth) + ", the nodes have " + std::to_string(t.depth()));
    return t;
}

// The file's bytes of a checked tree.
std::vector<std::byte> encode(const Tree& t) {
    const BuiltWith& built_with = t.built_with;
    const std::vector<Node>& nodes = t.nodes;
    TreeFileHeader h{};
    std::memcpy(h.magic, kTreeFileMagic.data(), kTreeFileMagic.size());
    h.version = kTreeFormatVersion;
    h.header_size = kHeaderSize;
    h.node_size = sizeof(Node);
    h.mode = std::uint8_t(built_with.mode);
    h.volume_type = built_with.volume_type ? std::uint8_t(*built_with.volume_type) : kUnknownVolumeType;
    h.dl = built_with.params.dl;
    h.leaf_div = built_with.params.leaf_div;
    h.gain_div = built_with.params.gain_div;
    for (int a = 0; a < 3; ++a) {
        h.grid_dims[a] = t.grid_dims[std::size_t(a)];
        h.volume_dims[a] = built_with.volume_dims[std::size_t(a)];
    }
    h.node_count = nodes.size();
    h.leaf_count = t.leaves.size();
    h.occupied = t.occupied;
    h.tf_hash = built_with.tf_hash;
    h.depth = std::uint32_t(t.depth());
    std::vector<std::byte> out(kHeaderSize + nodes.size() * sizeof(Node));
    std::byte* node_bytes = out.data() + kHeaderSize;
    if (!nodes.empty()) std::memcpy(node_bytes, nodes.data(), nodes.size() * sizeof(Node));
    swap_nodes(reinterpret_cast<Node*>(node_bytes), nodes.size());
    h.node_crc32 = crc32_of(node_bytes, nodes.size() * sizeof(Node));
    swap_header(h);
    std::memcpy(out.data(), &h, kHeaderSize);
    const std::uint32_t header_crc = crc32_of(out.data(), kHeaderCrcOffset);
    std::uint32_t le = header_crc;
    swap_field(le);
    std::memcpy(out.data() + kHeaderCrcOffset, &le, sizeof le);
    return out;
}

// check(), but for a tree the caller made: an argument error.
void check_argument(const Tree& t, const std::string& where) {
    try {
        t.check(where);
    } catch (const Error& e) {
        throw Error(ErrorCode::Argument, e.what());
    }
}

}  // namespace

std::vector<std::byte> Tree::to_bytes() const {
    check_argument(*this, "tree");
    return encode(*this);
}

Tree Tree::from_bytes(std::span<const std::byte> bytes, std::string_view where) {
    const std::string w(where);
    const TreeFileHeader h = read_header(bytes.first(std::min(bytes.size(), kHeaderSize)), bytes.size(), w);
    std::vector<Node> nodes(h.node_count);
    if (!nodes.empty()) std::memcpy(nodes.data(), bytes.data() + kHeaderSize, nodes.size() * sizeof(Node));
    return finish(h, std::move(nodes), w);
}

Tree Tree::load(const fs::path& path) {
    const std::string where = path.empty() ? std::string("(empty path)") : path.string();
    std::error_code ec;
    if (fs::is_directory(path, ec)) fail(where, "is a directory, not a tree file", ErrorCode::Io);
    const std::uintmax_t size = io_detail::checked_file_size(path, where);
    errno = 0;
    std::ifstream in(path, std::ios::binary);
    if (!in) fail(where, std::string("cannot open: ") + (errno ? std::strerror(errno) : "unknown error"), ErrorCode::Io);
    auto read = [&](void* into, std::size_t n) {
        in.read(static_cast<char*>(into), std::streamsize(n));
        if (in.bad()) fail(where, "read error", ErrorCode::Io);
        if (std::size_t(in.gcount()) != n) fail(where, "the file shrank while being read", ErrorCode::Io);
    };
    std::byte prefix[kHeaderSize];
    const std::size_t prefix_size = std::size_t(std::min<std::uintmax_t>(size, kHeaderSize));
    read(prefix, prefix_size);
    const TreeFileHeader h = read_header({prefix, prefix_size}, size, where);
    std::vector<Node> nodes(h.node_count);  // the file's size has been checked to hold them
    read(nodes.data(), nodes.size() * sizeof(Node));
    return finish(h, std::move(nodes), where);
}

void Tree::save(const fs::path& path, bool overwrite) const {
    // Refuses a bad target before encoding; then the whole file or nothing.
    check_output_file(path, overwrite);
    const std::string where = path.string();
    check_argument(*this, where + ": cannot save an invalid tree");
    const std::vector<std::byte> bytes = encode(*this);
    write_file_atomically(path, {reinterpret_cast<const char*>(bytes.data()), bytes.size()}, overwrite);
}

bool is_tree_file(const fs::path& path) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return false;
    std::ifstream in(path, std::ios::binary);
    char magic[8] = {};
    in.read(magic, sizeof magic);
    return in.gcount() == std::streamsize(sizeof magic) && std::string_view(magic, sizeof magic) == kTreeFileMagic;
}

}  // namespace kdskip
