// SPDX-License-Identifier: Apache-2.0
// DICOM series written by GDCM's own writer (python/tests/test_dicom.py has
// the pydicom and SimpleITK files and the refusals): read back voxel for
// voxel with their spacing, in whatever order the files lie.
#include <gdcmAttribute.h>
#include <gdcmImageWriter.h>
#include <gdcmTrace.h>
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace kdskip {
namespace {

namespace fs = std::filesystem;

class Dicom : public testing::TempDirTest {
protected:
    // One CT slice of int16 values, stored + 100 (Rescale Intercept -100),
    // at z = `z` mm, pixel spacing x 0.5, y 0.25.
    void write_slice(const fs::path& path, const std::vector<std::int16_t>& values, double z, const char* series) const {
        gdcm::Trace::WarningOff();  // (the writer's notes on what it fills in)
        gdcm::ImageWriter w;
        gdcm::Image& im = w.GetImage();
        // (3-D of one slice: a 2-D image's origin keeps no z.)
        im.SetNumberOfDimensions(3);
        im.SetDimension(0, kX);
        im.SetDimension(1, kY);
        im.SetDimension(2, 1);
        im.SetPixelFormat(gdcm::PixelFormat::INT16);
        im.SetPhotometricInterpretation(gdcm::PhotometricInterpretation::MONOCHROME2);
        const double origin[3] = {1.0, 2.0, z}, spacing[3] = {0.5, 0.25, 1.0}, cosines[6] = {1, 0, 0, 0, 1, 0};
        im.SetOrigin(origin);
        im.SetSpacing(spacing);
        im.SetDirectionCosines(cosines);
        im.SetIntercept(-100);
        im.SetSlope(1);
        std::vector<std::int16_t> stored(values);
        for (auto& v : stored) v = std::int16_t(v + 100);
        gdcm::DataElement pixels(gdcm::Tag(0x7fe0, 0x0010));
        pixels.SetByteValue(reinterpret_cast<const char*>(stored.data()), std::uint32_t(stored.size() * 2));
        im.SetDataElement(pixels);
        gdcm::DataSet& ds = w.GetFile().GetDataSet();
        gdcm::Attribute<0x0008, 0x0016> sop_class{"1.2.840.10008.5.1.4.1.1.2"};  // CT Image Storage
        gdcm::Attribute<0x0020, 0x000e> uid{series};
        gdcm::Attribute<0x0008, 0x0060> modality{"CT"};
        ds.Replace(sop_class.GetAsDataElement());
        ds.Replace(uid.GetAsDataElement());
        ds.Replace(modality.GetAsDataElement());
        w.SetFileName(path.c_str());
        ASSERT_TRUE(w.Write()) << path;
    }
    static constexpr unsigned kX = 5, kY = 3;
};

TEST_F(Dicom, SeriesWrittenByGdcm) {
    const int nz = 4;
    std::vector<std::vector<std::int16_t>> slices(nz, std::vector<std::int16_t>(kX * kY));
    for (int z = 0; z < nz; ++z)
        for (unsigned i = 0; i < kX * kY; ++i) slices[z][i] = std::int16_t(z * 1000 - 2000 + int(i) * 37);
    fs::create_directories(dir_ / "series");
    // Named against their order: the positions decide it.
    for (int z = 0; z < nz; ++z)
        write_slice(dir_ / "series" / ("slice" + std::to_string(nz - z)), slices[z], 10.0 + 2.5 * z, "1.2.3.99");
    write("series/README.txt", "not DICOM\n");
    const Volume v = load_volume(dir_ / "series");
    ASSERT_EQ(v.dims(), (Dims{kX, kY, nz}));
    // 16 bits stored plus an intercept of -100 may pass int16: int32.
    ASSERT_EQ(v.type(), ScalarType::Int32);
    EXPECT_EQ(v.spacing(), (std::array<double, 3>{0.5, 0.25, 2.5}));
    for (int z = 0; z < nz; ++z)
        for (unsigned i = 0; i < kX * kY; ++i) ASSERT_EQ(v.as<std::int32_t>()[z * kX * kY + i], slices[z][i]) << z << " " << i;
    const VolumeFileInfo info = inspect_volume(dir_ / "series");
    EXPECT_EQ(info.format, "DICOM series");
    ASSERT_EQ(info.details.size(), 1u);
    EXPECT_NE(info.details[0].find("series 1.2.3.99, modality CT, 4 files"), std::string::npos) << info.details[0];
}

// What fuzz_dicom found GDCM (as Debian builds it, with its assertions on)
// aborting on: refused by kdskip before GDCM reads them, one line each.
TEST_F(Dicom, FilesGdcmWouldAbortOnAreRefused) {
    const std::vector<std::int16_t> values(kX * kY, 7);
    write_slice(dir_ / "good.dcm", values, 0.0, "1.2.3.98");
    std::ifstream in(dir_ / "good.dcm", std::ios::binary);
    const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_EQ(good.substr(128, 4), "DICM");
    ASSERT_NO_THROW(load_volume(dir_ / "good.dcm"));
    const auto refused = [&](const std::string& name, const std::string& bytes, const std::string& word) {
        const std::string path = write(name, bytes);
        try {
            load_volume(path);
            ADD_FAILURE() << name << " loaded";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << name << ": " << e.what();
        }
    };
    refused("tail.dcm", good + std::string(4, '\1'), "an element cut short");  // bytes after the last element
    std::string bad_vr = good;  // the meta group's first element (0002,0000) UL, as "SI"
    bad_vr[136] = 'S';
    bad_vr[137] = 'I';
    refused("vr.dcm", bad_vr, "file meta");
    refused("meta.dcm", good.substr(0, 150), "file meta");  // cut inside the meta group
}

TEST_F(Dicom, FoldersAndFilesWithoutImagesAreRefusedClearly) {
    fs::create_directories(dir_ / "none");
    write("none/notes.txt", "hello\n");
    write("none/DICOMDIR", std::string(200, '\0'));
    try {
        load_volume(dir_ / "none");
        ADD_FAILURE() << "a folder without DICOM files loaded";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("without TIFF slices, DICOM files or a Zarr store"), std::string::npos) << e.what();
    }
    const std::string junk = write("junk.dcm", std::string(300, 'x'));
    EXPECT_THROW(load_volume(junk), Error);
}

}  // namespace
}  // namespace kdskip
