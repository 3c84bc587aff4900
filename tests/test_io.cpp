// SPDX-License-Identifier: Apache-2.0
// Tests of the volume I/O layer: scalar types, dims checks, Volume, raw /
// NRRD / NIfTI reading (plain and gzip, both byte orders), save_raw, every
// kind of bad input, and the real volumes of the shared data folder.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#ifdef __unix__
#include <sys/stat.h>
#endif

#include "kdskip/io.hpp"
#include "kdskip/volume.hpp"
#include "real_data.hpp"
#include "test_util.hpp"
#include "util/text.hpp"

namespace fs = std::filesystem;
using kdskip::Dims;
using kdskip::LoadOptions;
using kdskip::ScalarType;
using kdskip::Volume;

namespace {

const ScalarType kAllTypes[] = {ScalarType::UInt8, ScalarType::Int8,    ScalarType::UInt16, ScalarType::Int16,
                                ScalarType::Int32, ScalarType::Float32, ScalarType::Float64};

// A fresh folder per test under the system temp folder, removed afterwards.
class TempDir {
public:
    TempDir() {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        path_ = fs::temp_directory_path() /
                ("kdskip_test_io_" + std::string(info->name()) + "_" + std::to_string(std::random_device{}()));
        fs::remove_all(path_);
        fs::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    fs::path operator/(const std::string& name) const { return path_ / name; }
    const fs::path& path() const { return path_; }

private:
    fs::path path_;
};

void write_file(const fs::path& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    ASSERT_TRUE(out.good()) << path;
}

using kdskip::testing::gzip;

Volume sample(ScalarType type, Dims dims = {5, 4, 3}) { return kdskip::testing::full_range_volume(type, dims); }

// The voxels as a file would hold them, in either byte order.
std::string file_bytes(const Volume& v, bool big_endian = false) {
    std::string s(reinterpret_cast<const char*>(v.data()), v.byte_size());
    const std::size_t w = kdskip::scalar_size(v.type());
    if (big_endian == (std::endian::native == std::endian::little))
        for (std::size_t i = 0; i + w <= s.size(); i += w) std::reverse(s.begin() + static_cast<std::ptrdiff_t>(i), s.begin() + static_cast<std::ptrdiff_t>(i + w));
    return s;
}

void expect_same(const Volume& got, const Volume& want) {
    ASSERT_EQ(got.dims(), want.dims());
    ASSERT_EQ(got.type(), want.type());
    ASSERT_EQ(got.byte_size(), want.byte_size());
    EXPECT_EQ(std::memcmp(got.data(), want.data(), want.byte_size()), 0) << "voxel values differ";
    const auto& d = want.dims();
    EXPECT_EQ(got.value(0, 0, 0), want.value(0, 0, 0));
    EXPECT_EQ(got.value(d[0] - 1, d[1] - 1, d[2] - 1), want.value(d[0] - 1, d[1] - 1, d[2] - 1));
    const std::int64_t x = d[0] / 2, y = d[1] / 2, z = d[2] / 2;
    EXPECT_EQ(got.value(x, y, z), want.value(x, y, z));
}

void expect_spacing(const Volume& v, std::array<double, 3> s) {
    for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(v.spacing()[a], s[a]) << "axis " << a;
}

// Runs `f`, which must throw kdskip::Error with a one-line message that starts
// with "<path>: " and contains `word`.
template <class F>
void expect_message(F&& f, const fs::path& path, const std::string& word) {
    try {
        f();
    } catch (const kdskip::Error& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.rfind(path.string() + ": ", 0), 0u) << "message does not start with the path: " << msg;
        EXPECT_NE(msg.find(word), std::string::npos) << "message lacks '" << word << "': " << msg;
        EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
        return;
    } catch (...) {
    }
}

#define EXPECT_IO_ERROR(expr, path, word)           \
    do {                                            \
        EXPECT_THROW((void)(expr), kdskip::Error);  \
        expect_message([&] { (void)(expr); }, path, word); \
    } while (0)

std::string nrrd_header(const std::string& type, const std::string& sizes, const std::string& extra,
                        const std::string& encoding = "raw", const std::string& endian = "little") {
    return "NRRD0004\n# written by test_io\ntype: " + type + "\ndimension: 3\nsizes: " + sizes +
           "\nendian: " + endian + "\nencoding: " + encoding + "\n" + extra;
}

// A NIfTI-1 header: the 348 bytes of nifti_1_header, each field written at its
// offset in the chosen byte order.
struct NiftiHeader {
    std::array<char, 348> bytes{};
    bool big = false;

    template <class T>
    void put(std::size_t offset, T value) {
        using U = std::conditional_t<sizeof(T) == 2, std::uint16_t, std::uint32_t>;
        const U u = std::bit_cast<U>(value);
        for (std::size_t i = 0; i < sizeof(T); ++i)
            bytes[offset + (big ? sizeof(T) - 1 - i : i)] = static_cast<char>((u >> (8 * i)) & 0xff);
    }

    NiftiHeader(std::vector<std::int16_t> dim, std::int16_t datatype, std::int16_t bitpix, bool big_endian,
                std::array<float, 3> pixdim = {1, 1, 1}, float vox_offset = 352) : big(big_endian) {
        put<std::int32_t>(0, 348);                      // sizeof_hdr
        put<std::int16_t>(40, static_cast<std::int16_t>(dim.size()));  // dim[0]
        for (std::size_t i = 0; i < dim.size(); ++i) put<std::int16_t>(42 + 2 * i, dim[i]);
        put<std::int16_t>(70, datatype);
        put<std::int16_t>(72, bitpix);
        put<float>(76, 1.0f);  // pixdim[0]: qfac
        for (std::size_t i = 0; i < 3; ++i) put<float>(80 + 4 * i, pixdim[i]);
        put<float>(108, vox_offset);
        put<float>(112, 1.0f);  // scl_slope
        std::memcpy(bytes.data() + 344, "n+1\0", 4);
    }

    // Header, zero padding (an empty extension) up to vox_offset, then data.
    std::string file(const std::string& data, std::size_t vox_offset = 352) const {
        std::string s(bytes.begin(), bytes.end());
        s.resize(vox_offset, '\0');
        return s + data;
    }
};

struct NiftiCode {
    ScalarType type;
    std::int16_t code;
};
const NiftiCode kNiftiCodes[] = {{ScalarType::UInt8, 2},    {ScalarType::Int8, 256},     {ScalarType::Int16, 4},
                                 {ScalarType::UInt16, 512}, {ScalarType::Int32, 8},      {ScalarType::Float32, 16},
                                 {ScalarType::Float64, 64}};

// What a header claiming 512 GiB over a tiny file is told: the memory check
// refuses it where less is available (every machine we test on), else the
// file's size does (`otherwise`).
std::string claim_of_512_gib(const std::string& otherwise) {
    return kdskip::available_memory() < (std::uint64_t{512} << 30) ? "needs 512.0 GiB, more than" : otherwise;
}

std::int16_t bitpix(ScalarType t) { return static_cast<std::int16_t>(8 * kdskip::scalar_size(t)); }

}  // namespace

// ---------------------------------------------------------------- types, dims

TEST(Io, ScalarNamesSizesAndParsing) {
    const char* names[] = {"uint8", "int8", "uint16", "int16", "int32", "float32", "float64"};
    const std::size_t sizes[] = {1, 1, 2, 2, 4, 4, 8};
    for (int i = 0; i < 7; ++i) {
        EXPECT_EQ(kdskip::scalar_name(kAllTypes[i]), names[i]);
        EXPECT_EQ(kdskip::scalar_size(kAllTypes[i]), sizes[i]);
        EXPECT_EQ(kdskip::parse_scalar_type(names[i]), kAllTypes[i]);
    }
    EXPECT_FALSE(kdskip::parse_scalar_type("uint32"));
    EXPECT_FALSE(kdskip::parse_scalar_type(""));
    EXPECT_FALSE(kdskip::parse_scalar_type("uint8 "));
}

// File suffixes fold ASCII only: bytes of UTF-8 names pass through unchanged.
TEST(Io, SuffixCaseFolding) {
    EXPECT_EQ(kdskip::ascii_lower("Head_8x8x8_UINT8.RAW.GZ"), "head_8x8x8_uint8.raw.gz");
    EXPECT_EQ(kdskip::ascii_lower("\xc3\x84" "B.Tif"), "\xc3\x84" "b.tif");
    EXPECT_TRUE(kdskip::ends_with_nocase("scan.NRRD", ".nrrd"));
    EXPECT_TRUE(kdskip::ends_with_nocase(".png", ".png"));
    EXPECT_FALSE(kdskip::ends_with_nocase("scan.nrrdx", ".nrrd"));
    EXPECT_FALSE(kdskip::ends_with_nocase("rd", ".nrrd"));
}

TEST(Io, CheckDims) {
    EXPECT_NO_THROW(kdskip::check_dims({1, 1, 1}, "x"));
    EXPECT_NO_THROW(kdskip::check_dims({4096, 4096, 4096}, "x"));  // exactly 2^36 voxels
    EXPECT_NO_THROW(kdskip::check_dims({kdskip::kMaxAxisExtent, 64, 1}, "x"));
    const auto message = [](const Dims& d) {
        try {
            kdskip::check_dims(d, "vol.raw");
        } catch (const kdskip::Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_EQ(message({0, 4, 4}).rfind("vol.raw: ", 0), 0u);
    EXPECT_NE(message({0, 4, 4}).find("extent 0 on axis x"), std::string::npos);
    EXPECT_NE(message({4, -3, 4}).find("extent -3 on axis y"), std::string::npos);
    EXPECT_NE(message({4, 4, kdskip::kMaxAxisExtent + 1}).find("too large"), std::string::npos);
    EXPECT_NE(message({4097, 4096, 4096}).find("too large"), std::string::npos);
    EXPECT_NE(message({99999999, 99999999, 99999999}).find("too large"), std::string::npos);
    const std::int64_t m = kdskip::kMaxAxisExtent;
    EXPECT_NE(message({m, m, m}).find("too large"), std::string::npos);  // product would overflow 64 bits
}

TEST(Io, VolumeBasics) {
    const Volume z = Volume::zeros({3, 2, 2}, ScalarType::Int16, {1, 2, 3});
    EXPECT_EQ(z.byte_size(), 24u);
    EXPECT_EQ(z.value(2, 1, 1), 0.0);
    expect_spacing(z, {1, 2, 3});

    std::vector<std::byte> bytes(12 * 4);
    const float values[12] = {0, 1, 2, 3, 4, 5, 6, 7, 8, -9.5f, 10, 11};
    std::memcpy(bytes.data(), values, sizeof values);
    const Volume v({3, 2, 2}, ScalarType::Float32, bytes);
    EXPECT_EQ(v.value(0, 1, 1), -9.5);  // x + 3 * (y + 2 * z) = 9
    EXPECT_THROW(v.value(3, 0, 0), kdskip::Error);
    EXPECT_THROW(v.value(0, 0, -1), kdskip::Error);
    EXPECT_THROW(v.as<double>(), kdskip::Error);

    EXPECT_THROW(Volume({3, 2, 2}, ScalarType::Float32, std::vector<std::byte>(47)), kdskip::Error);
    EXPECT_THROW(Volume({0, 2, 2}, ScalarType::UInt8, {}), kdskip::Error);

    const Volume view = Volume::view(values, {12, 1, 1}, ScalarType::Float32);
    EXPECT_EQ(view.value(9, 0, 0), -9.5);
    EXPECT_EQ(view.data(), reinterpret_cast<const std::byte*>(values));
    EXPECT_THROW(Volume::view(nullptr, {1, 1, 1}, ScalarType::UInt8), kdskip::Error);
    EXPECT_THROW(Volume().value(0, 0, 0), kdskip::Error);
}

TEST(Io, ParseRawName) {
    auto r = kdskip::parse_raw_name("bonsai_hazeremoved_256x256x256_uint8.raw");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->dims, (Dims{256, 256, 256}));
    EXPECT_EQ(r->type, ScalarType::UInt8);
    r = kdskip::parse_raw_name("/some/dir/stent_ct_128x128x256_int16.raw.gz");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->dims, (Dims{128, 128, 256}));
    EXPECT_EQ(r->type, ScalarType::Int16);
    r = kdskip::parse_raw_name("hydrogen_64x32x16_float32.raw");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->dims, (Dims{64, 32, 16}));
    EXPECT_EQ(r->type, ScalarType::Float32);
    EXPECT_TRUE(kdskip::parse_raw_name("2x3x4_float64.raw"));
    EXPECT_FALSE(kdskip::parse_raw_name("bonsai.raw"));
    EXPECT_FALSE(kdskip::parse_raw_name("bonsai_256x256x256_uint8.dat"));
    EXPECT_FALSE(kdskip::parse_raw_name("bonsai_256x256_uint8.raw"));
    EXPECT_FALSE(kdskip::parse_raw_name("bonsai_256x256x256x2_uint8.raw"));
    EXPECT_FALSE(kdskip::parse_raw_name("bonsai_256x-1x256_uint8.raw"));
    EXPECT_FALSE(kdskip::parse_raw_name("bonsai_256xx256_uint8.raw"));
    EXPECT_FALSE(kdskip::parse_raw_name("bonsai_256x256x256_uint32.raw"));
    EXPECT_FALSE(kdskip::parse_raw_name("bonsai_99999999999999999999x1x1_uint8.raw"));
}

// ---------------------------------------------------------------- raw

TEST(Io, RawRoundTripEveryType) {
    TempDir tmp;
    for (ScalarType t : kAllTypes) {
        SCOPED_TRACE(std::string(kdskip::scalar_name(t)));
        const Volume v = sample(t);
        for (const char* ext : {".raw", ".raw.gz"}) {
            const fs::path p = tmp / ("rt_5x4x3_" + std::string(kdskip::scalar_name(t)) + ext);
            kdskip::save_raw(v, p);
            if (std::string(ext) == ".raw") {
                EXPECT_EQ(fs::file_size(p), v.byte_size());
            }
            EXPECT_EQ(file_bytes(kdskip::load_volume(p)), file_bytes(v));  // little-endian on disk
            expect_same(kdskip::load_volume(p), v);
        }
    }
}

TEST(Io, RawWithOptions) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Int16, {7, 3, 2});
    const fs::path bin = tmp / "data.bin";
    write_file(bin, file_bytes(v));
    expect_same(kdskip::load_volume(bin, {Dims{7, 3, 2}, ScalarType::Int16}), v);
    // gzip by the magic bytes, whatever the name
    const fs::path packed = tmp / "packed.dat";
    write_file(packed, gzip(file_bytes(v)));
    expect_same(kdskip::load_volume(packed, {Dims{7, 3, 2}, ScalarType::Int16}), v);
    write_file(tmp / "packed.gz", gzip(file_bytes(v)));
    expect_same(kdskip::load_volume(tmp / "packed.gz", {Dims{7, 3, 2}, ScalarType::Int16}), v);
    // options override the name, one at a time too
    const fs::path named = tmp / "wrong_1x1x1_int8.raw";
    write_file(named, file_bytes(v));
    expect_same(kdskip::load_volume(named, {Dims{7, 3, 2}, ScalarType::Int16}), v);
    const fs::path half = tmp / "half_7x3x2_uint8.raw";
    write_file(half, file_bytes(v));
    EXPECT_EQ(kdskip::load_volume(half, {std::nullopt, ScalarType::Int16}).type(), ScalarType::Int16);
    EXPECT_EQ(kdskip::load_volume(half, {Dims{7, 3, 4}, std::nullopt}).dims(), (Dims{7, 3, 4}));
}

TEST(Io, RawConcatenatedGzipMembers) {
    TempDir tmp;
    const Volume v = sample(ScalarType::UInt16, {8, 8, 8});
    const std::string bytes = file_bytes(v);
    const fs::path p = tmp / "multi_8x8x8_uint16.raw.gz";
    write_file(p, gzip(bytes.substr(0, 300)) + gzip(bytes.substr(300)));
    expect_same(kdskip::load_volume(p), v);
}

TEST(Io, RawPlainFileStartingWithGzipMagic) {
    TempDir tmp;
    const fs::path p = tmp / "magic_4x1x1_uint8.raw";
    write_file(p, std::string("\x1f\x8b\x08\x00", 4));
    const Volume v = kdskip::load_volume(p);
    EXPECT_EQ(v.value(0, 0, 0), 0x1f);
    EXPECT_EQ(v.value(1, 0, 0), 0x8b);
}

TEST(Io, RawBadInputs) {
    TempDir tmp;
    const fs::path missing = tmp / "missing_4x4x4_uint8.raw";
    EXPECT_IO_ERROR(kdskip::load_volume(missing), missing, "no such file");
    fs::create_directory(tmp / "dir_4x4x4_uint8.raw");
    EXPECT_IO_ERROR(kdskip::load_volume(tmp / "dir_4x4x4_uint8.raw"), tmp / "dir_4x4x4_uint8.raw", "directory");

    const fs::path shorter = tmp / "short_4x4x4_uint16.raw";
    write_file(shorter, std::string(100, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(shorter), shorter, "truncated");
    EXPECT_IO_ERROR(kdskip::load_volume(shorter), shorter, "file has 100 bytes, expected 128 for 4x4x4 uint16");
    const fs::path longer = tmp / "long_4x4x4_uint16.raw";
    write_file(longer, std::string(129, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(longer), longer, "longer than expected");
    EXPECT_IO_ERROR(kdskip::load_volume(longer), longer, "file has 129 bytes, expected 128");

    const fs::path anon = tmp / "volume.raw";
    write_file(anon, std::string(64, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(anon), anon, "cannot tell the dims and type");
    EXPECT_IO_ERROR(kdskip::load_volume(anon, {Dims{4, 4, 4}, std::nullopt}), anon, "cannot tell");
    EXPECT_IO_ERROR(kdskip::load_volume(tmp / "volume.raw", {std::nullopt, ScalarType::UInt8}), anon, "cannot tell");
    const fs::path other = tmp / "volume.dat";
    write_file(other, std::string(64, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(other), other, "unsupported volume format '.dat'; kdskip reads raw");

    const fs::path zero = tmp / "zero_0x4x4_uint8.raw";
    write_file(zero, "");
    EXPECT_IO_ERROR(kdskip::load_volume(zero), zero, "extent 0 on axis x");
    EXPECT_IO_ERROR(kdskip::load_volume(anon, {Dims{4, 0, 4}, ScalarType::UInt8}), anon, "extent 0 on axis y");
    const fs::path huge = tmp / "huge_99999999x99999999x99999999_uint8.raw";
    write_file(huge, std::string(64, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(huge), huge, "too large");
    const fs::path wide = tmp / "wide_2000000000x1x1_uint8.raw";
    write_file(wide, std::string(64, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(wide), wide, "too large");
    const fs::path overflow = tmp / "of_99999999999999999999x1x1_uint8.raw";
    write_file(overflow, std::string(64, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(overflow), overflow, "not XxYxZ whole numbers");
    // big but legal dims over a small file: refused before anything is allocated
    const fs::path big = tmp / "big_4096x4096x4096_float64.raw";
    write_file(big, std::string(64, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(big), big, claim_of_512_gib("truncated"));

    const fs::path type = tmp / "t_4x4x4_uint32.raw";
    write_file(type, std::string(256, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(type), type, "unknown scalar type 'uint32'");
    const fs::path dims = tmp / "d_4x4_uint8.raw";
    write_file(dims, std::string(16, 'a'));
    EXPECT_IO_ERROR(kdskip::load_volume(dims), dims, "not XxYxZ");
}

TEST(Io, RawBadGzip) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Int32, {16, 16, 4});
    const std::string packed = gzip(file_bytes(v));

    const fs::path cut = tmp / "cut_16x16x4_int32.raw.gz";
    write_file(cut, packed.substr(0, packed.size() / 2));
    EXPECT_IO_ERROR(kdskip::load_volume(cut), cut, "truncated");
    const fs::path no_trailer = tmp / "notrailer_16x16x4_int32.raw.gz";
    write_file(no_trailer, packed.substr(0, packed.size() - 4));
    EXPECT_IO_ERROR(kdskip::load_volume(no_trailer), no_trailer, "truncated");

    const fs::path longer = tmp / "long_16x16x3_int32.raw.gz";  // holds 16x16x4
    write_file(longer, packed);
    EXPECT_IO_ERROR(kdskip::load_volume(longer), longer, "longer than expected");
    const fs::path shorter = tmp / "short_16x16x5_int32.raw.gz";
    write_file(shorter, packed);
    EXPECT_IO_ERROR(kdskip::load_volume(shorter), shorter, "truncated");

    std::string corrupt = packed;
    corrupt[10] = '\xff';  // first deflate block: the reserved block type 3
    const fs::path broken = tmp / "broken_16x16x4_int32.raw.gz";
    write_file(broken, corrupt);
    EXPECT_IO_ERROR(kdskip::load_volume(broken), broken, "broken gzip data");
    corrupt = packed;
    corrupt[corrupt.size() - 8] = static_cast<char>(corrupt[corrupt.size() - 8] ^ 1);  // the CRC-32
    write_file(broken, corrupt);
    EXPECT_IO_ERROR(kdskip::load_volume(broken), broken, "broken gzip data");
    const fs::path garbage = tmp / "garbage_16x16x4_int32.raw.gz";
    write_file(garbage, std::string(500, 'x'));
    EXPECT_IO_ERROR(kdskip::load_volume(garbage), garbage, "broken gzip data");
    const fs::path junk = tmp / "junk_16x16x4_int32.raw.gz";
    write_file(junk, packed + "junk");
    EXPECT_IO_ERROR(kdskip::load_volume(junk), junk, "junk after the end");
    const fs::path empty = tmp / "empty_16x16x4_int32.raw.gz";
    write_file(empty, "");
    EXPECT_IO_ERROR(kdskip::load_volume(empty), empty, "truncated");

    // A tiny stream claiming 512 GiB: refused, or truncated with only what the stream holds allocated.
    const fs::path bomb = tmp / "bomb_4096x4096x4096_float64.raw.gz";
    write_file(bomb, packed);
    EXPECT_IO_ERROR(kdskip::load_volume(bomb), bomb, claim_of_512_gib("truncated gzip data"));
}

#ifdef __unix__
TEST(Io, RawFifoIsRefusedWithoutBlocking) {
    TempDir tmp;
    const fs::path fifo = tmp / "fifo_4x4x4_uint8.raw";
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    EXPECT_IO_ERROR(kdskip::load_volume(fifo), fifo, "not a regular file");
    EXPECT_IO_ERROR(kdskip::save_raw(sample(ScalarType::UInt8), fifo, true), fifo, "not a regular file");
}

TEST(Io, RawUnreadableFile) {
    TempDir tmp;
    const fs::path locked = tmp / "locked_4x4x4_uint8.raw";
    write_file(locked, std::string(64, 'a'));
    fs::permissions(locked, fs::perms::none);
    if (std::ifstream(locked).is_open()) GTEST_SKIP() << "running with privileges that ignore file permissions";
    EXPECT_IO_ERROR(kdskip::load_volume(locked), locked, "cannot open");
}
#endif

// ---------------------------------------------------------------- save_raw

TEST(Io, SaveRawRefusesToOverwriteAndReportsFailures) {
    TempDir tmp;
    const Volume a = sample(ScalarType::UInt8, {4, 4, 4});
    const Volume b = sample(ScalarType::UInt8, {4, 4, 4});
    const fs::path p = tmp / "v_4x4x4_uint8.raw";
    kdskip::save_raw(a, p);
    EXPECT_IO_ERROR(kdskip::save_raw(b, p), p, "already exists, not overwritten");
    EXPECT_NO_THROW(kdskip::save_raw(b, p, true));
    expect_same(kdskip::load_volume(p), b);

    const fs::path nodir = tmp / "no" / "such" / "dir_4x4x4_uint8.raw";
    EXPECT_IO_ERROR(kdskip::save_raw(a, nodir), nodir, "cannot create");
    EXPECT_FALSE(fs::exists(nodir));
    EXPECT_IO_ERROR(kdskip::save_raw(a, tmp.path(), true), tmp.path(), "is a directory");
    EXPECT_IO_ERROR(kdskip::save_raw(Volume(), tmp / "e.raw"), tmp / "e.raw", "empty");
}

// ---------------------------------------------------------------- NRRD

TEST(Io, NrrdAttachedRawBothEndians) {
    TempDir tmp;
    for (ScalarType t : kAllTypes) {
        for (bool big : {false, true}) {
            SCOPED_TRACE(std::string(kdskip::scalar_name(t)) + (big ? " big" : " little"));
            const Volume v = sample(t);
            const std::string type_name = t == ScalarType::Float32 ? "float"
                                          : t == ScalarType::Float64 ? "double"
                                                                     : std::string(kdskip::scalar_name(t));
            const fs::path p = tmp / "v.nrrd";
            write_file(p, nrrd_header(type_name, "5 4 3", "spacings: 0.5 1.25 -3\n\n", "raw", big ? "big" : "little") +
                              file_bytes(v, big));
            const Volume got = kdskip::load_volume(p);
            expect_same(got, v);
            expect_spacing(got, {0.5, 1.25, 3});
        }
    }
}

TEST(Io, NrrdAttachedGzip) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Float32, {9, 7, 5});
    const fs::path p = tmp / "v.nrrd";
    write_file(p, nrrd_header("float", "9 7 5", "\n", "gzip", "big") + gzip(file_bytes(v, true)));
    expect_same(kdskip::load_volume(p), v);
    write_file(p, nrrd_header("float", "9 7 5", "\n", "gz", "little") + gzip(file_bytes(v)));
    expect_same(kdskip::load_volume(p), v);
}

TEST(Io, NrrdDetached) {
    TempDir tmp;
    const Volume v = sample(ScalarType::UInt16, {6, 5, 4});
    fs::create_directory(tmp / "sub");
    write_file(tmp / "sub" / "v.raw", file_bytes(v, true));
    write_file(tmp / "sub" / "v.raw.gz", gzip(file_bytes(v)));

    // relative to the header's folder, not the working directory
    const fs::path h1 = tmp / "sub" / "a.nhdr";
    write_file(h1, nrrd_header("ushort", "6 5 4", "data file: v.raw\nspacings: 2 3 4\n", "raw", "big"));
    expect_same(kdskip::load_volume(h1), v);
    expect_spacing(kdskip::load_volume(h1), {2, 3, 4});

    const fs::path h2 = tmp / "b.nhdr";
    write_file(h2, nrrd_header("uint16", "6 5 4", "datafile: sub/v.raw.gz\n", "gzip"));
    expect_same(kdskip::load_volume(h2), v);

    const fs::path h3 = tmp / "c.nhdr";
    write_file(h3, nrrd_header("unsigned short int", "6 5 4", "data file: " + (tmp / "sub" / "v.raw").string() + "\n",
                               "raw", "big"));
    expect_same(kdskip::load_volume(h3), v);

    // a .nrrd may name a data file too
    const fs::path h4 = tmp / "sub" / "d.nrrd";
    write_file(h4, nrrd_header("uint16_t", "6 5 4", "data file: ./v.raw.gz\n\n", "gzip"));
    expect_same(kdskip::load_volume(h4), v);
}

TEST(Io, NrrdTypeAliases) {
    TempDir tmp;
    const std::pair<const char*, ScalarType> aliases[] = {
        {"uchar", ScalarType::UInt8},          {"unsigned char", ScalarType::UInt8},
        {"uint8", ScalarType::UInt8},          {"uint8_t", ScalarType::UInt8},
        {"signed char", ScalarType::Int8},     {"int8", ScalarType::Int8},
        {"int8_t", ScalarType::Int8},          {"short", ScalarType::Int16},
        {"short int", ScalarType::Int16},      {"signed short", ScalarType::Int16},
        {"signed short int", ScalarType::Int16}, {"int16", ScalarType::Int16},
        {"int16_t", ScalarType::Int16},        {"ushort", ScalarType::UInt16},
        {"unsigned short", ScalarType::UInt16}, {"unsigned short int", ScalarType::UInt16},
        {"uint16", ScalarType::UInt16},        {"uint16_t", ScalarType::UInt16},
        {"int", ScalarType::Int32},            {"signed int", ScalarType::Int32},
        {"int32", ScalarType::Int32},          {"int32_t", ScalarType::Int32},
        {"float", ScalarType::Float32},        {"double", ScalarType::Float64},
    };
    const fs::path p = tmp / "v.nrrd";
    for (const auto& [name, type] : aliases) {
        SCOPED_TRACE(name);
        const Volume v = sample(type, {2, 2, 2});
        write_file(p, nrrd_header(name, "2 2 2", "\n") + file_bytes(v));
        expect_same(kdskip::load_volume(p), v);
    }
}

TEST(Io, NrrdHeaderVariants) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Int16, {4, 3, 2});
    const fs::path p = tmp / "v.nrrd";

    // CRLF lines, comments, key:=value pairs, unknown fields, space directions
    write_file(p, std::string("NRRD0005\r\n# comment\r\ntype: int16\r\ndimension: 3\r\nsizes: 4 3 2\r\n") +
                      "endian: little\r\nencoding: raw\r\nspace: left-posterior-superior\r\n" +
                      "space directions: (0.5,0,0) (0,-2,0) (0,0,3)\r\nspace origin: (0,0,0)\r\n" +
                      "kinds: domain domain domain\r\nmodality:=CT\r\n\r\n" + file_bytes(v));
    expect_same(kdskip::load_volume(p), v);
    expect_spacing(kdskip::load_volume(p), {0.5, 2, 3});

    // 4-D with a first axis of size 1; nan and "none" for that axis
    write_file(p, "NRRD0004\ntype: short\ndimension: 4\nsizes: 1 4 3 2\nendian: little\nencoding: raw\n"
                  "spacings: nan 1.5 0 2\n\n" + file_bytes(v));
    const Volume four = kdskip::load_volume(p);
    EXPECT_EQ(four.dims(), (Dims{4, 3, 2}));
    expect_spacing(four, {1.5, 1, 2});
    write_file(p, "NRRD0004\ntype: short\ndimension: 4\nsizes: 1 4 3 2\nendian: little\nencoding: raw\n"
                  "space directions: none (2,0,0) (0,2,0) (0,0,2)\n\n" + file_bytes(v));
    expect_spacing(kdskip::load_volume(p), {2, 2, 2});

    // byte skip and line skip in a detached file; byte skip -1
    write_file(tmp / "data.bin", "two\nlines\nXYZ" + file_bytes(v));
    const fs::path h = tmp / "v.nhdr";
    write_file(h, nrrd_header("short", "4 3 2", "data file: data.bin\nline skip: 2\nbyte skip: 3\n"));
    expect_same(kdskip::load_volume(h), v);
    write_file(h, nrrd_header("short", "4 3 2", "data file: data.bin\nbyte skip: -1\n"));
    expect_same(kdskip::load_volume(h), v);
    write_file(tmp / "data.gz", gzip("XYZ" + file_bytes(v)));
    write_file(h, nrrd_header("short", "4 3 2", "data file: data.gz\nbyte skip: 3\n", "gzip"));
    expect_same(kdskip::load_volume(h), v);

    // uint8 needs no endian field; any file name with NRRD magic
    const Volume u = sample(ScalarType::UInt8, {4, 3, 2});
    const fs::path q = tmp / "volume.dat";
    write_file(q, "NRRD0001\ntype: uchar\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n\n" + file_bytes(u));
    expect_same(kdskip::load_volume(q), u);
}

TEST(Io, NrrdBadInputs) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Int16, {4, 3, 2});
    const std::string data = file_bytes(v);
    const fs::path p = tmp / "bad.nrrd";
    const auto expect_bad = [&](const std::string& contents, const std::string& word) {
        SCOPED_TRACE(word);
        write_file(p, contents);
        EXPECT_IO_ERROR(kdskip::load_volume(p), p, word);
    };
    expect_bad("", "empty file");
    expect_bad("NRRX0004\ntype: short\n\n" + data, "bad magic");
    expect_bad("P6\n", "bad magic");
    expect_bad("NRRD0004\ntype: short\ndimension: 3\nendian: little\nencoding: raw\n\n" + data, "no 'sizes' field");
    expect_bad("NRRD0004\ndimension: 3\nsizes: 4 3 2\nendian: little\nencoding: raw\n\n" + data, "no 'type' field");
    expect_bad("NRRD0004\ntype: short\nsizes: 4 3 2\nendian: little\nencoding: raw\n\n" + data, "no 'dimension'");
    expect_bad("NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nendian: little\n\n" + data, "no 'encoding'");
    expect_bad(nrrd_header("short", "4 three 2", "\n") + data, "not whole numbers");
    expect_bad(nrrd_header("short", "4 3", "\n") + data, "do not give 3 values");
    expect_bad(nrrd_header("short", "4 3 2 1", "\n") + data, "do not give 3 values");
    expect_bad(nrrd_header("short", "0 3 2", "\n") + data, "extent 0");
    expect_bad(nrrd_header("short", "99999999 99999999 99999999", "\n") + data, "too large");
    expect_bad(nrrd_header("short", "-4 3 2", "\n") + data, "extent -4");
    expect_bad("NRRD0004\ntype: short\ndimension: 2\nsizes: 4 6\nendian: little\nencoding: raw\n\n" + data,
               "dimension 2 is not supported");
    expect_bad("NRRD0004\ntype: short\ndimension: 4\nsizes: 2 4 3 2\nendian: little\nencoding: raw\n\n" + data,
               "4-D NRRD without kinds: say which axis is channel or time");
    expect_bad("NRRD0004\ntype: short\ndimension: three\nsizes: 4 3 2\nendian: little\nencoding: raw\n\n" + data,
               "is not a number");
    expect_bad(nrrd_header("short", "4 3 2", "\n", "ascii") + data, "unsupported NRRD encoding 'ascii'");
    expect_bad(nrrd_header("short", "4 3 2", "\n", "bzip2") + data, "unsupported NRRD encoding");
    expect_bad(nrrd_header("uint32", "4 3 2", "\n") + data, "unsupported NRRD type 'uint32'");
    expect_bad(nrrd_header("banana", "4 3 2", "\n") + data, "unsupported NRRD type");
    expect_bad(nrrd_header("short", "4 3 2", "\n", "raw", "middle") + data, "bad NRRD endian");
    expect_bad("NRRD0004\ntype: short\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n\n" + data, "no 'endian'");
    expect_bad(nrrd_header("short", "4 3 2", "spacings: 1 x 1\n\n") + data, "spacings");
    expect_bad(nrrd_header("short", "4 3 2", "spacings: 1 1\n\n") + data, "do not give 3 values");
    expect_bad(nrrd_header("short", "4 3 2", "space directions: (1,0,0) (0,1,0\n\n") + data, "space directions");
    expect_bad(nrrd_header("short", "4 3 2", "byte skip: 7\n\n") + data, "truncated");
    expect_bad(nrrd_header("short", "4 3 2", "byte skip: -2\n\n") + data, "byte skip");
    expect_bad(nrrd_header("short", "4 3 2", "byte skip: -1\n\n", "gzip") + gzip(data), "byte skip");
    expect_bad(nrrd_header("short", "4 3 2", "this line has no colon\n\n") + data, "malformed NRRD header line");
    expect_bad(nrrd_header("short", "4 3 2", "type: short\n\n") + data, "appears twice");
    expect_bad(nrrd_header("short", "4 3 2", ""), "truncated NRRD header");
    expect_bad(nrrd_header("short", "4 3 2", "\n") + data.substr(0, 20), "truncated");
    expect_bad(nrrd_header("short", "4 3 2", "\n") + data + "x", "longer than expected");
    expect_bad(nrrd_header("short", "4 3 2", "\n", "gzip") + gzip(data).substr(0, 20), "truncated");
    expect_bad(nrrd_header("short", "4 3 2", "\n", "gzip") + "not gzip at all", "broken gzip data");
    expect_bad(nrrd_header("short", "4 3 2", "\n", "gzip") + gzip(data + data), "longer than expected");
    expect_bad("NRRD0004\n" + std::string(2 << 20, 'a'), "longer than 1 MiB");
    expect_bad(nrrd_header("short", "4 3 2", "data file: slice%03d.raw 1 10 1\n"), "several files");
    expect_bad(nrrd_header("short", "4 3 2", "data file: LIST\n"), "several files");
    // the lines after "data file: LIST" are file names, not header fields
    expect_bad(nrrd_header("short", "4 3 2", "data file: LIST\nslice1.raw\nslice2.raw\n"), "several files");
    expect_bad(nrrd_header("short", "4 3 2", "datafile: LIST 2\nslice1.raw\n"), "several files");
    // spacings whose extents overflow (1e308 rendered an empty image)
    expect_bad(nrrd_header("short", "4 3 2", "spacings: 1e308 1e308 1e308\n\n") + data,
               "spacing 1e+308 on axis x is outside the supported range");
    expect_bad(nrrd_header("short", "4 3 2", "spacings: 1 1e-200 1\n\n") + data, "on axis y is outside");
    expect_bad(nrrd_header("short", "4 3 2", "space directions: (1e150,0,0) (0,1,0) (0,0,1)\n\n") + data,
               "outside the supported range");
    expect_bad(nrrd_header("short", "4 3 2", "space directions: (1e200,0,0) (0,1,0) (0,0,1)\n\n") + data,
               "spacing 1e+200 on axis x is outside");
    expect_bad(nrrd_header("short", "4 3 2", "spacings: 1 inf 1\n\n") + data, "spacing inf on axis y is not a positive finite number");
    expect_bad(nrrd_header("short", "4 3 2", "spacings: 1 1 1e309\n\n") + data, "spacings");  // not a double

    // a detached header whose data file is missing, or wrong
    const fs::path h = tmp / "bad.nhdr";
    write_file(h, nrrd_header("short", "4 3 2", "data file: nowhere.raw\n"));
    EXPECT_IO_ERROR(kdskip::load_volume(h), h, "nowhere.raw: no such file");
    write_file(h, nrrd_header("short", "4 3 2", "spacings: 1 1 1\n"));
    EXPECT_IO_ERROR(kdskip::load_volume(h), h, "no 'data file' field");
    write_file(tmp / "short.raw", data.substr(1));
    write_file(h, nrrd_header("short", "4 3 2", "data file: short.raw\n"));
    EXPECT_IO_ERROR(kdskip::load_volume(h), h, "data file");
    EXPECT_IO_ERROR(kdskip::load_volume(h), h, "truncated");
    write_file(h, nrrd_header("short", "4 3 2", "data file: short.raw\nline skip: 100\n"));
    EXPECT_IO_ERROR(kdskip::load_volume(h), h, "line skip");
    write_file(h, nrrd_header("short", "4 3 2", "data file: .\n"));
    EXPECT_IO_ERROR(kdskip::load_volume(h), h, "directory");
}

// ---------------------------------------------------------------- NIfTI

TEST(Io, NiftiEveryTypeBothByteOrders) {
    TempDir tmp;
    for (const auto& [type, code] : kNiftiCodes) {
        for (bool big : {false, true}) {
            SCOPED_TRACE(std::string(kdskip::scalar_name(type)) + (big ? " big" : " little"));
            const Volume v = sample(type);
            const NiftiHeader hdr({5, 4, 3}, code, bitpix(type), big, {0.5f, -2.0f, 3.0f});
            const fs::path p = tmp / "v.nii";
            write_file(p, hdr.file(file_bytes(v, big)));
            const Volume got = kdskip::load_volume(p);
            expect_same(got, v);
            expect_spacing(got, {0.5, 2, 3});
        }
    }
}

TEST(Io, NiftiGzipped) {
    TempDir tmp;
    for (bool big : {false, true}) {
        const Volume v = sample(ScalarType::UInt16, {6, 5, 4});
        const NiftiHeader hdr({6, 5, 4}, 512, 16, big, {1.5f, 1.5f, 2.0f});
        const fs::path p = tmp / "v.nii.gz";
        write_file(p, gzip(hdr.file(file_bytes(v, big))));
        const Volume got = kdskip::load_volume(p);
        expect_same(got, v);
        expect_spacing(got, {1.5, 1.5, 2});
    }
}

// A 4-D file is refused until --time picks a volume; then that one is read
// (tests/test_formats.cpp: every time step and component of 4-D and 5-D files).
TEST(Io, NiftiFourDimensionalNeedsATimeStep) {
    TempDir tmp;
    const Volume first = sample(ScalarType::Int16, {4, 3, 2});
    const std::string rest(2 * first.byte_size(), '\x7f');
    const NiftiHeader hdr({4, 3, 2, 3}, 4, 16, false);
    for (const char* name : {"v.nii", "v.nii.gz"}) {
        const std::string bytes = hdr.file(file_bytes(first) + rest);
        write_file(tmp / name, std::string(name).ends_with(".gz") ? gzip(bytes) : bytes);
        EXPECT_IO_ERROR(kdskip::load_volume(tmp / name), tmp / name, "NIfTI-1 with 3 time steps: pick one with --time T");
        kdskip::LoadOptions o;
        o.time = 0;
        expect_same(kdskip::load_volume(tmp / name, o), first);
    }
}

TEST(Io, NiftiOffsetsAndSpacingDefaults) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Float32, {3, 3, 3});
    // a larger vox_offset (extensions before the data), and spacings 0 / NaN / negative
    const NiftiHeader hdr({3, 3, 3}, 16, 32, true, {0.0f, std::numeric_limits<float>::quiet_NaN(), -0.25f}, 416);
    write_file(tmp / "v.nii", hdr.file(file_bytes(v, true), 416));
    const Volume got = kdskip::load_volume(tmp / "v.nii");
    expect_same(got, v);
    expect_spacing(got, {1, 1, 0.25});
    // vox_offset 348: the data right after the header, as some old writers did
    const NiftiHeader tight({3, 3, 3}, 16, 32, false, {1, 1, 1}, 348);
    write_file(tmp / "t.nii", tight.file(file_bytes(v), 348));
    expect_same(kdskip::load_volume(tmp / "t.nii"), v);
}

TEST(Io, NiftiBadInputs) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Int16, {4, 3, 2});
    const std::string data = file_bytes(v);
    const fs::path p = tmp / "bad.nii";
    const auto expect_bad = [&](const std::string& contents, const std::string& word) {
        SCOPED_TRACE(word);
        write_file(p, contents);
        EXPECT_IO_ERROR(kdskip::load_volume(p), p, word);
    };
    const NiftiHeader good({4, 3, 2}, 4, 16, false);
    const std::string ok = good.file(data);

    expect_bad("", "truncated");
    expect_bad(ok.substr(0, 100), "truncated: file has 100 bytes, expected 348 for the NIfTI-1 header");
    expect_bad(ok.substr(0, 360), "truncated");
    expect_bad(good.file(data.substr(0, data.size() - 1)), "truncated");
    {
        NiftiHeader h = good;
        h.put<std::int32_t>(0, 347);
        expect_bad(h.file(data), "sizeof_hdr is 347");
        h.put<std::int32_t>(0, 540);
        expect_bad(h.file(data), "NIfTI-2");
    }
    {
        NiftiHeader h = good;
        std::memcpy(h.bytes.data() + 344, "ni1\0", 4);
        expect_bad(h.file(data), "header/image pairs");
        std::memcpy(h.bytes.data() + 344, "abcd", 4);
        expect_bad(h.file(data), "bad NIfTI magic");
    }
    expect_bad(NiftiHeader({4, 3, 2, 1, 1, 1, 1, 1}, 4, 16, false).file(data), "dim[0] is 8");
    expect_bad(NiftiHeader({4, 3, 2, 1, 1, 2}, 4, 16, false).file(data), "dim[6] is 2");
    expect_bad(NiftiHeader({4, 3, 2, 1, 0}, 4, 16, false).file(data), "dim[5] is 0");
    expect_bad(NiftiHeader({4, 3}, 4, 16, false).file(data), "dim[0] is 2");
    expect_bad(NiftiHeader({4, 3, 2, 0}, 4, 16, false).file(data), "dim[4] is 0");
    expect_bad(NiftiHeader({4, 0, 2}, 4, 16, false).file(data), "extent 0 on axis y");
    expect_bad(NiftiHeader({4, -3, 2}, 4, 16, false).file(data), "extent -3");
    expect_bad(NiftiHeader({32767, 32767, 32767}, 64, 64, false).file(data), "too large");
    expect_bad(NiftiHeader({4, 3, 2}, 768, 32, false).file(data), "unsupported NIfTI datatype 768 (uint32)");
    expect_bad(NiftiHeader({4, 3, 2}, 128, 24, false).file(data), "unsupported NIfTI datatype 128");
    expect_bad(NiftiHeader({4, 3, 2}, 999, 16, false).file(data), "unsupported NIfTI datatype 999");
    expect_bad(NiftiHeader({4, 3, 2}, 4, 8, false).file(data), "bitpix 8");
    expect_bad(NiftiHeader({4, 3, 2}, 4, 16, false, {1, 1, 1}, 100).file(data), "vox_offset");
    expect_bad(NiftiHeader({4, 3, 2}, 4, 16, false, {1, 1, 1}, 352.5f).file(data), "vox_offset");
    expect_bad(NiftiHeader({4, 3, 2}, 4, 16, false, {1, 1, 1}, 1e30f).file(data), "vox_offset");
    expect_bad(NiftiHeader({4, 3, 2}, 4, 16, false, {1, 1, 1}, std::numeric_limits<float>::quiet_NaN()).file(data),
               "vox_offset");
    // vox_offset beyond the end of the file
    expect_bad(NiftiHeader({4, 3, 2}, 4, 16, false, {1, 1, 1}, 4096).file(data), "truncated");

    const fs::path gz = tmp / "bad.nii.gz";
    const std::string packed = gzip(ok);
    write_file(gz, packed.substr(0, packed.size() / 2));
    EXPECT_IO_ERROR(kdskip::load_volume(gz), gz, "truncated");
    write_file(gz, gzip(ok.substr(0, 200)));
    EXPECT_IO_ERROR(kdskip::load_volume(gz), gz, "expected 348 for the NIfTI-1 header");
    std::string corrupt = packed;
    corrupt[10] = '\xff';  // first deflate block: the reserved block type 3
    write_file(gz, corrupt);
    EXPECT_IO_ERROR(kdskip::load_volume(gz), gz, "broken gzip data");
    // a gzipped header claiming 32767^3 float64 (2^48 bytes): refused by check_dims
    write_file(gz, gzip(NiftiHeader({32767, 32767, 32767}, 64, 64, false).file(data)));
    EXPECT_IO_ERROR(kdskip::load_volume(gz), gz, "too large");
    // claiming 4096^3 float64 over a tiny stream: refused, or truncated, nothing big allocated
    write_file(gz, gzip(NiftiHeader({4096, 4096, 4096}, 64, 64, false).file(data)));
    EXPECT_IO_ERROR(kdskip::load_volume(gz), gz, claim_of_512_gib("truncated gzip data"));
}

// scl_slope / scl_inter: the values a NIfTI file means are raw * slope +
// inter (as nibabel reads them); slope 0, or 1 with inter 0, is no scaling.
TEST(Io, NiftiScalingIsApplied) {
    TempDir tmp;
    const Volume raw = sample(ScalarType::UInt8, {4, 3, 2});
    NiftiHeader hdr({4, 3, 2}, 2, 8, false);
    hdr.put<float>(112, 2.0f);     // scl_slope
    hdr.put<float>(116, 1000.0f);  // scl_inter
    for (bool gz : {false, true}) {
        const fs::path p = tmp / (gz ? "s.nii.gz" : "s.nii");
        write_file(p, gz ? gzip(hdr.file(file_bytes(raw))) : hdr.file(file_bytes(raw)));
        const Volume got = kdskip::load_volume(p);
        ASSERT_EQ(got.type(), ScalarType::Float32);
        ASSERT_EQ(got.dims(), raw.dims());
        for (std::int64_t z = 0; z < 2; ++z)
            for (std::int64_t y = 0; y < 3; ++y)
                for (std::int64_t x = 0; x < 4; ++x)
                    EXPECT_EQ(got.value(x, y, z), raw.value(x, y, z) * 2 + 1000) << x << "," << y << "," << z;
    }
    // Double arithmetic as nibabel's (the product and the sum each rounded),
    // then the nearest float32.
    const Volume i16 = sample(ScalarType::Int16, {5, 4, 3});
    NiftiHeader h16({5, 4, 3}, 4, 16, true);
    h16.put<float>(112, 0.1f);
    h16.put<float>(116, -3.3f);
    write_file(tmp / "i16.nii", h16.file(file_bytes(i16, true)));
    const Volume s16 = kdskip::load_volume(tmp / "i16.nii");
    ASSERT_EQ(s16.type(), ScalarType::Float32);
    for (std::int64_t i = 0; i < i16.voxel_count(); ++i) {
        const double product = double(i16.as<std::int16_t>()[i]) * double(0.1f);
        const float want = float(product + double(-3.3f));
        EXPECT_EQ(s16.as<float>()[i], want) << "voxel " << i;
    }
    // int32 and float64 data become float64 (float32 would round their raw values).
    for (auto [type, code] : {std::pair{ScalarType::Int32, std::int16_t(8)}, std::pair{ScalarType::Float64, std::int16_t(64)}}) {
        const Volume v = sample(type, {3, 2, 2});
        NiftiHeader h({3, 2, 2}, code, bitpix(type), false);
        h.put<float>(112, 0.5f);
        h.put<float>(116, 7.0f);
        write_file(tmp / "w.nii", h.file(file_bytes(v)));
        const Volume got = kdskip::load_volume(tmp / "w.nii");
        ASSERT_EQ(got.type(), ScalarType::Float64) << scalar_name(type);
        for (std::int64_t i = 0; i < v.voxel_count(); ++i)
            EXPECT_EQ(got.as<double>()[i], v.value(i % 3, (i / 3) % 2, i / 6) * 0.5 + 7.0) << scalar_name(type);
    }
    // A uint16 slope so large that float32 would overflow: float64.
    NiftiHeader huge({4, 3, 2}, 512, 16, false);
    huge.put<float>(112, 1e35f);
    const Volume u16 = sample(ScalarType::UInt16, {4, 3, 2});
    write_file(tmp / "huge.nii", huge.file(file_bytes(u16)));
    const Volume wide = kdskip::load_volume(tmp / "huge.nii");
    EXPECT_EQ(wide.type(), ScalarType::Float64);
    EXPECT_EQ(wide.value(3, 2, 1), 65535.0 * double(1e35f));
    // No scaling: slope 0 (NIfTI's "unscaled"), NaN, or 1 with inter 0.
    for (float slope : {0.0f, std::numeric_limits<float>::quiet_NaN(), 1.0f}) {
        NiftiHeader h({4, 3, 2}, 4, 16, false);
        h.put<float>(112, slope);
        if (slope == 0) h.put<float>(116, 50.0f);  // ignored with slope 0
        const Volume v = sample(ScalarType::Int16, {4, 3, 2});
        write_file(tmp / "plain.nii", h.file(file_bytes(v)));
        expect_same(kdskip::load_volume(tmp / "plain.nii"), v);
    }
    // slope 1 with an intercept alone is a scaling too
    NiftiHeader shift({4, 3, 2}, 2, 8, false);
    shift.put<float>(116, -0.5f);
    write_file(tmp / "shift.nii", shift.file(file_bytes(raw)));
    EXPECT_EQ(kdskip::load_volume(tmp / "shift.nii").value(1, 0, 0), raw.value(1, 0, 0) - 0.5);
    // a valid slope with a non-finite intercept is refused, as nibabel does
    NiftiHeader bad({4, 3, 2}, 2, 8, false);
    bad.put<float>(112, 2.0f);
    bad.put<float>(116, std::numeric_limits<float>::infinity());
    write_file(tmp / "bad.nii", bad.file(file_bytes(raw)));
    EXPECT_IO_ERROR(kdskip::load_volume(tmp / "bad.nii"), tmp / "bad.nii", "non-finite scl_inter");
}

// A .nii.gz cut before its gzip trailer (CRC and length) is refused, as a
// .raw.gz is, even though all the voxels are there; a 4-D file is checked
// to the end of its stream too.
TEST(Io, NiftiGzipWithoutTrailerIsRefused) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Int16, {4, 3, 2});
    kdskip::LoadOptions first;
    first.time = 0;  // (of a 4-D file, the first volume)
    for (int volumes : {1, 3}) {
        SCOPED_TRACE(volumes);
        const NiftiHeader hdr({4, 3, 2, std::int16_t(volumes)}, 4, 16, false);
        std::string data;
        for (int i = 0; i < volumes; ++i) data += file_bytes(v);
        const std::string packed = gzip(hdr.file(data));
        const fs::path p = tmp / "cut.nii.gz";
        write_file(p, packed.substr(0, packed.size() - 8));  // the whole trailer
        EXPECT_IO_ERROR(kdskip::load_volume(p, first), p, "truncated gzip data");
        write_file(p, packed.substr(0, packed.size() - 1));
        EXPECT_IO_ERROR(kdskip::load_volume(p, first), p, "truncated gzip data");
        std::string bad_crc = packed;
        bad_crc[bad_crc.size() - 8] ^= 1;
        write_file(p, bad_crc);
        EXPECT_IO_ERROR(kdskip::load_volume(p, first), p, "broken gzip data");
        write_file(p, packed);
        expect_same(kdskip::load_volume(p, first), v);
    }
}

// ---------------------------------------------------------------- real data

TEST(Io, RealDataLoadsWithTheDimsOfItsName) {
    const fs::path folder = kdskip::testing::shared_data();
    KDSKIP_NEED_DATA(folder);
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(folder))
        if (entry.path().extension() == ".raw") files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) KDSKIP_SKIP_NO_DATA("no .raw files in " << folder);
    for (const fs::path& f : files) {
        SCOPED_TRACE(f.string());
        const auto named = kdskip::parse_raw_name(f.filename().string());
        ASSERT_TRUE(named) << "real data file name does not parse";
        const Volume v = kdskip::load_volume(f);
        EXPECT_EQ(v.dims(), named->dims);
        EXPECT_EQ(v.type(), named->type);
        EXPECT_EQ(v.byte_size(), fs::file_size(f));
        expect_spacing(v, {1, 1, 1});
    }
}

TEST(Io, RealDataGzipRoundTrip) {
    const fs::path file = kdskip::testing::shared_data() / "headsq_ct_64x64x93_int16.raw";
    KDSKIP_NEED_DATA(file);
    TempDir tmp;
    const Volume v = kdskip::load_volume(file);
    const fs::path packed = tmp / "headsq_ct_64x64x93_int16.raw.gz";
    kdskip::save_raw(v, packed);
    EXPECT_LT(fs::file_size(packed), v.byte_size());
    expect_same(kdskip::load_volume(packed), v);
    // the same voxels as a gzip NRRD and a big-endian NIfTI
    const fs::path nrrd = tmp / "headsq.nrrd";
    write_file(nrrd, nrrd_header("short", "64 64 93", "\n", "gzip", "big") + gzip(file_bytes(v, true)));
    expect_same(kdskip::load_volume(nrrd), v);
    const fs::path nii = tmp / "headsq.nii.gz";
    write_file(nii, gzip(NiftiHeader({64, 64, 93}, 4, 16, true).file(file_bytes(v, true))));
    expect_same(kdskip::load_volume(nii), v);
}

// ---------------------------------------------------------------- robustness

// Every single-byte corruption and every truncation of small NRRD and NIfTI
// files (plain and gzip) must either load or throw kdskip::Error: never crash,
// hang or allocate wildly (the sanitizer build checks the first and the last).
TEST(Io, CorruptedFilesLoadOrThrowError) {
    TempDir tmp;
    const Volume v = sample(ScalarType::Int16, {4, 3, 2});
    const std::string nrrd = nrrd_header("short", "4 3 2", "spacings: 1 2 3\n\n") + file_bytes(v);
    const std::string nii = NiftiHeader({4, 3, 2}, 4, 16, false).file(file_bytes(v));
    const std::pair<std::string, std::string> files[] = {
        {"v.nrrd", nrrd}, {"g.nrrd", nrrd_header("short", "4 3 2", "\n", "gzip") + gzip(file_bytes(v))},
        {"v.nii", nii},   {"v.nii.gz", gzip(nii)},
        {"v_4x3x2_int16.raw.gz", gzip(file_bytes(v))}};
    int loaded = 0, refused = 0;
    for (const auto& [name, good] : files) {
        const fs::path p = tmp / name;
        const auto attempt = [&](const std::string& contents) {
            write_file(p, contents);
            try {
                kdskip::load_volume(p);
                ++loaded;
            } catch (const kdskip::Error& e) {
                ++refused;
                const std::string msg = e.what();
                if (msg.rfind(p.string() + ": ", 0) != 0 || msg.find('\n') != std::string::npos)
                    ADD_FAILURE() << name << ": bad message: " << msg;
            }
        };
        for (std::size_t i = 0; i < good.size(); ++i) {
            for (unsigned char b : {0x00, 0x7f, 0xff, 0x0a}) {
                std::string bad = good;
                bad[i] = static_cast<char>(b);
                attempt(bad);
            }
            attempt(good.substr(0, i));
        }
    }
    EXPECT_GT(loaded, 0);
    EXPECT_GT(refused, 0);
}
