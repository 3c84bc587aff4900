// SPDX-License-Identifier: Apache-2.0
// Every kdskip::Error carries a code (include/kdskip/error.hpp) that callers
// and the Python bindings act on instead of the message: these tests pin the
// code of the throw sites that matter.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>

#include "kdskip/builder.hpp"
#include "kdskip/error.hpp"
#include "kdskip/io.hpp"
#include "kdskip/transfer_function.hpp"

namespace fs = std::filesystem;
using kdskip::ErrorCode;

namespace {

// The code of the kdskip::Error that `f` throws (fails the test if none).
template <class F>
ErrorCode code_of(F&& f) {
    try {
        f();
    } catch (const kdskip::Error& e) {
        return e.code();
    }
    ADD_FAILURE() << "no kdskip::Error thrown";
    return ErrorCode::Internal;
}

struct Scratch {
    fs::path dir = fs::temp_directory_path() / ("kdskip_test_errors_" + std::to_string(std::random_device{}()));
    Scratch() { fs::create_directories(dir); }
    ~Scratch() {
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
    fs::path write(const std::string& name, const std::string& bytes) const {
        std::ofstream(dir / name, std::ios::binary) << bytes;
        return dir / name;
    }
};

}  // namespace

TEST(Errors, OneArgumentConstructorMeansArgument) {
    const kdskip::Error e("x");
    EXPECT_EQ(e.code(), ErrorCode::Argument);
    EXPECT_STREQ(e.what(), "x");
    EXPECT_EQ(kdskip::Error(ErrorCode::Format, "y").code(), ErrorCode::Format);
}

TEST(Errors, CodeNamesAreDistinct) {
    std::set<std::string_view> names;
    for (ErrorCode c : kdskip::kErrorCodes) names.insert(kdskip::error_code_name(c));
    EXPECT_EQ(names.size(), std::size(kdskip::kErrorCodes));
    EXPECT_EQ(kdskip::error_code_name(ErrorCode::NotFound), "not_found");
}

TEST(Errors, VolumeFiles) {
    Scratch s;
    EXPECT_EQ(code_of([&] { kdskip::load_volume(s.dir / "missing_4x4x4_uint8.raw"); }), ErrorCode::NotFound);
    fs::create_directory(s.dir / "d_4x4x4_uint8.raw");
    EXPECT_EQ(code_of([&] { kdskip::load_volume(s.dir / "d_4x4x4_uint8.raw"); }), ErrorCode::Io);
    const auto truncated = s.write("t_4x4x4_uint16.raw", std::string(100, 'a'));
    EXPECT_EQ(code_of([&] { kdskip::load_volume(truncated); }), ErrorCode::Format);
    const auto bad_gzip = s.write("g_4x4x4_uint8.raw.gz", "\x1f\x8b" + std::string(30, 'z'));
    EXPECT_EQ(code_of([&] { kdskip::load_volume(bad_gzip); }), ErrorCode::Format);
    const auto nameless = s.write("volume.raw", std::string(64, 'a'));
    EXPECT_EQ(code_of([&] { kdskip::load_volume(nameless); }), ErrorCode::Argument);
    const auto nrrd_magic = s.write("m.nrrd", "NRRX0004\n\n");
    EXPECT_EQ(code_of([&] { kdskip::load_volume(nrrd_magic); }), ErrorCode::Format);
    const auto nrrd_encoding = s.write(
        "e.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\nencoding: bzip2\n\n" + std::string(1, 'a'));
    EXPECT_EQ(code_of([&] { kdskip::load_volume(nrrd_encoding); }), ErrorCode::Unsupported);
    const auto nrrd_type = s.write(
        "u.nrrd", "NRRD0004\ntype: uint64\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n\n" + std::string(8, 'a'));
    EXPECT_EQ(code_of([&] { kdskip::load_volume(nrrd_type); }), ErrorCode::Unsupported);
    std::string nifti2(348, '\0');
    nifti2[0] = 0x1c, nifti2[1] = 0x02;  // sizeof_hdr 540, little-endian: a NIfTI-2 file
    const auto n2 = s.write("n2.nii", nifti2);
    EXPECT_EQ(code_of([&] { kdskip::load_volume(n2); }), ErrorCode::Unsupported);
    const kdskip::Volume v(kdskip::Dims{2, 2, 2}, kdskip::ScalarType::UInt8, std::vector<std::byte>(8));
    const auto existing = s.write("x_2x2x2_uint8.raw", "12345678");
    EXPECT_EQ(code_of([&] { kdskip::save_raw(v, existing); }), ErrorCode::Io);
}

TEST(Errors, TransferFunctionFiles) {
    Scratch s;
    EXPECT_EQ(code_of([&] { kdskip::TransferFunction::load_paraview(s.dir / "none.json"); }), ErrorCode::NotFound);
    EXPECT_EQ(code_of([&] { kdskip::TransferFunction::load_paraview(s.dir); }), ErrorCode::Io);
    const auto malformed = s.write("bad.json", "{not json");
    EXPECT_EQ(code_of([&] { kdskip::TransferFunction::load_paraview(malformed); }), ErrorCode::Format);
    const auto no_points = s.write("np.json", R"([{"Name": "x"}])");
    EXPECT_EQ(code_of([&] { kdskip::TransferFunction::load_paraview(no_points); }), ErrorCode::Format);
    EXPECT_EQ(code_of([] { kdskip::TransferFunction::alpha_range(2, 1); }), ErrorCode::Argument);
}

TEST(Errors, Arguments) {
    EXPECT_EQ(code_of([] { kdskip::make_builder("fastest", 1); }), ErrorCode::Argument);
    EXPECT_EQ(code_of([] { kdskip::make_builder("ser", 0); }), ErrorCode::Argument);
    EXPECT_EQ(code_of([] { kdskip::check_params({0, 10, 20}); }), ErrorCode::Argument);
    EXPECT_EQ(code_of([] { kdskip::check_dims({0, 1, 1}, "dims"); }), ErrorCode::Argument);
}
