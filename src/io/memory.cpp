// SPDX-License-Identifier: Apache-2.0
// Memory for volumes: how much there is (available_memory, machine_memory,
// the limit of LoadOptions::max_memory), and the storage voxels are read
// into: a vector for small blocks, an anonymous mapping (pages committed only
// when written) for large ones, or a private map of the file itself.
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "io/detail.hpp"
#include "kdskip/io.hpp"

namespace kdskip {

namespace {

// A field of /proc/meminfo in bytes ("MemAvailable:  123456 kB"), if present.
std::optional<std::uint64_t> meminfo(std::string_view key) {
    std::ifstream in("/proc/meminfo");
    std::string name;
    std::uint64_t kib = 0;
    std::string unit;
    while (in >> name >> kib) {
        std::getline(in, unit);
        if (name.size() == key.size() + 1 && name.starts_with(key) && name.back() == ':') return kib * 1024;
    }
    return std::nullopt;
}

std::uint64_t pages(int name) {
    const long n = sysconf(name), size = sysconf(_SC_PAGESIZE);
    return n > 0 && size > 0 ? static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(size) : 0;
}

}  // namespace

std::uint64_t available_memory() {
    if (const auto v = meminfo("MemAvailable")) return *v;
    return pages(_SC_AVPHYS_PAGES);
}

std::uint64_t machine_memory() {
    const auto total = meminfo("MemTotal"), swap = meminfo("SwapTotal");
    return (total ? *total : pages(_SC_PHYS_PAGES)) + swap.value_or(0);
}

std::optional<std::uint64_t> parse_memory_size(std::string_view text) {
    // digits, an optional fraction, an optional unit: nothing else.
    std::size_t i = 0;
    std::uint64_t whole = 0;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) {
        if (whole > (UINT64_MAX - 9) / 10) return std::nullopt;
        whole = whole * 10 + static_cast<std::uint64_t>(text[i++] - '0');
    }
    if (i == 0) return std::nullopt;
    double fraction = 0, scale = 0.1;
    if (i < text.size() && text[i] == '.') {
        const std::size_t start = ++i;
        for (; i < text.size() && std::isdigit(static_cast<unsigned char>(text[i])); ++i, scale /= 10)
            fraction += scale * (text[i] - '0');
        if (i == start) return std::nullopt;
    }
    std::string unit;
    for (; i < text.size(); ++i) unit += static_cast<char>(std::toupper(static_cast<unsigned char>(text[i])));
    if (unit.ends_with("IB")) unit.resize(unit.size() - 2);
    else if (unit.ends_with("B")) unit.resize(unit.size() - 1);
    int shift = 0;
    if (unit == "K") shift = 10;
    else if (unit == "M") shift = 20;
    else if (unit == "G") shift = 30;
    else if (unit == "T") shift = 40;
    else if (!unit.empty()) return std::nullopt;
    if (shift == 0 && fraction > 0) return std::nullopt;  // a fraction of a byte
    if (whole > (UINT64_MAX >> shift) - 1) return std::nullopt;
    return (whole << shift) + static_cast<std::uint64_t>(std::floor(fraction * static_cast<double>(std::uint64_t{1} << shift)));
}

void check_memory(std::uint64_t size, const std::optional<std::uint64_t>& max_memory, const std::string& where,
                  const std::string& what) {
    const std::uint64_t machine = machine_memory();
    const std::uint64_t limit = max_memory ? *max_memory : available_memory();
    // Exact counts where the rounded ones would read "4.0 KiB, more than 4.0 KiB".
    const auto show = [&](std::uint64_t n, std::uint64_t other) {
        return io_detail::format_bytes(n) == io_detail::format_bytes(other) ? std::to_string(n) + " bytes" : io_detail::format_bytes(n);
    };
    const std::string needs = what + " needs " + show(size, limit) + ", more than ";
    if (machine > 0 && size > machine)
        io_detail::fail(where, needs + "this machine's " + io_detail::format_bytes(machine) + " of memory", ErrorCode::OutOfMemory);
    if (size <= limit) return;
    if (max_memory)
        io_detail::fail(where, needs + "the memory limit of " + show(limit, size) + " (max memory)", ErrorCode::OutOfMemory);
    io_detail::fail(where, needs + "the " + io_detail::format_bytes(limit) + " of memory available (a larger max memory allows up to " +
                    io_detail::format_bytes(machine) + ")", ErrorCode::OutOfMemory);
}

namespace io_detail {

std::string format_bytes(std::uint64_t bytes) {
    const char* units[] = {"bytes", "KiB", "MiB", "GiB", "TiB"};
    double v = static_cast<double>(bytes);
    int u = 0;
    while (v >= 1024 && u < 4) v /= 1024, ++u;
    char buf[48];
    if (u == 0) std::snprintf(buf, sizeof buf, "%llu bytes", static_cast<unsigned long long>(bytes));
    else std::snprintf(buf, sizeof buf, "%.1f %s", v, units[u]);
    return buf;
}

void check_memory(std::size_t size, const LoadOptions& options, const std::string& where, const std::string& what) {
    kdskip::check_memory(size, options.max_memory, where, what);
}

void check_stored(std::uint64_t size, std::uint64_t stored, std::uint64_t expansion, const std::string& where,
                  const std::string& what) {
    if (expansion == kUnboundedExpansion) return;
    const std::uint64_t most = stored > UINT64_MAX / expansion ? UINT64_MAX : stored * expansion;
    if (size <= most) return;
    fail(where, "truncated: " + what + " needs " + std::to_string(size) + " bytes, but the file holds only " +
                    std::to_string(stored) + (expansion == 1 ? std::string(" bytes of them")
                                                             : " compressed bytes (at most " + std::to_string(most) +
                                                                   " bytes decompressed)"));
}

void check_declared(std::uint64_t size, std::uint64_t stored, std::uint64_t expansion, const LoadOptions& options,
                    const std::string& where, const std::string& what) {
    // The limit first: a header asking for too much is told so, whatever else is wrong.
    kdskip::check_memory(size, options.max_memory, where, what);
    check_stored(size, stored, expansion, where, what);
}

std::uint64_t checked_product(std::uint64_t a, std::uint64_t b, const std::string& where, const std::string& what) {
    std::uint64_t out = 0;
    if (__builtin_mul_overflow(a, b, &out)) fail(where, what + " overflows 64 bits (" + std::to_string(a) + " x " + std::to_string(b) + ")");
    return out;
}

std::uint64_t checked_sum(std::uint64_t a, std::uint64_t b, const std::string& where, const std::string& what) {
    std::uint64_t out = 0;
    if (__builtin_add_overflow(a, b, &out)) fail(where, what + " overflows 64 bits (" + std::to_string(a) + " + " + std::to_string(b) + ")");
    return out;
}

namespace {

// Blocks below this are plain vectors (cheaper than a mapping, and checked
// by AddressSanitizer); above, mappings, which commit only the pages used.
constexpr std::size_t kMapThreshold = std::size_t{1} << 20;

std::shared_ptr<std::byte> mapping(void* base, std::size_t length, std::size_t offset_in_map) {
    return std::shared_ptr<std::byte>(static_cast<std::byte*>(base) + offset_in_map,
                                      [base, length](std::byte*) { munmap(base, length); });
}

}  // namespace

std::shared_ptr<std::byte> allocate_voxels(std::size_t size, const std::string& where) {
    if (size < kMapThreshold) {
        auto vector = std::make_shared<std::vector<std::byte>>(size);
        return std::shared_ptr<std::byte>(vector, vector->data());
    }
    void* p = mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (p == MAP_FAILED)
        fail(where, "cannot allocate " + format_bytes(size) + ": " + std::strerror(errno), ErrorCode::OutOfMemory);
    return mapping(p, size, 0);
}

std::shared_ptr<std::byte> map_file(const fs::path& path, const std::string& where, std::uint64_t offset,
                                    std::size_t size) {
    if (size < kMapThreshold) return nullptr;
    const std::uint64_t page = static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
    const std::uint64_t start = offset - offset % page;
    const std::size_t length = static_cast<std::size_t>(offset - start) + size;
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(where, std::string("cannot open: ") + std::strerror(errno), ErrorCode::Io);
    // Private and writable: changes (a byte swap, a numpy write) are copies
    // of the touched pages, never written back to the file.
    void* p = mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, static_cast<off_t>(start));
    ::close(fd);  // the mapping keeps the file
    if (p == MAP_FAILED) return nullptr;  // a file system without mmap: read instead
    return mapping(p, length, static_cast<std::size_t>(offset - start));
}

}  // namespace io_detail

}  // namespace kdskip
