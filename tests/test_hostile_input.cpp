// SPDX-License-Identifier: Apache-2.0
// Issue 12's hostile inputs, end to end through the CLI: each is either read
// correctly or refused with one `kdskip: error:` line and exit status 2.
// (The library-level tests of each fix are in test_io.cpp,
// test_transfer_function.cpp and test_builders.cpp.)
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "kdskip/error.hpp"
#include "kdskip/io.hpp"
#include "kdskip/render.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

using testing::CliRun;
using testing::run_cli;

class HostileInput : public testing::TempDirTest {
protected:
    // Exit status 2, nothing on stdout, one "kdskip: error: " line holding `word`.
    static void expect_refused(const std::string& args, const std::string& word) {
        SCOPED_TRACE(args);
        const CliRun r = run_cli(args);
        EXPECT_EQ(r.status, 2) << r.err;
        EXPECT_EQ(r.out, "");
        EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_NE(r.err.find(word), std::string::npos) << r.err;
    }
};

// A little-endian NIfTI-1 file: 348-byte header, 4 bytes of padding, data.
std::string nifti_file(const Dims& d, std::int16_t datatype, std::int16_t bitpix, float slope, float inter,
                       const std::string& data) {
    std::string h(352, '\0');
    const auto put = [&](std::size_t off, auto v) { std::memcpy(h.data() + off, &v, sizeof v); };  // little-endian host
    static_assert(std::endian::native == std::endian::little);
    put(0, std::int32_t{348});
    put(40, std::int16_t{3});
    for (int a = 0; a < 3; ++a) put(42 + 2 * a, static_cast<std::int16_t>(d[a]));
    put(70, datatype);
    put(72, bitpix);
    for (int a = 0; a < 4; ++a) put(76 + 4 * a, 1.0f);  // qfac, pixdim[1..3]
    put(108, 352.0f);
    put(112, slope);
    put(116, inter);
    std::memcpy(h.data() + 344, "n+1\0", 4);
    return h + data;
}

TEST_F(HostileInput, InfoBinsTheFiniteValuesAndCountsInfinities) {
    std::vector<float> v(4 * 4 * 4);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = float(i);
    v[3] = std::numeric_limits<float>::infinity();
    v[7] = -std::numeric_limits<float>::infinity();
    v[9] = std::numeric_limits<float>::quiet_NaN();
    const std::string path =
        write("inf_4x4x4_float32.raw", std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float)));
    const CliRun r = run_cli("info " + path);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("value range 0 .. 63 (finite values), 1 NaN, 1 +inf, 1 -inf voxels"), std::string::npos)
        << r.out;
    EXPECT_EQ(r.out.find("nan"), std::string::npos) << "a NaN bin edge:\n" << r.out;
    // 61 finite values over 16 bins: no bin holds them all.
    std::int64_t total = 0, largest = 0;
    for (std::size_t at = r.out.find("\n  ["); at != std::string::npos; at = r.out.find("\n  [", at + 1)) {
        const std::size_t close = r.out.find_first_of(")]", at);
        const std::int64_t n = std::stoll(r.out.substr(close + 1));
        total += n;
        largest = std::max(largest, n);
    }
    EXPECT_EQ(total, 61) << r.out;
    EXPECT_LE(largest, 5) << r.out;

    std::vector<double> all_inf(8, std::numeric_limits<double>::infinity());
    const std::string inf_only = write("allinf_2x2x2_float64.raw",
                                       std::string(reinterpret_cast<const char*>(all_inf.data()), 8 * sizeof(double)));
    const CliRun none = run_cli("info " + inf_only);
    ASSERT_EQ(none.status, 0) << none.err;
    EXPECT_NE(none.out.find("value range: none (no finite values: 8 +inf voxels)"), std::string::npos) << none.out;

    // A float64 range wider than the largest double still bins.
    std::vector<double> wide(8, 0.0);
    wide[0] = -std::numeric_limits<double>::max();
    wide[1] = std::numeric_limits<double>::max();
    const std::string wide_path =
        write("wide_2x2x2_float64.raw", std::string(reinterpret_cast<const char*>(wide.data()), 8 * sizeof(double)));
    const CliRun w = run_cli("info " + wide_path);
    ASSERT_EQ(w.status, 0) << w.err;
    EXPECT_EQ(w.out.find("inf"), std::string::npos) << w.out;
    EXPECT_EQ(w.out.find("nan"), std::string::npos) << w.out;
}

TEST_F(HostileInput, NiftiScalingReachesInfoAndBuild) {
    std::string data(4 * 4 * 4, '\0');
    for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>(i * 4);  // 0 .. 252
    data.back() = static_cast<char>(255);
    const std::string path = write("scaled.nii", nifti_file({4, 4, 4}, 2, 8, 2.0f, 1000.0f, data));
    const CliRun info = run_cli("info " + path);
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_NE(info.out.find("float32"), std::string::npos) << info.out;
    EXPECT_NE(info.out.find("value range 1000 .. 1510"), std::string::npos) << info.out;
    const CliRun build = run_cli("build " + path + " --alpha-range 1000:1510 --json");
    ASSERT_EQ(build.status, 0) << build.err;
    EXPECT_NE(build.out.find("\"occupied\":64"), std::string::npos) << build.out;
}

TEST_F(HostileInput, MalformedFilesGiveOneLineAndStatusTwo) {
    const std::string volume = blobs({24, 20, 16}, 4, 1);
    const std::string tf_nul = write("nul.json", "[{\"Points\": [0, 0, 0.5, 0, 255, 1, 0.5, 0]}]" + std::string("\0junk", 5));
    expect_refused("build " + volume + " --tf " + tf_nul, "NUL byte");
    // 4 MiB of '[': refused at the 65th level, not after building a DOM
    const std::string deep = write("deep.json", std::string(std::size_t(4) << 20, '['));
    expect_refused("build " + volume + " --tf " + deep, "nested deeper than 64 levels");

    const std::string nrrd_header = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n";
    const std::string list = write("list.nhdr", nrrd_header + "data file: LIST\nslice0.raw\nslice1.raw\n");
    expect_refused("info " + list, "data split over several files is not supported");
    const std::string huge = write("huge.nrrd", nrrd_header + "spacings: 1e308 1e308 1e308\n\n" + std::string(64, '\x80'));
    expect_refused("render " + huge + " --alpha-range 1:255 --out " + (dir_ / "huge.png").string(),
                   "outside the supported range");
    EXPECT_FALSE(std::filesystem::exists(dir_ / "huge.png"));

    // A .nii.gz cut before its gzip trailer (the same cut in a .raw.gz was
    // already refused). save_raw gzips the bytes of a one-row uint8 volume:
    // here, those of a whole NIfTI file.
    const std::string nii = nifti_file({4, 4, 4}, 2, 8, 1.0f, 0.0f, std::string(64, '\x01'));
    Volume bytes = Volume::zeros({std::int64_t(nii.size()), 1, 1}, ScalarType::UInt8);
    std::memcpy(bytes.mutable_as<std::uint8_t>(), nii.data(), nii.size());
    save_raw(bytes, dir_ / "whole.raw.gz");
    std::ifstream in(dir_ / "whole.raw.gz", std::ios::binary);
    const std::string packed((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(packed.size(), 8u);
    const std::string whole = write("whole.nii.gz", packed);
    EXPECT_EQ(run_cli("info " + whole).status, 0);
    const std::string cut = write("cut.nii.gz", packed.substr(0, packed.size() - 8));
    expect_refused("info " + cut, "truncated gzip data");
}

TEST(HostileRender, SpacingThatOverflowsTheSceneIsRefused) {
    Volume v = Volume::zeros({4, 4, 4}, ScalarType::UInt8);
    for (double s : {1e307, 1e101, 1e-101}) {
        v.set_spacing({s, s, s});
        try {
            Renderer r(v, Skip::None, 1);
            ADD_FAILURE() << "spacing " << s << " accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::Argument);
            EXPECT_NE(std::string(e.what()).find("outside the supported range"), std::string::npos) << e.what();
        }
    }
    v.set_spacing({1e100, 1e-100, 1});  // the ends of the range render
    EXPECT_NO_THROW(Renderer(v, Skip::None, 1));
}

}  // namespace
}  // namespace kdskip
