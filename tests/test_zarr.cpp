// SPDX-License-Identifier: Apache-2.0
// Zarr stores written by hand (metadata and chunk files): the layout of
// chunks, the fill value of missing ones, and the refusals of chunks that do
// not decode to their size. python/tests/test_zarr.py reads what zarr-python
// and ome-zarr write.
#include <gtest/gtest.h>
#include <zlib.h>

#include <filesystem>
#include <string>

#include "io/zarr.hpp"
#include "kdskip/io.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

class Zarr : public testing::TempDirTest {
protected:
    std::string store(const std::string& name) const {
        std::filesystem::create_directories(dir_ / name);
        return (dir_ / name).string();
    }
    // The error message of loading `path` (empty if it loads).
    static std::string error_of(const std::string& path, LoadOptions options = {}) {
        try {
            load_volume(path, options);
        } catch (const Error& e) {
            return e.what();
        }
        return {};
    }
};

std::string zlib(const std::string& in) {
    uLongf n = compressBound(static_cast<uLong>(in.size()));
    std::string out(n, '\0');
    compress2(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(in.data()), static_cast<uLong>(in.size()), 6);
    out.resize(n);
    return out;
}

const char* kV2 = R"({"zarr_format": 2, "shape": [3, 4, 5], "chunks": [2, 2, 3], "dtype": "|u1", "compressor": COMPRESSOR,
                      "fill_value": 9, "order": "C", "filters": null, "dimension_separator": "/"})";

std::string v2(const std::string& compressor) {
    std::string s = kV2;
    return s.replace(s.find("COMPRESSOR"), 10, compressor);
}

// Chunk (cz, cy, cx) of a 3x4x5 array in 2x2x3 chunks whose voxel (x, y, z) is 100z + 10y + x.
std::string chunk(int cz, int cy, int cx) {
    std::string c;
    for (int z = 0; z < 2; ++z)
        for (int y = 0; y < 2; ++y)
            for (int x = 0; x < 3; ++x) c += static_cast<char>((2 * cz + z) * 100 / 4 + (2 * cy + y) * 10 + 3 * cx + x);
    return c;
}

TEST_F(Zarr, ChunksInPlaceEdgesCutMissingOnesFilled) {
    const std::string s = store("a.zarr");
    write("a.zarr/.zarray", v2(R"({"id": "zlib", "level": 1})"));
    for (int cz = 0; cz < 2; ++cz)
        for (int cy = 0; cy < 2; ++cy)
            for (int cx = 0; cx < 2; ++cx) {
                if (cz == 1 && cy == 0 && cx == 1) continue;  // missing: the fill value
                std::filesystem::create_directories(dir_ / "a.zarr" / std::to_string(cz) / std::to_string(cy));
                write("a.zarr/" + std::to_string(cz) + "/" + std::to_string(cy) + "/" + std::to_string(cx), zlib(chunk(cz, cy, cx)));
            }
    const Volume v = load_volume(s);
    ASSERT_EQ(v.dims(), (Dims{5, 4, 3}));
    for (int z = 0; z < 3; ++z)
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 5; ++x) {
                const bool missing = z >= 2 && y < 2 && x >= 3;
                EXPECT_EQ(v.value(x, y, z), missing ? 9 : z * 100 / 4 + y * 10 + x) << x << "," << y << "," << z;
            }
}

TEST_F(Zarr, ChunksOfTheWrongSizeAreRefusedByName) {
    const std::string s = store("a.zarr");
    write("a.zarr/.zarray", v2(R"({"id": "zlib", "level": 1})"));
    std::filesystem::create_directories(dir_ / "a.zarr/0/0");
    write("a.zarr/0/0/0", zlib(chunk(0, 0, 0) + "x"));
    EXPECT_NE(error_of(s).find("a.zarr/0/0/0: zlib chunk decodes to more than the chunk's 12 bytes"), std::string::npos) << error_of(s);
    write("a.zarr/0/0/0", zlib(chunk(0, 0, 0)).substr(0, 8));
    EXPECT_NE(error_of(s).find("a.zarr/0/0/0: truncated zlib chunk"), std::string::npos) << error_of(s);
    write("a.zarr/.zarray", v2("null"));
    write("a.zarr/0/0/0", chunk(0, 0, 0).substr(1));
    EXPECT_NE(error_of(s).find("uncompressed chunk of 11 bytes, the chunk has 12 bytes"), std::string::npos) << error_of(s);
}

TEST_F(Zarr, Crc32cIsChecked) {
    const std::string s = store("b.zarr");
    write("b.zarr/zarr.json", R"({"zarr_format": 3, "node_type": "array", "shape": [2, 2, 3], "data_type": "uint8",
        "chunk_grid": {"name": "regular", "configuration": {"chunk_shape": [2, 2, 3]}}, "fill_value": 0,
        "codecs": [{"name": "bytes"}, {"name": "crc32c"}]})");
    std::filesystem::create_directories(dir_ / "b.zarr/c/0/0");
    const std::string c = chunk(0, 0, 0);
    const std::uint32_t crc = io_detail::zarr::crc32c(reinterpret_cast<const std::byte*>(c.data()), c.size());
    write("b.zarr/c/0/0/0", c + std::string(reinterpret_cast<const char*>(&crc), 4));
    EXPECT_EQ(load_volume(s).value(2, 1, 1), 100 / 4 + 10 + 2);
    write("b.zarr/c/0/0/0", c + std::string(reinterpret_cast<const char*>(&crc), 3) + "!");
    EXPECT_NE(error_of(s).find("c/0/0/0: chunk fails its crc32c checksum"), std::string::npos) << error_of(s);
    // The check value of CRC-32C (RFC 3720).
    EXPECT_EQ(io_detail::zarr::crc32c(reinterpret_cast<const std::byte*>("123456789"), 9), 0xE3069283u);
}

TEST_F(Zarr, RefusalsNameWhatIsNotRead) {
    const std::string s = store("c.zarr");
    write("c.zarr/.zarray", v2(R"({"id": "lzma"})"));
    EXPECT_NE(error_of(s).find("Zarr codec 'lzma' is not one kdskip decodes"), std::string::npos) << error_of(s);
    write("c.zarr/.zarray", v2("null").replace(v2("null").find("|u1"), 3, "<u8"));
    EXPECT_NE(error_of(s).find("Zarr data type '<u8' (uint64) is not one kdskip reads"), std::string::npos) << error_of(s);
    write("c.zarr/.zarray", "{\"shape\": [1, 2");
    EXPECT_NE(error_of(s).find("c.zarr/.zarray: malformed JSON"), std::string::npos) << error_of(s);
    write("c.zarr/.zarray", v2("null").replace(v2("null").find("[3, 4, 5]"), 9, "[4096, 4096, 4096]"));
    LoadOptions small;
    small.max_memory = 1 << 20;
    try {
        load_volume(s, small);
        FAIL() << "loaded";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::OutOfMemory) << e.what();
    }
}

}  // namespace
}  // namespace kdskip
