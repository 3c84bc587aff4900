// SPDX-License-Identifier: Apache-2.0
// Loading within memory: the limit (LoadOptions::max_memory, --max-memory)
// is checked before anything is allocated, gzip data stops at the declared
// size, and large blocks are mapped or inflated into place (one buffer, no
// copy) with the same voxels as a plain read.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "kdskip/io.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using kdskip::Dims;
using kdskip::ErrorCode;
using kdskip::LoadOptions;
using kdskip::ScalarType;
using kdskip::Volume;

namespace {

class Scratch {
public:
    Scratch() : path_(fs::temp_directory_path() / ("kdskip_test_memory_" + std::to_string(std::random_device{}()))) {
        fs::create_directories(path_);
    }
    ~Scratch() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    fs::path write(const std::string& name, const std::string& bytes) const {
        std::ofstream(path_ / name, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        return path_ / name;
    }
    const fs::path& path() const { return path_; }

private:
    fs::path path_;
};

using kdskip::testing::gzip;

// n bytes of a pattern that no two neighbouring voxels share.
std::string pattern(std::size_t n) {
    std::string s(n, '\0');
    for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<char>((i * 131 + i / 251) & 0xff);
    return s;
}

std::string file_contents(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

LoadOptions limit(std::uint64_t max_memory) {
    LoadOptions o;
    o.max_memory = max_memory;
    return o;
}

ErrorCode load_error(const fs::path& p, const LoadOptions& o, std::string* message = nullptr) {
    try {
        (void)kdskip::load_volume(p, o);
    } catch (const kdskip::Error& e) {
        if (message) *message = e.what();
        return e.code();
    }
    ADD_FAILURE() << p << " loaded";
    return ErrorCode::Internal;
}

}  // namespace

TEST(Memory, ParseMemorySize) {
    EXPECT_EQ(kdskip::parse_memory_size("4G"), std::uint64_t{4} << 30);
    EXPECT_EQ(kdskip::parse_memory_size("512M"), std::uint64_t{512} << 20);
    EXPECT_EQ(kdskip::parse_memory_size("64k"), std::uint64_t{64} << 10);
    EXPECT_EQ(kdskip::parse_memory_size("2TiB"), std::uint64_t{2} << 40);
    EXPECT_EQ(kdskip::parse_memory_size("1.5G"), std::uint64_t{3} << 29);
    EXPECT_EQ(kdskip::parse_memory_size("1000000"), 1000000u);
    EXPECT_EQ(kdskip::parse_memory_size("100B"), 100u);
    for (const char* bad : {"", "G", "-1G", "1.G", "1.5", "4X", "4 G", "1e9", "99999999999999999999", "20000000T"})
        EXPECT_FALSE(kdskip::parse_memory_size(bad).has_value()) << bad;
}

TEST(Memory, MachineFiguresArePlausible) {
    EXPECT_GT(kdskip::available_memory(), std::uint64_t{1} << 20);
    EXPECT_GE(kdskip::machine_memory(), kdskip::available_memory());
}

TEST(Memory, LimitRefusesBeforeReading) {
    const Scratch dir;
    // 4096 bytes of voxels: within a 4K limit, not within 4095 bytes.
    const fs::path raw = dir.write("v_16x16x16_uint8.raw", pattern(4096));
    EXPECT_EQ(kdskip::load_volume(raw, limit(4096)).byte_size(), 4096u);
    std::string msg;
    EXPECT_EQ(load_error(raw, limit(4095), &msg), ErrorCode::OutOfMemory);
    EXPECT_NE(msg.find("16x16x16 uint8 needs 4096 bytes, more than the memory limit of 4095 bytes"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos);

    // Headers that promise more than the file holds: the limit speaks first
    // (no "truncated"), so nothing of that size is ever allocated.
    const fs::path gib = dir.write("gib.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1024 1024 1024\n"
                                               "encoding: gzip\n\n" + gzip("tiny"));
    EXPECT_EQ(load_error(gib, limit(std::uint64_t{512} << 20), &msg), ErrorCode::OutOfMemory);
    EXPECT_NE(msg.find("needs 1.0 GiB, more than the memory limit of 512.0 MiB"), std::string::npos) << msg;
    // Without a limit: the memory available now, and never past the machine.
    const fs::path nrrd = dir.write("big.nrrd", "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 4096 4096 4096\n"
                                                "endian: little\nencoding: gzip\n\n" + gzip("tiny"));
    EXPECT_EQ(load_error(nrrd, LoadOptions{}, &msg), ErrorCode::OutOfMemory);
    EXPECT_NE(msg.find("needs 128.0 GiB, more than"), std::string::npos) << msg;
    const fs::path lie = dir.write("lie_4096x4096x4096_float64.raw", "x");
    EXPECT_EQ(load_error(lie, limit(UINT64_MAX), &msg), ErrorCode::OutOfMemory);
    EXPECT_NE(msg.find("this machine's"), std::string::npos) << msg;
}

TEST(Memory, GzipStopsAtTheDeclaredSize) {
    const Scratch dir;
    // A raw.gz inflating past its name's size is refused, whatever follows.
    const fs::path longer = dir.write("v_8x8x8_uint8.raw.gz", gzip(pattern(512 + 100000)));
    std::string msg;
    EXPECT_EQ(load_error(longer, LoadOptions{}, &msg), ErrorCode::Format);
    EXPECT_NE(msg.find("longer than expected"), std::string::npos) << msg;
    // A large one (inflated into a lazily committed mapping) that is short.
    const std::size_t big = std::size_t{3} << 20;
    const fs::path shorter = dir.write("v_1024x1024x3_uint8.raw.gz", gzip(pattern(big - 1)));
    EXPECT_EQ(load_error(shorter, LoadOptions{}, &msg), ErrorCode::Format);
    EXPECT_NE(msg.find("truncated gzip data"), std::string::npos) << msg;
    const fs::path exact = dir.write("v_1024x1024x3_uint8.raw", pattern(big));
    const fs::path exact_gz = dir.write("v_1024x1024x3_uint8.raw.gz", gzip(pattern(big)));
    const Volume a = kdskip::load_volume(exact), b = kdskip::load_volume(exact_gz);
    ASSERT_EQ(a.byte_size(), big);
    ASSERT_EQ(b.byte_size(), big);
    EXPECT_EQ(std::memcmp(a.data(), pattern(big).data(), big), 0);
    EXPECT_EQ(std::memcmp(b.data(), a.data(), big), 0);
}

// Large plain data is mapped copy-on-write: the voxels are the file's, a
// loaded volume is writable (numpy arrays of kdskip.load are), and writing
// (or the byte swap of big-endian data) never reaches the file.
TEST(Memory, MappedVolumesAreWritableCopies) {
    const Scratch dir;
    const Dims dims{512, 512, 4};
    const std::string data = pattern(std::size_t(dims[0] * dims[1] * dims[2]) * 2);
    const fs::path raw = dir.write("v_512x512x4_uint16.raw", data);
    Volume v = kdskip::load_volume(raw);
    ASSERT_EQ(v.byte_size(), data.size());
    EXPECT_EQ(std::memcmp(v.data(), data.data(), data.size()), 0);
    v.mutable_as<std::uint16_t>()[12345] = 7;
    EXPECT_EQ(v.value(12345 % 512, 12345 / 512, 0), 7.0);
    EXPECT_EQ(file_contents(raw), data);

    // Big-endian NRRD, header of odd length (voxels unaligned in the file:
    // read, not mapped) and of even length (mapped), swapped in place.
    for (const std::string pad : {"", "#\n"}) {
        const std::string header = "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 512 512 4\nendian: big\n"
                                   "encoding: raw\n" + pad + "\n";
        const fs::path nrrd = dir.write("big_endian" + std::to_string(pad.size()) + ".nrrd", header + data);
        const Volume n = kdskip::load_volume(nrrd);
        const auto* got = n.as<std::uint16_t>();
        const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
        for (std::size_t i : {std::size_t{0}, std::size_t{1}, std::size_t{4097}, data.size() / 2 - 1})
            EXPECT_EQ(got[i], (bytes[2 * i] << 8) | bytes[2 * i + 1]) << "voxel " << i << " header " << header.size();
        EXPECT_EQ(file_contents(nrrd), header + data);
    }
}

TEST(Memory, AdoptTakesSharedStorage) {
    auto block = std::shared_ptr<std::byte>(new std::byte[24](), std::default_delete<std::byte[]>());
    Volume v = Volume::adopt({2, 3, 4}, ScalarType::UInt8, block);
    v.mutable_as<std::uint8_t>()[23] = 9;
    EXPECT_EQ(v.value(1, 2, 3), 9.0);
    EXPECT_EQ(std::to_integer<int>(block.get()[23]), 9);
    EXPECT_THROW((void)Volume::adopt({2, 3, 4}, ScalarType::UInt8, nullptr), kdskip::Error);
}

TEST(Memory, CliMaxMemory) {
    const Scratch dir;
    const fs::path raw = dir.write("v_16x16x16_uint8.raw", pattern(4096));
    for (const char* command : {"info", "build", "render"}) {
        const std::string tf = std::string(command) == "info"    ? ""
                               : std::string(command) == "build" ? " --alpha-range 1:2"
                                                                 : " --alpha-range 1:2 --out " + (dir.path() / "r.png").string();
        const auto r = kdskip::testing::run_cli(std::string(command) + " " + raw.string() + tf + " --max-memory 4000");
        EXPECT_EQ(r.status, 2) << command << ": " << r.err;
        EXPECT_EQ(r.err.rfind("kdskip: error: " + raw.string() + ": 16x16x16 uint8 needs 4.0 KiB", 0), 0u) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    }
    const auto resample = kdskip::testing::run_cli("resample " + raw.string() + " " + (dir.path() / "o_4x4x4_uint8.raw").string() +
                                                   " --dims 4,4,4 --max-memory 1K");
    EXPECT_EQ(resample.status, 2);
    EXPECT_NE(resample.err.find("memory limit of 1.0 KiB"), std::string::npos) << resample.err;
    const auto bench = kdskip::testing::run_cli("bench " + raw.string() + " --alpha-range 1:2 --max-memory 1K");
    EXPECT_EQ(bench.status, 2);
    EXPECT_NE(bench.err.find("memory limit of 1.0 KiB"), std::string::npos) << bench.err;
    const auto ok = kdskip::testing::run_cli("info " + raw.string() + " --max-memory 4K");
    EXPECT_EQ(ok.status, 0) << ok.err;
    const auto bad = kdskip::testing::run_cli("info " + raw.string() + " --max-memory lots");
    EXPECT_EQ(bad.status, 2);
    EXPECT_EQ(bad.err, "kdskip: error: --max-memory: \"lots\" is not a size such as 4G, 512M or 100000 (bytes)\n");
}
