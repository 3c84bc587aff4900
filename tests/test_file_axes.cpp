// SPDX-License-Identifier: Apache-2.0
// What every reader shares: inspect_volume (the format, axes, type and
// spacing of a file, its voxels unread), --channel / --time against a file
// that has one of each, --spacing replacing a file's spacing, and the
// refusal of formats kdskip does not read.
#include <gtest/gtest.h>

#include <cstring>

#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "test_util.hpp"

namespace kdskip::testing {
namespace {

class FileAxes : public TempDirTest {};

TEST_F(FileAxes, InspectTellsWhatLoadWouldReadWithoutTheVoxels) {
    const std::string raw = blobs({12, 10, 7}, 3, 1);
    const VolumeFileInfo info = inspect_volume(raw);
    EXPECT_EQ(info.format, "raw volume");
    ASSERT_EQ(info.axes.size(), 3u);
    EXPECT_EQ(info.axes_text(), "z 7, y 10, x 12");
    EXPECT_EQ(info.dims(), (Dims{12, 10, 7}));
    EXPECT_EQ(info.type, ScalarType::UInt8);
    EXPECT_EQ(info.size(AxisKind::Channel), 1);
    EXPECT_EQ(info.size(AxisKind::Time), 1);
    EXPECT_TRUE(info.details.empty());

    // A truncated file: inspect says nothing a header does not (its size
    // is read's business), but a header error is the same error as load's.
    const std::string nrrd = write("bad.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4\n\n");
    EXPECT_EQ(error_of([&] { inspect_volume(nrrd); }), error_of([&] { load_volume(nrrd); }));

    // The spacing a NRRD header says, before --spacing.
    const Volume v = procedural::sparse_blobs({5, 6, 7}, 2, 3);
    std::string header = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 5 6 7\nspacings: 0.5 0.25 2\nencoding: raw\n\n";
    header.append(reinterpret_cast<const char*>(v.data()), v.byte_size());
    const std::string spaced = write("spaced.nrrd", header);
    const VolumeFileInfo n = inspect_volume(spaced, LoadOptions{.spacing = std::array{9.0, 9.0, 9.0}});
    EXPECT_EQ(n.format, "NRRD");
    EXPECT_EQ(n.spacing, (std::array{0.5, 0.25, 2.0}));
}

TEST_F(FileAxes, ChannelAndTimeOfAFileWithoutThemAreZeroOnly) {
    const std::string raw = blobs({8, 8, 8}, 3, 2);
    const Volume plain = load_volume(raw);
    const Volume picked = load_volume(raw, LoadOptions{.channel = 0, .time = 0});
    ASSERT_EQ(picked.dims(), plain.dims());
    EXPECT_EQ(std::memcmp(picked.data(), plain.data(), plain.byte_size()), 0);
    const std::string c = error_of([&] { load_volume(raw, LoadOptions{.channel = 1}); });
    EXPECT_NE(c.find("--channel 1: the file has one channel only (axes z 8, y 8, x 8, slowest first)"),
              std::string::npos) << c;
    const std::string t = error_of([&] { load_volume(raw, LoadOptions{.time = 3}); });
    EXPECT_NE(t.find("--time 3: the file has one time step only"), std::string::npos) << t;
}

TEST_F(FileAxes, SpacingReplacesTheFilesEverywhere) {
    const std::string raw = blobs({8, 9, 10}, 3, 4);
    const std::array<double, 3> s{0.5, 0.75, 3.0};
    EXPECT_EQ(load_volume(raw, LoadOptions{.spacing = s}).spacing(), s);
    const auto located = locate_voxels(raw, LoadOptions{.spacing = s});
    ASSERT_TRUE(located);
    EXPECT_EQ(located->spacing, s);
    EXPECT_EQ(read_voxel_box(*located, {0, 0, 0}, {2, 2, 2}).spacing(), s);
    const std::string bad = error_of([&] { load_volume(raw, LoadOptions{.spacing = std::array{1.0, 0.0, 1.0}}); });
    EXPECT_NE(bad.find("--spacing: spacing 0 on axis y is not a positive finite number"), std::string::npos) << bad;
}

TEST_F(FileAxes, UnknownFormatsAreRefusedByNameWithWhatKdskipReads) {
    const std::string vtk = write("legacy.vtk", "# vtk DataFile Version 3.0\n");
    const std::string e = error_of([&] { load_volume(vtk); });
    EXPECT_NE(e.find("unsupported volume format '.vtk'; kdskip reads raw"), std::string::npos) << e;
    for (const char* name : {"NRRD", "NIfTI-1", "MetaImage", "TIFF", "VTK image data", "HDF5", "Zarr", "DICOM"})
        EXPECT_NE(e.find(name), std::string::npos) << name;
    try {
        load_volume(vtk);
    } catch (const Error& err) {
        EXPECT_EQ(err.code(), ErrorCode::Unsupported);
    }
    // The same bytes with dims and type are a raw file of any name.
    const std::string data = write("anything.vtk", std::string(8, 'a'));
    EXPECT_EQ(load_volume(data, {Dims{2, 2, 2}, ScalarType::UInt8}).voxel_count(), 8);

    const auto folder = dir_ / "empty";
    std::filesystem::create_directory(folder);
    const std::string f = error_of([&] { load_volume(folder); });
    EXPECT_NE(f.find("is a directory without TIFF slices, DICOM files or a Zarr store"), std::string::npos) << f;
}

TEST_F(FileAxes, InfoShowsTheFormatAndAxesAndSpacingOverrides) {
    const std::string raw = blobs({12, 10, 7}, 3, 1);
    const CliRun r = run_cli("info " + raw + " --spacing 0.5,1,2");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("raw volume, axes z 7, y 10, x 12 (slowest first)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("spacing 0.5 1 2"), std::string::npos) << r.out;
    const CliRun bad = run_cli("info " + raw + " --spacing 1,2");
    EXPECT_EQ(bad.status, 2);
    EXPECT_NE(bad.err.find("--spacing: expected X,Y,Z"), std::string::npos) << bad.err;
    const CliRun channel = run_cli("build " + raw + " --alpha-range 1:255 --channel 2");
    EXPECT_EQ(channel.status, 2);
    EXPECT_NE(channel.err.find("--channel 2: the file has one channel only"), std::string::npos) << channel.err;
    EXPECT_EQ(std::count(channel.err.begin(), channel.err.end(), '\n'), 1) << channel.err;
}

}  // namespace
}  // namespace kdskip::testing
