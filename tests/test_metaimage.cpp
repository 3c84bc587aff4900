// SPDX-License-Identifier: Apache-2.0
// MetaImage headers written here by hand (python/tests/test_metaimage.py
// reads SimpleITK's files): every type in either byte order, zlib data,
// LIST files, channels and time steps, locate_voxels, and every kind of bad
// header refused in one line naming the file.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "test_util.hpp"

namespace kdskip {
namespace {

namespace fs = std::filesystem;

class MetaImage : public testing::TempDirTest {
protected:
    // "ObjectType = Image\nNDims = 3\n...ElementDataFile = LOCAL\n".
    static std::string header(const std::string& dims, const std::string& type, const std::string& extra = "",
                              const std::string& data = "LOCAL") {
        return "ObjectType = Image\nNDims = " + std::to_string(std::count(dims.begin(), dims.end(), ' ') + 1) +
               "\nBinaryData = True\nDimSize = " + dims + "\nElementType = " + type + "\n" + extra +
               "ElementDataFile = " + data + "\n";
    }
    static std::string bytes(const Volume& v, bool big_endian = false) {
        std::string out(reinterpret_cast<const char*>(v.data()), v.byte_size());
        const std::size_t w = scalar_size(v.type());
        if (big_endian)
            for (std::size_t i = 0; i < out.size(); i += w) std::reverse(out.begin() + i, out.begin() + i + w);
        return out;
    }
    static std::string zlib(const std::string& in) {
        uLongf n = compressBound(in.size());
        std::string out(n, '\0');
        EXPECT_EQ(compress(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(in.data()), in.size()), Z_OK);
        out.resize(n);
        return out;
    }
    void expect_error(const std::string& name, const std::string& text, const std::string& word,
                      const LoadOptions& options = {}) {
        const std::string path = write(name, text);
        try {
            load_volume(path, options);
            ADD_FAILURE() << "loaded, expected an error containing '" << word << "': " << text.substr(0, 200);
        } catch (const Error& e) {
            const std::string msg = e.what();
            EXPECT_NE(msg.find(path), std::string::npos) << msg;
            EXPECT_NE(msg.find(word), std::string::npos) << "lacks '" << word << "': " << msg;
            EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        }
    }
};

const char* met_name(ScalarType t) {
    switch (t) {
        case ScalarType::UInt8: return "MET_UCHAR";
        case ScalarType::Int8: return "MET_CHAR";
        case ScalarType::UInt16: return "MET_USHORT";
        case ScalarType::Int16: return "MET_SHORT";
        case ScalarType::Int32: return "MET_INT";
        case ScalarType::Float32: return "MET_FLOAT";
        case ScalarType::Float64: break;
    }
    return "MET_DOUBLE";
}

// Options picking a channel and a time step, or a memory limit.
LoadOptions pick(std::optional<std::int64_t> channel, std::optional<std::int64_t> time) {
    LoadOptions o;
    o.channel = channel;
    o.time = time;
    return o;
}
LoadOptions limit(std::uint64_t max_memory) {
    LoadOptions o;
    o.max_memory = max_memory;
    return o;
}

void expect_same(const Volume& got, const Volume& want) {
    ASSERT_EQ(got.dims(), want.dims());
    ASSERT_EQ(got.type(), want.type());
    EXPECT_EQ(std::memcmp(got.data(), want.data(), want.byte_size()), 0);
}

TEST_F(MetaImage, EveryTypeByteOrderAndCompression) {
    const Dims dims{7, 5, 3};
    for (ScalarType t : {ScalarType::UInt8, ScalarType::Int8, ScalarType::UInt16, ScalarType::Int16, ScalarType::Int32,
                         ScalarType::Float32, ScalarType::Float64})
        for (bool msb : {false, true})
            for (bool packed : {false, true}) {
                SCOPED_TRACE(std::string(scalar_name(t)) + (msb ? " big-endian" : "") + (packed ? " zlib" : ""));
                const Volume want = testing::full_range_volume(t, dims);
                const std::string data = packed ? zlib(bytes(want, msb)) : bytes(want, msb);
                const std::string extra = std::string("ElementSpacing = 0.5 2 4\nBinaryDataByteOrderMSB = ") +
                                          (msb ? "True" : "False") + "\nCompressedData = " + (packed ? "True" : "False") +
                                          "\nCompressedDataSize = " + std::to_string(data.size()) + "\n";
                const Volume got = load_volume(write("v.mha", header("7 5 3", met_name(t), extra) + data));
                expect_same(got, want);
                EXPECT_EQ(got.spacing(), (std::array<double, 3>{0.5, 2, 4}));
                write("v.raw", data);  // the same as a header and its data file
                expect_same(load_volume(write("v.mhd", header("7 5 3", met_name(t), extra, "v.raw"))), want);
            }
    // MET_LONG is MetaIO's 4-byte integer.
    const Volume want = testing::full_range_volume(ScalarType::Int32, dims);
    expect_same(load_volume(write("l.mha", header("7 5 3", "MET_LONG") + bytes(want))), want);
}

TEST_F(MetaImage, TimeChannelsAndList) {
    const Volume ramp = testing::full_range_volume(ScalarType::UInt16, {4 * 3 * 2, 3, 2});  // x, y, z of 3 channels, 2 times
    const std::string all = bytes(ramp);
    const std::string path = write("tc.mha", header("4 3 2 2", "MET_USHORT", "ElementNumberOfChannels = 3\n") + all);
    EXPECT_EQ(inspect_volume(path).axes_text(), "t 2, z 2, y 3, x 4, c 3");
    for (std::int64_t t = 0; t < 2; ++t)
        for (std::int64_t c = 0; c < 3; ++c) {
            const Volume v = load_volume(path, pick(c, t));
            ASSERT_EQ(v.dims(), (Dims{4, 3, 2}));
            const auto* src = reinterpret_cast<const std::uint16_t*>(all.data()) + t * 4 * 3 * 2 * 3;
            for (std::int64_t i = 0; i < 24; ++i) ASSERT_EQ(v.as<std::uint16_t>()[i], src[i * 3 + c]) << t << " " << c << " " << i;
        }
    expect_error("tc.mha", header("4 3 2 2", "MET_USHORT", "ElementNumberOfChannels = 3\n") + all, "pick one with --channel C");
    // One file per slice, or per time step.
    const std::size_t slice = all.size() / 4;
    std::string names;
    for (int i = 0; i < 4; ++i) {
        write("s" + std::to_string(i) + ".raw", all.substr(i * slice, slice));
        names += "s" + std::to_string(i) + ".raw\n";
    }
    const std::string list = write("list.mhd", header("4 3 2 2", "MET_USHORT", "ElementNumberOfChannels = 3\n", "LIST 2D") + names);
    const std::string pattern = write("pattern.mhd", header("4 3 2 2", "MET_USHORT", "ElementNumberOfChannels = 3\n", "s%d.raw 0 3 1 2"));
    for (const std::string& p : {list, pattern})
        expect_same(load_volume(p, pick(1, 1)), load_volume(path, pick(1, 1)));
    write("t0.raw", all.substr(0, 2 * slice));
    write("t1.raw", all.substr(2 * slice));
    const std::string per_time = write("t.mhd", header("4 3 2 2", "MET_USHORT", "ElementNumberOfChannels = 3\n", "LIST 3D") + "t0.raw\nt1.raw\n");
    expect_same(load_volume(per_time, pick(2, 0)), load_volume(path, pick(2, 0)));
}

TEST_F(MetaImage, LocateVoxels) {
    const Volume v = testing::full_range_volume(ScalarType::Int16, {6, 5, 4});
    const std::string h = header("6 5 4 2", "MET_SHORT", "BinaryDataByteOrderMSB = True\n");
    const std::string path = write("t.mha", h + bytes(v, true) + bytes(v, true));
    const auto located = locate_voxels(path, pick(std::nullopt, 1));
    ASSERT_TRUE(located);
    EXPECT_EQ(located->offset, h.size() + v.byte_size());
    EXPECT_FALSE(located->little_endian);
    expect_same(read_voxel_box(*located, {0, 0, 0}, {6, 5, 4}), v);
    EXPECT_FALSE(locate_voxels(write("c.mha", header("6 5 4", "MET_SHORT", "ElementNumberOfChannels = 2\n") + bytes(v) + bytes(v)),
                               pick(0, std::nullopt)));
    EXPECT_FALSE(locate_voxels(write("z.mha", header("6 5 4", "MET_SHORT", "CompressedData = True\n") + zlib(bytes(v)))));
}

TEST_F(MetaImage, BadHeadersAreRefusedClearly) {
    const std::string data(60, 'x');  // 5 x 4 x 3 bytes
    expect_error("a.mha", "NDims = 3\nDimSize 5 4 3\nElementDataFile = LOCAL\n", "malformed MetaImage header line 2");
    expect_error("a.mha", "\x89PNG\r\n\x1a\n", "not a MetaImage file");
    expect_error("a.mha", "NDims = 3\nDimSize = 5 4 3\nElementType = MET_UCHAR\n", "no ElementDataFile");
    expect_error("a.mha", "NDims = 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" + data, "no DimSize");
    expect_error("a.mha", "DimSize = 5 4 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" + data, "no NDims");
    expect_error("a.mha", "NDims = 3\nDimSize = 5 4 3\nElementDataFile = LOCAL\n" + data, "no ElementType");
    expect_error("a.mha", "NDims = 3\nNDims = 3\nDimSize = 5 4 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n", "appears twice");
    expect_error("a.mha", header("5 4", "MET_UCHAR") + data, "NDims 2 is not supported");
    expect_error("a.mha", "NDims = 3\nDimSize = 5 4\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n", "does not give 3 values");
    expect_error("a.mha", "NDims = 3\nDimSize = 5 4 x\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n", "not whole numbers");
    expect_error("a.mha", header("5 4 0", "MET_UCHAR"), "a.mha");
    expect_error("a.mha", header("5 4 3", "MET_UINT") + data, "ElementType 'MET_UINT' (uint32)");
    expect_error("a.mha", header("5 4 3", "MET_LONG_LONG") + data, "(int64)");
    expect_error("a.mha", header("5 4 3", "MET_FLOAT_MATRIX") + data, "unsupported MetaImage ElementType");
    expect_error("a.mha", "ObjectType = Mesh\n" + header("5 4 3", "MET_UCHAR").substr(19) + data, "ObjectType 'Mesh'");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "CompressedData = Maybe\n") + data, "not True or False");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "ElementSpacing = 1 1\n") + data, "ElementSpacing");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "ElementSpacing = 1 0 1\n") + data, "not a positive finite number");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "TransformMatrix = 0 1 0 1 0 0 0 0 1\n") + data, "not the identity");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "ElementNumberOfChannels = 0\n") + data, "ElementNumberOfChannels");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "HeaderSize = -2\n") + data, "HeaderSize");
    // The data: short, long, missing, compressed and cut or followed by junk.
    expect_error("a.mha", header("5 4 3", "MET_UCHAR") + data.substr(1), "truncated: file has 59 bytes");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR") + data + "x", "longer than expected");
    expect_error("a.mha", header("5 4 3 2", "MET_UCHAR") + data, "truncated", pick(std::nullopt, 0));
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "", "missing.raw"), "no such file");
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "", ""), "ElementDataFile is empty");
    const std::string packed = zlib(data);
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "CompressedData = True\n") + packed.substr(0, packed.size() - 3), "truncated zlib data");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "CompressedData = True\n") + packed + "junk", "junk after the end of the zlib stream");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "CompressedData = True\n") + zlib(data.substr(1)), "truncated zlib data");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "CompressedData = True\nCompressedDataSize = 1000\n") + packed,
                 "truncated: CompressedDataSize is 1000 bytes");
    expect_error("a.mha", header("5 4 3", "MET_UCHAR", "CompressedData = True\n") + testing::gzip(data), "broken zlib data");
    expect_error("a.mha", header("1024 1024 256", "MET_FLOAT", "CompressedData = True\n") + packed, "max memory",
                 limit(1 << 26));
    expect_error("a.mha", header("4096 4096 16", "MET_UCHAR", "CompressedData = True\n") + packed,
                 "bytes decompressed)", limit(std::uint64_t{1} << 60));
    // LIST and pattern files.
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "", "LIST") + "s0.raw\ns1.raw\n", "names 2 files, DimSize needs 3");
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "", "LIST 1D") + "s0.raw\n", "files of 1 dimensions");
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "", "s%s.raw 1 3 1"), "one %d");
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "", "s%d.raw 3 1 1"), "need 0 <= min <= max");
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "", "s%d.raw 1 9000000000000000000 1"), "more files than DimSize needs");
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "CompressedData = True\n", "LIST") + "a\nb\nc\n", "not supported");
    expect_error("a.mhd", header("5 4 3", "MET_UCHAR", "", "LIST") + "s0.raw\ns1.raw\ns2.raw\n", "s0.raw: no such file");
}

TEST_F(MetaImage, CliExitsWithOneLine) {
    const std::string path = write("huge.mha", header("1024 1024 256", "MET_FLOAT", "CompressedData = True\n") + zlib("x"));
    const auto r = testing::run_cli("info " + path + " --max-memory 64M");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("max memory"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

}  // namespace
}  // namespace kdskip
