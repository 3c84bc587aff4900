// SPDX-License-Identifier: Apache-2.0
// Issue 25: what a file declares never becomes memory unchecked. Every reader
// takes a file of a few hundred bytes that declares a volume of gigabytes
// (or a tile, a zlib block, an extent that wraps) and refuses it with one
// error line while the process's peak memory stays within --max-memory; the
// .vti zlib header whose block size wrapped 64 bits (a heap overflow) is
// refused; and the smaller inputs of the same hostile review.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <tiffio.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "kdskip/error.hpp"
#include "kdskip/io.hpp"
#include "test_util.hpp"

extern char** environ;

namespace kdskip {
namespace {

namespace fs = std::filesystem;
using testing::base64;
using testing::CliRun;
using testing::run_cli;

// --- files built byte by byte ------------------------------------------------

std::string le16(std::uint16_t v) { return {char(v & 0xff), char(v >> 8)}; }
std::string le32(std::uint32_t v) { return le16(std::uint16_t(v & 0xffff)) + le16(std::uint16_t(v >> 16)); }
std::string le64(std::uint64_t v) { return le32(std::uint32_t(v)) + le32(std::uint32_t(v >> 32)); }

// `in` as one zlib stream (a .vti block, a TIFF Deflate strip).
std::string zlib(const std::string& in) {
    uLongf n = compressBound(in.size());
    std::string out(n, '\0');
    EXPECT_EQ(compress2(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(in.data()), in.size(), 6),
              Z_OK);
    out.resize(n);
    return out;
}

// A classic little-endian TIFF of one 8-bit greyscale page whose one strip
// (tile_w == 0) or one tile is `data`: exactly the tags its header claims,
// whatever they claim.
std::string tiny_tiff(std::uint32_t width, std::uint32_t height, std::uint16_t compression, const std::string& data,
                      std::uint32_t tile_w = 0, std::uint32_t tile_h = 0) {
    struct Tag {
        std::uint16_t tag, type;  // 3 SHORT, 4 LONG
        std::uint32_t value;
    };
    std::vector<Tag> tags = {{256, 4, width}, {257, 4, height}, {258, 3, 8}, {259, 3, compression}, {262, 3, 1}};
    const std::uint32_t data_at = 8 + 2 + 12 * (tile_w ? 10 : 9) + 4;
    if (tile_w) {
        tags.insert(tags.end(), {{277, 3, 1}, {322, 4, tile_w}, {323, 4, tile_h}, {324, 4, data_at},
                                 {325, 4, std::uint32_t(data.size())}});
    } else {
        tags.insert(tags.end(), {{273, 4, data_at}, {277, 3, 1}, {278, 4, height}, {279, 4, std::uint32_t(data.size())}});
    }
    std::string out = "II*" + std::string(1, '\0') + le32(8) + le16(std::uint16_t(tags.size()));
    for (const Tag& t : tags) out += le16(t.tag) + le16(t.type) + le32(1) + (t.type == 3 ? le16(std::uint16_t(t.value)) + le16(0) : le32(t.value));
    out += le32(0);
    EXPECT_EQ(out.size(), data_at);
    return out + data;
}

// A .vti file with one UInt8 point-data array: appended raw bytes
// (`format` "appended") or inline text ("binary": base64, "ascii"), the
// header words in UInt64 (vtkZLibDataCompressor's when `zlib`).
std::string tiny_vti(const std::string& extent, const std::string& format, const std::string& payload, bool zlib_header,
                     const std::string& spacing = "1 1 1") {
    std::string xml = "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                      "header_type=\"UInt64\"" +
                      std::string(zlib_header ? " compressor=\"vtkZLibDataCompressor\"" : "") +
                      ">\n<ImageData WholeExtent=\"" + extent + "\" Origin=\"0 0 0\" Spacing=\"" + spacing +
                      "\">\n<Piece Extent=\"" + extent + "\">\n<PointData Scalars=\"v\">\n<DataArray type=\"UInt8\" Name=\"v\" format=\"" +
                      format + "\"";
    if (format == "appended")
        return xml + " offset=\"0\"/>\n</PointData>\n</Piece>\n</ImageData>\n<AppendedData encoding=\"raw\">\n_" + payload +
               "\n</AppendedData>\n</VTKFile>\n";
    return xml + ">\n" + payload + "\n</DataArray>\n</PointData>\n</Piece>\n</ImageData>\n</VTKFile>\n";
}

// A NIfTI-1 header (little-endian, uint8) of these dims, then `data`.
std::string tiny_nifti(const Dims& d, const std::string& data, float vox_offset = 352) {
    std::string h(352, '\0');
    const auto put = [&](std::size_t off, const std::string& bytes) { h.replace(off, bytes.size(), bytes); };
    put(0, le32(348));
    put(40, le16(3));
    for (int a = 0; a < 3; ++a) put(42 + 2 * a, le16(std::uint16_t(d[a])));
    put(70, le16(2));  // uint8
    put(72, le16(8));
    std::uint32_t one, offset;
    const float f1 = 1.0f;
    std::memcpy(&one, &f1, 4);
    std::memcpy(&offset, &vox_offset, 4);
    for (int a = 0; a < 4; ++a) put(76 + 4 * a, le32(one));
    put(108, le32(offset));
    put(344, std::string("n+1\0", 4));
    return h + data;
}

// --- the CLI's peak memory ---------------------------------------------------

struct PeakRun {
    int status = -1;
    std::string err;
    long peak_kib = 0;  // the process's peak resident set
};

// Runs the CLI with `args` (no shell) and measures its peak RSS (wait4).
PeakRun run_cli_peak(const std::vector<std::string>& args) {
    const fs::path err_path = fs::temp_directory_path() / ("kdskip_peak_err_" + std::to_string(::getpid()));
    std::vector<std::string> all = {KDSKIP_CLI_PATH};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&files, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&files, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    PeakRun r;
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&files);
    EXPECT_EQ(rc, 0) << "cannot start " << argv[0];
    if (rc != 0) return r;
    int status = 0;
    struct rusage usage {};
    EXPECT_EQ(::wait4(pid, &status, 0, &usage), pid);
    r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.peak_kib = usage.ru_maxrss;
    std::ifstream e(err_path);
    r.err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
    fs::remove(err_path);
    return r;
}

class DeclaredSizes : public testing::TempDirTest {
protected:
    // A refusal: exit 2, one "kdskip: error:" line naming the file and holding `word`.
    static void expect_one_line(const PeakRun& r, const std::string& path, const std::string& word) {
        EXPECT_EQ(r.status, 2) << r.err;
        EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(word), std::string::npos) << "lacks '" << word << "': " << r.err;
    }
};

// Issue 25 item 1, the 400-byte reproducer: (blocks - 1) * block wrapped to a
// small total, so the blocks "added up" to the array's 192 bytes and
// uncompress wrote 2^63-byte blocks into it.
TEST_F(DeclaredSizes, VtiZlibBlockSizeThatWrapsIsRefused) {
    const std::string block = zlib(std::string(256, '\0'));  // longer than the whole array: the old code wrote past it
    const std::uint64_t n = block.size();
    const std::string header = le64(3) + le64(std::uint64_t{1} << 63) + le64(192) + le64(n) + le64(n) + le64(n);
    const std::string bytes = tiny_vti("0 7 0 5 0 3", "appended", header + block + block + block, true);
    EXPECT_LT(bytes.size(), 700u);
    const std::string path = write("wrap.vti", bytes);
    try {
        (void)load_volume(path);
        ADD_FAILURE() << "loaded";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::Format);
        EXPECT_NE(std::string(e.what()).find("bad zlib block header: 3 blocks of 9223372036854775808 bytes"),
                  std::string::npos) << e.what();
    }
    // The same through base64 (inline binary), and the block size that
    // makes the total wrap to exactly the size with a last block of 0.
    const std::string wrap_exact = le64(3) + le64(std::uint64_t{1} << 63) + le64(0) + le64(n) + le64(n) + le64(n);
    for (const std::string& h : {header, wrap_exact}) {
        const std::string inline_path = write("wrap_inline.vti", tiny_vti("0 7 0 5 0 3", "binary", base64(h) + base64(block + block + block), true));
        expect_one_line(run_cli_peak({"info", inline_path}), inline_path, "bad zlib block header");
    }
    expect_one_line(run_cli_peak({"info", path}), path, "bad zlib block header");
}

// Item 8: an extent of the whole int64 range is refused without overflow
// (UBSan would report one) and without a wrapped "dims 0x1x1".
TEST_F(DeclaredSizes, VtiExtentOfTheWholeInt64RangeIsRefused) {
    const std::string path = write("ext.vti", tiny_vti("-9223372036854775808 9223372036854775807 0 0 0 0", "appended",
                                                       le64(1) + "x", false));
    const PeakRun r = run_cli_peak({"info", path});
    expect_one_line(r, path, "bad WholeExtent");
    EXPECT_EQ(r.err.find("0x1x1"), std::string::npos) << r.err;
    const std::string big = write("big_ext.vti", tiny_vti("0 9223372036854775806 0 0 0 0", "appended", le64(1) + "x", false));
    expect_one_line(run_cli_peak({"info", big}), big, "voxels on axis x (limit");
}

// Every reader, each with a file of at most a few hundred bytes declaring a
// volume of gigabytes: refused in one line, under --max-memory and without
// it, while the process's peak memory stays within the limit (beyond what
// the CLI takes to read a tiny valid file).
TEST_F(DeclaredSizes, EveryReaderStaysWithinTheMemoryLimit) {
    const std::string tiny = zlib(std::string(16, '\0'));
    const std::string nrrd = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3000 1000 1000\n";
    const std::string vti_extent = "0 2999 0 999 0 999";  // 3e9 voxels
    const std::uint64_t half = 1500000000;
    const std::string zlib_blocks = le64(2) + le64(half) + le64(0) + le64(tiny.size()) + le64(tiny.size()) + tiny + tiny;
    write("claim.raw", "0123456789");
    const std::vector<std::pair<std::string, std::string>> files = {
        {"claim_3000x1000x1000_uint8.raw", "0123456789"},
        {"claim_3000x1000x1000_uint8.raw.gz", testing::gzip("tiny")},
        {"claim_raw.nrrd", nrrd + "encoding: raw\n\n0123456789"},
        {"claim_gzip.nrrd", nrrd + "encoding: gzip\n\n" + testing::gzip("tiny")},
        {"claim.nhdr", nrrd + "encoding: raw\ndata file: claim.raw\n"},
        {"claim.nii", tiny_nifti({3000, 1000, 1000}, "0123456789")},
        {"claim.nii.gz", testing::gzip(tiny_nifti({3000, 1000, 1000}, "0123456789"))},
        {"claim_strip.tif", tiny_tiff(60000, 60000, 1, std::string(16, '\0'))},           // 3.6 GB uncompressed
        {"claim_deflate.tif", tiny_tiff(60000, 60000, 8, tiny)},                          // 3.6 GB from Deflate
        {"claim_packbits.tif", tiny_tiff(60000, 60000, 32773, std::string(16, '\0'))},   // PackBits
        {"claim_lzw.tif", tiny_tiff(60000, 60000, 5, std::string(16, '\0'))},             // LZW
        {"claim_tile.tif", tiny_tiff(16, 16, 1, std::string(16, '\0'), 65536, 32768)},   // a 2 GiB tile
        {"claim_raw.vti", tiny_vti(vti_extent, "appended", le64(3000000000) + "0123456789", false)},
        {"claim_zlib.vti", tiny_vti(vti_extent, "appended", zlib_blocks, true)},
        {"claim_base64.vti", tiny_vti(vti_extent, "binary", base64(le64(3000000000) + "0123456789"), false)},
        {"claim_base64_zlib.vti", tiny_vti(vti_extent, "binary", base64(zlib_blocks.substr(0, 40)) + base64(tiny + tiny), true)},
        {"claim_ascii.vti", tiny_vti(vti_extent, "ascii", "1 2 3 4", false)},
    };
    const std::string ok = blobs({16, 16, 16}, 2, 1);
    const PeakRun baseline = run_cli_peak({"info", ok});
    ASSERT_EQ(baseline.status, 0) << baseline.err;
    constexpr long kLimitKib = 64 * 1024;
    for (const auto& [name, bytes] : files) {
        SCOPED_TRACE(name);
        EXPECT_LT(bytes.size(), 1024u);
        const std::string path = write(name, bytes);
        const PeakRun limited = run_cli_peak({"info", path, "--max-memory", "64M"});
        expect_one_line(limited, path, "");
        EXPECT_TRUE(limited.err.find("memory limit of 64.0 MiB") != std::string::npos ||
                    limited.err.find("truncated") != std::string::npos)
            << limited.err;
        EXPECT_LT(limited.peak_kib, baseline.peak_kib + kLimitKib) << "baseline " << baseline.peak_kib << " KiB";
        // Without a limit (the memory available): what the few bytes cannot
        // hold is refused before it is allocated, whatever the machine has.
        const PeakRun unlimited = run_cli_peak({"info", path});
        expect_one_line(unlimited, path, "");
        EXPECT_EQ(unlimited.err.find("out of memory"), std::string::npos) << unlimited.err;
        EXPECT_LT(unlimited.peak_kib, baseline.peak_kib + kLimitKib) << unlimited.err;
    }
}

// The checks refuse only what cannot be: real files of every compression
// that declare what they hold still load (a page of zeros inflates 1000x).
TEST_F(DeclaredSizes, HighlyCompressedFilesStillLoad) {
    const std::string zeros(512 * 512, '\0');
    for (const std::uint16_t compression : {std::uint16_t{8}, std::uint16_t{32946}}) {
        const std::string path = write("zeros" + std::to_string(compression) + ".tif", tiny_tiff(512, 512, compression, zlib(zeros)));
        const Volume v = load_volume(path);
        EXPECT_EQ(v.dims(), (Dims{512, 512, 1}));
    }
    const std::string z = zlib(zeros);
    const std::string path = write("zeros.vti", tiny_vti("0 511 0 511 0 0", "appended",
                                                         le64(1) + le64(zeros.size()) + le64(0) + le64(z.size()) + z, true));
    EXPECT_EQ(load_volume(path).dims(), (Dims{512, 512, 1}));
    const std::string nii = write("zeros.nii.gz", testing::gzip(tiny_nifti({512, 512, 1}, zeros)));
    EXPECT_EQ(load_volume(nii).dims(), (Dims{512, 512, 1}));
}

// Item 9: spacings beyond [1e-100, 1e100] are refused by every reader that
// reads one, as NRRD's are (and as the renderer would refuse them later).
TEST_F(DeclaredSizes, SpacingIsRangeCheckedByEveryReader) {
    const std::string vti = write("s.vti", tiny_vti("0 1 0 1 0 1", "appended", le64(8) + "01234567", false, "1e308 1 1"));
    expect_one_line(run_cli_peak({"info", vti}), vti, "spacing 1e+308 on axis x is outside the supported range");
    const std::string small = write("t.vti", tiny_vti("0 1 0 1 0 1", "appended", le64(8) + "01234567", false, "1 1e-300 1"));
    expect_one_line(run_cli_peak({"info", small}), small, "on axis y is outside the supported range");
    // ImageJ's z spacing in a TIFF's description (libtiff writes it).
    const std::string tif_path = (dir_ / "s.tif").string();
    TIFF* tif = TIFFOpen(tif_path.c_str(), "w");
    ASSERT_NE(tif, nullptr);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, 2u);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, 2u);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 8);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, "ImageJ=1.11a\nspacing=1e308\n");
    unsigned char row[2] = {1, 2};
    for (std::uint32_t y = 0; y < 2; ++y) ASSERT_EQ(TIFFWriteScanline(tif, row, y, 0), 1);
    TIFFClose(tif);
    expect_one_line(run_cli_peak({"info", tif_path}), tif_path, "spacing 1e+308 on axis z");
}

// Item 7: numbers in NIfTI errors as the shortest text that reads back,
// never std::to_string's "1000000015047466219876688855040.000000".
TEST_F(DeclaredSizes, NiftiErrorsShowNumbersReadably) {
    const std::string path = write("off.nii", tiny_nifti({2, 2, 2}, "01234567", 1e30f));
    const PeakRun r = run_cli_peak({"info", path});
    expect_one_line(r, path, "vox_offset 1.0000000150474662e+30 (need a whole number >= 348)");
    EXPECT_EQ(r.err.find("1000000015047466219876688855040"), std::string::npos) << r.err;
}

// Item 4: resample checks its output (with its input) against --max-memory
// and the machine before any work, naming the file and the size.
TEST_F(DeclaredSizes, ResampleChecksItsOutputAgainstTheLimit) {
    const std::string in = blobs({16, 16, 16}, 2, 1);
    const std::string out = (dir_ / "big_2048x2048x1024_uint8.raw").string();
    const PeakRun r = run_cli_peak({"resample", in, out, "--dims", "2048,2048,1024", "--max-memory", "1G"});
    expect_one_line(r, out, "resampling to 2048x2048x1024 uint8 (the input and the output) needs 4.0 GiB, more than the memory limit of 1.0 GiB");
    EXPECT_LT(r.peak_kib, 256 * 1024);
    EXPECT_FALSE(fs::exists(out));
    const std::string huge = (dir_ / "huge_4096x4096x4096_uint8.raw").string();
    const PeakRun h = run_cli_peak({"resample", in, huge, "--dims", "4096,4096,4096"});
    expect_one_line(h, huge, "needs 64.0 GiB, more than");
}

// Item 4: a chart's canvas no longer grows with its texts (a 1 MB title
// took 20.8 GB); too many bars for one canvas are refused in one line.
TEST_F(DeclaredSizes, ChartCanvasIsBounded) {
    const std::string title(1 << 20, 'T');
    const std::string spec = write("c.json", "{\"title\": \"" + title + "\", \"series\": [\"a\"], \"groups\": [{\"label\": \"g\", "
                                             "\"bars\": [{\"label\": \"b\", \"segments\": [1]}]}]}");
    const PeakRun r = run_cli_peak({"chart", spec, "--out", (dir_ / "c.png").string()});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_LT(r.peak_kib, 256 * 1024);
    std::string groups;
    for (int i = 0; i < 3000; ++i)
        groups += std::string(i ? "," : "") + "{\"label\": \"g\", \"bars\": [{\"label\": \"b\", \"segments\": [1]}]}";
    const std::string wide = write("w.json", "{\"title\": \"t\", \"series\": [\"a\"], \"groups\": [" + groups + "]}");
    const CliRun w = run_cli("chart " + wide + " --out " + (dir_ / "w.png").string());
    EXPECT_EQ(w.status, 2) << w.err;
    EXPECT_NE(w.err.find("3000 groups of bars and 1 series need"), std::string::npos) << w.err;
    EXPECT_EQ(std::count(w.err.begin(), w.err.end(), '\n'), 1) << w.err;
}

// Item 11: a NUL inside a name read from a file no longer cuts the error.
TEST_F(DeclaredSizes, NulInAPresetNameKeepsTheWholeLine) {
    const std::string tf = write("nul.json", "[{\"Name\": \"a\\u0000b\", \"RGBPoints\": [0, 1, 1, 1]}]");
    const CliRun r = run_cli("build " + blobs({8, 8, 8}, 1, 1) + " --tf " + tf);
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("preset \"a\\x00b\" has no opacity \"Points\"; presets in"), std::string::npos) << r.err;
    EXPECT_EQ(std::string(Error(std::string("x\0y", 3)).what()), "x\\x00y");
}

// Item 12: empty values, hex and denormal numbers, ranges that overflow.
TEST_F(DeclaredSizes, OptionValuesAreReadAlike) {
    const std::string v = blobs({16, 16, 16}, 2, 1);
    const std::string tf = write("tf.json", "[{\"Name\": \"t\", \"Points\": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}]");
    for (const std::string& args : {"build " + v + " --alpha-range 1:255 --save ''", "info " + v + " --max-memory ''",
                                    "build " + v + " --tf ''", "render " + v + " --alpha-range 1:255 --out ''"}) {
        const CliRun r = run_cli(args);
        EXPECT_EQ(r.status, 2) << args;
        EXPECT_NE(r.err.find("an empty value"), std::string::npos) << args << ": " << r.err;
    }
    const CliRun hex = run_cli("build " + v + " --tf " + tf + " --tf-range 0x10:0x20");
    EXPECT_EQ(hex.status, 2);
    EXPECT_NE(hex.err.find("--tf-range: expected data, preset, auto or LO:HI"), std::string::npos) << hex.err;
    const CliRun denormal = run_cli("build " + v + " --tf " + tf + " --tf-range 1e-320:2e-320");
    EXPECT_EQ(denormal.status, 0) << denormal.err;  // tiny, but numbers: as --alpha-range reads them
    const CliRun wide = run_cli("build " + v + " --tf " + tf + " --tf-range -1e308:1e308");
    EXPECT_EQ(wide.status, 2);
    EXPECT_EQ(wide.err.rfind("kdskip: error: --tf-range: ", 0), 0u) << wide.err;
}

}  // namespace
}  // namespace kdskip
