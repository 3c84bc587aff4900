// SPDX-License-Identifier: Apache-2.0
// TIFF stacks and VTK XML image data (.vti), written here (libtiff, and a
// small writer of vtkXMLImageDataWriter's byte format), read back exactly;
// every kind of bad file; and resample's outputs reading back.
#include <gtest/gtest.h>
#include <tiffio.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tiff_writer.hpp"

namespace kdskip {
namespace {

using testing::base64;
using testing::run_cli;
namespace fs = std::filesystem;

const ScalarType kAllTypes[] = {ScalarType::UInt8, ScalarType::Int8,    ScalarType::UInt16, ScalarType::Int16,
                                ScalarType::Int32, ScalarType::Float32, ScalarType::Float64};

Volume ramp(ScalarType type, Dims dims) { return testing::full_range_volume(type, dims); }

void expect_same_voxels(const Volume& got, const Volume& want) {
    ASSERT_EQ(got.dims(), want.dims());
    ASSERT_EQ(got.type(), want.type());
    EXPECT_EQ(std::memcmp(got.data(), want.data(), want.byte_size()), 0) << "voxel values differ";
}

// The error of loading `path` (with `options`): one line naming the file and
// containing `word`.
void expect_load_error(const fs::path& path, const std::string& word, const LoadOptions& options = {}) {
    try {
        load_volume(path, options);
        ADD_FAILURE() << path << " loaded, expected an error containing '" << word << "'";
    } catch (const Error& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
        EXPECT_NE(msg.find(word), std::string::npos) << "lacks '" << word << "': " << msg;
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
}

// --- TIFF, written with libtiff (tiff_writer.hpp) ---------------------------

using testing::TiffLayout;
using testing::write_tiff;

class Tiff : public testing::TempDirTest {};

TEST_F(Tiff, MultiPageEveryTypeAndCompression) {
    const Dims dims{19, 13, 5};
    const std::pair<const char*, TiffLayout> layouts[] = {
        {"plain", {}},
        {"lzw", {.compression = COMPRESSION_LZW}},
        {"deflate", {.compression = COMPRESSION_ADOBE_DEFLATE, .rows_per_strip = 64}},
        {"packbits", {.compression = COMPRESSION_PACKBITS, .rows_per_strip = 1}},
        {"tiled", {.compression = COMPRESSION_LZW, .tile = 16}},
        {"big-endian", {.big_endian = true}},
    };
    for (ScalarType t : kAllTypes)
        for (const auto& [name, layout] : layouts) {
            SCOPED_TRACE(std::string(scalar_name(t)) + " " + name);
            const Volume v = ramp(t, dims);
            const fs::path path = dir_ / (std::string(name) + "_" + std::string(scalar_name(t)) + ".tif");
            write_tiff(path, v, 0, dims[2], layout);
            const Volume got = load_volume(path);
            expect_same_voxels(got, v);
            EXPECT_EQ(got.spacing(), (std::array<double, 3>{1, 1, 1}));
        }
}

TEST_F(Tiff, FolderAndGlobOfSlicesInNaturalOrder) {
    const Volume v = ramp(ScalarType::UInt16, {7, 6, 12});
    fs::create_directories(dir_ / "slices");
    for (int z = 0; z < 12; ++z)  // z1 .. z12: z10 sorts after z9, not after z1
        write_tiff(dir_ / "slices" / ("z" + std::to_string(z + 1) + ".tif"), v, z, z + 1);
    std::ofstream(dir_ / "slices" / "notes.txt") << "not a slice";
    expect_same_voxels(load_volume(dir_ / "slices"), v);
    expect_same_voxels(load_volume(dir_ / "slices" / "z*.tif"), v);
    // The CLI takes a folder as any other volume.
    const auto r = run_cli("info " + (dir_ / "slices").string());
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("dims 7 x 6 x 12, uint16"), std::string::npos) << r.out;
}

TEST_F(Tiff, SpacingFromResolutionAndImageJ) {
    const Volume v = ramp(ScalarType::UInt8, {8, 8, 3});
    write_tiff(dir_ / "res.tif", v, 0, 3, {}, nullptr, 4.0f);  // x 1/4, y 1/2 per pixel
    const Volume a = load_volume(dir_ / "res.tif");
    EXPECT_EQ(a.spacing(), (std::array<double, 3>{0.25, 0.5, 0.25}));  // z: cubic voxels assumed
    write_tiff(dir_ / "imagej.tif", v, 0, 3, {}, "ImageJ=1.53t\nimages=3\nslices=3\nunit=micron\nspacing=1.5\n", 4.0f);
    const Volume b = load_volume(dir_ / "imagej.tif");
    EXPECT_EQ(b.spacing(), (std::array<double, 3>{0.25, 0.5, 1.5}));
    expect_same_voxels(b, v);
}

TEST_F(Tiff, BadStacksAreRefusedClearly) {
    const Volume v8 = ramp(ScalarType::UInt8, {8, 6, 2});
    write_tiff(dir_ / "rgb.tif", v8, 0, 2, {.samples = 3});
    expect_load_error(dir_ / "rgb.tif", "3 samples per pixel (RGB");

    fs::create_directories(dir_ / "mixed_size");
    write_tiff(dir_ / "mixed_size" / "a1.tif", v8, 0, 1);
    write_tiff(dir_ / "mixed_size" / "a2.tif", ramp(ScalarType::UInt8, {8, 5, 1}), 0, 1);
    expect_load_error(dir_ / "mixed_size", "same size and type");

    fs::create_directories(dir_ / "mixed_type");
    write_tiff(dir_ / "mixed_type" / "a1.tif", v8, 0, 1);
    write_tiff(dir_ / "mixed_type" / "a2.tif", ramp(ScalarType::UInt16, {8, 6, 1}), 0, 1);
    expect_load_error(dir_ / "mixed_type", "is 8x6 uint16, but the stack's first page is 8x6 uint8");

    // 32-bit unsigned: no kdskip type holds it.
    TIFF* tif = TIFFOpen((dir_ / "u32.tif").string().c_str(), "w");
    const std::uint32_t row[4] = {1, 2, 3, 4};
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, 4u);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, 1u);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 32);
    TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_UINT);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFWriteScanline(tif, const_cast<std::uint32_t*>(row), 0, 0);
    TIFFClose(tif);
    expect_load_error(dir_ / "u32.tif", "32-bit unsigned integer");

    // Cut short: the directory or the strips are missing.
    const Volume big = ramp(ScalarType::UInt16, {64, 64, 4});
    write_tiff(dir_ / "whole.tif", big, 0, 4);
    std::ifstream in(dir_ / "whole.tif", std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (std::size_t keep : {std::size_t{6}, bytes.size() / 3, bytes.size() - 40}) {
        const fs::path cut = dir_ / ("cut" + std::to_string(keep) + ".tif");
        std::ofstream(cut, std::ios::binary) << bytes.substr(0, keep);
        EXPECT_THROW(load_volume(cut), Error) << keep;
        expect_load_error(cut, "TIFF");
    }

    fs::create_directories(dir_ / "empty");
    expect_load_error(dir_ / "empty", "without TIFF slices");
    expect_load_error(dir_ / "nothing*.tif", "no files match");
    std::ofstream(dir_ / "text.tif") << "hello";
    expect_load_error(dir_ / "text.tif", "not a readable TIFF file");

    // The CLI: one line, exit status 2.
    for (const fs::path& p : {dir_ / "rgb.tif", dir_ / "mixed_size", dir_ / "cut6.tif"}) {
        const auto r = run_cli("info " + p.string());
        EXPECT_EQ(r.status, 2) << p;
        EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    }
}

// --- VTK XML image data, in vtkXMLImageDataWriter's byte format -----------

struct VtiStyle {
    std::string format = "appended";  // ascii, binary, appended
    std::string encoding = "raw";     // of appended data: raw, base64
    bool zlib = false;
    bool header64 = false;
    bool big_endian = false;
    std::size_t block = 100;  // bytes per zlib block (small: several blocks)
};

struct VtiArray {
    std::string name, type;
    int components = 1;
    std::string bytes;  // host order
    std::size_t width = 1;
    std::string ascii;  // the values as text, for format ascii
};

std::string swapped(std::string s, std::size_t width, bool swap) {
    if (swap && width > 1)
        for (std::size_t i = 0; i + width <= s.size(); i += width)
            std::reverse(s.begin() + static_cast<std::ptrdiff_t>(i), s.begin() + static_cast<std::ptrdiff_t>(i + width));
    return s;
}

std::string header_uint(std::uint64_t v, const VtiStyle& st) {
    std::string s;
    const std::size_t w = st.header64 ? 8 : 4;
    for (std::size_t i = 0; i < w; ++i) s += static_cast<char>((v >> (8 * i)) & 0xff);
    return swapped(s, w, st.big_endian);
}

// The two parts of a binary array: its header, and its (compressed) bytes.
std::pair<std::string, std::string> binary_parts(const VtiArray& a, const VtiStyle& st) {
    const std::string data = swapped(a.bytes, a.width, st.big_endian);
    if (!st.zlib) return {header_uint(data.size(), st), data};
    const std::size_t blocks = (data.size() + st.block - 1) / st.block;
    std::string head = header_uint(blocks, st) + header_uint(st.block, st) + header_uint(data.size() % st.block, st);
    std::string body;
    for (std::size_t b = 0; b < blocks; ++b) {
        const std::string chunk = data.substr(b * st.block, st.block);
        uLongf n = compressBound(chunk.size());
        std::string packed(n, '\0');
        EXPECT_EQ(compress2(reinterpret_cast<Bytef*>(packed.data()), &n, reinterpret_cast<const Bytef*>(chunk.data()),
                            chunk.size(), 6), Z_OK);
        packed.resize(n);
        head += header_uint(n, st);
        body += packed;
    }
    return {head, body};
}

// What the writer puts for one array: raw bytes, or base64 with the header
// encoded on its own when compressed (as VTK does).
std::string encoded(const VtiArray& a, const VtiStyle& st, bool text) {
    const auto [head, body] = binary_parts(a, st);
    if (!text) return head + body;
    return st.zlib ? base64(head) + base64(body) : base64(head + body);
}

std::string vti(const std::vector<VtiArray>& arrays, Dims dims, const VtiStyle& st, const std::string& image_extra = "") {
    const std::string extent = "0 " + std::to_string(dims[0] - 1) + " 0 " + std::to_string(dims[1] - 1) + " 0 " +
                               std::to_string(dims[2] - 1);
    std::string xml = "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"" +
                      std::string(st.big_endian ? "BigEndian" : "LittleEndian") + "\" header_type=\"" +
                      (st.header64 ? "UInt64" : "UInt32") + "\"" +
                      (st.zlib ? " compressor=\"vtkZLibDataCompressor\"" : "") + ">\n  <ImageData WholeExtent=\"" +
                      extent + "\" Origin=\"0 0 0\" Spacing=\"0.5 1 2\"" + image_extra + ">\n  <Piece Extent=\"" +
                      extent + "\">\n    <PointData Scalars=\"" + arrays.front().name + "\">\n";
    std::string appended;
    for (const VtiArray& a : arrays) {
        xml += "      <DataArray type=\"" + a.type + "\" Name=\"" + a.name + "\" NumberOfComponents=\"" +
               std::to_string(a.components) + "\" format=\"" + st.format + "\"";
        if (st.format == "appended") {
            xml += " offset=\"" + std::to_string(appended.size()) + "\"/>\n";
            appended += encoded(a, st, st.encoding == "base64");
        } else {
            xml += ">\n        " + (st.format == "ascii" ? a.ascii : encoded(a, st, true)) + "\n      </DataArray>\n";
        }
    }
    xml += "    </PointData>\n    <CellData>\n    </CellData>\n  </Piece>\n  </ImageData>\n";
    if (st.format == "appended")
        xml += "  <AppendedData encoding=\"" + st.encoding + "\">\n   _" + appended + "\n  </AppendedData>\n";
    return xml + "</VTKFile>\n";
}

const char* vtk_name(ScalarType t) {
    switch (t) {
        case ScalarType::UInt8: return "UInt8";
        case ScalarType::Int8: return "Int8";
        case ScalarType::UInt16: return "UInt16";
        case ScalarType::Int16: return "Int16";
        case ScalarType::Int32: return "Int32";
        case ScalarType::Float32: return "Float32";
        case ScalarType::Float64: break;
    }
    return "Float64";
}

VtiArray array_of(const Volume& v, const std::string& name) {
    VtiArray a{name, vtk_name(v.type()), 1, std::string(reinterpret_cast<const char*>(v.data()), v.byte_size()),
               scalar_size(v.type()), ""};
    dispatch_scalar(v.type(), [&](auto t) {
        using T = decltype(t);
        const T* p = v.as<T>();
        for (std::int64_t i = 0; i < v.voxel_count(); ++i) {
            char buf[64];
            const auto r = std::to_chars(buf, buf + sizeof buf, p[i]);  // shortest exact form
            a.ascii.append(buf, r.ptr).append(i % 7 == 6 ? "\n        " : " ");
        }
    });
    return a;
}

class Vti : public testing::TempDirTest {
protected:
    fs::path put(const std::string& name, const std::string& bytes) const { return fs::path(write(name, bytes)); }
};

TEST_F(Vti, EveryTypeFormatEncodingCompressionHeaderAndByteOrder) {
    const Dims dims{9, 7, 5};
    std::vector<VtiStyle> styles;
    for (bool big : {false, true})
        for (bool h64 : {false, true}) {
            styles.push_back({.format = "ascii", .header64 = h64, .big_endian = big});
            for (bool z : {false, true}) {
                styles.push_back({.format = "binary", .zlib = z, .header64 = h64, .big_endian = big});
                styles.push_back({.format = "appended", .encoding = "raw", .zlib = z, .header64 = h64, .big_endian = big});
                styles.push_back({.format = "appended", .encoding = "base64", .zlib = z, .header64 = h64, .big_endian = big});
            }
        }
    int n = 0;
    for (ScalarType t : kAllTypes) {
        const Volume v = ramp(t, dims);
        for (const VtiStyle& st : styles) {
            SCOPED_TRACE(std::string(scalar_name(t)) + " " + st.format + " " + st.encoding + (st.zlib ? " zlib" : "") +
                         (st.header64 ? " UInt64" : " UInt32") + (st.big_endian ? " big" : " little"));
            const fs::path p = put("v" + std::to_string(n++) + ".vti", vti({array_of(v, "density")}, dims, st));
            const Volume got = load_volume(p);
            expect_same_voxels(got, v);
            EXPECT_EQ(got.spacing(), (std::array<double, 3>{0.5, 1, 2}));
        }
    }
}

TEST_F(Vti, ArrayChosenByName) {
    const Dims dims{6, 5, 4};
    const Volume a = ramp(ScalarType::UInt8, dims), b = ramp(ScalarType::Float32, dims);
    for (const char* format : {"appended", "binary", "ascii"}) {
        const VtiStyle st{.format = format, .zlib = true};
        const fs::path p = put(std::string("two_") + format + ".vti", vti({array_of(a, "first"), array_of(b, "second")}, dims, st));
        expect_same_voxels(load_volume(p), a);  // the first by default
        LoadOptions o;
        o.array = "second";
        expect_same_voxels(load_volume(p, o), b);
        o.array = "third";
        expect_load_error(p, "no PointData array named 'third' (it has 'first', 'second')", o);
    }
    const fs::path p = put("cli.vti", vti({array_of(a, "first"), array_of(b, "second")}, dims, {}));
    const auto r = run_cli("info " + p.string() + " --array second");
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("float32"), std::string::npos) << r.out;
    const auto bad = run_cli("info " + (dir_ / "x_2x2x2_uint8.raw").string() + " --array second");
    EXPECT_EQ(bad.status, 2);
    EXPECT_NE(bad.err.find("only for .vti files"), std::string::npos) << bad.err;
}

TEST_F(Vti, BadFilesAreRefusedClearly) {
    const Dims dims{8, 6, 4};
    const Volume v = ramp(ScalarType::Int16, dims);
    const VtiArray good = array_of(v, "density");
    VtiArray vector3 = array_of(ramp(ScalarType::Int16, {8 * 3, 6, 4}), "velocity");
    vector3.components = 3;
    VtiArray u32 = good;
    u32.type = "UInt32";
    u32.bytes += u32.bytes;
    u32.width = 4;

    const auto replace = [](std::string s, const std::string& from, const std::string& to) {
        const std::size_t at = s.find(from);
        EXPECT_NE(at, std::string::npos) << from;
        return at == std::string::npos ? s : s.replace(at, from.size(), to);
    };
    const std::string raw = vti({good}, dims, {});
    const std::string zraw = vti({good}, dims, {.zlib = true});
    const std::string b64 = vti({good}, dims, {.format = "binary"});
    const std::string zb64 = vti({good}, dims, {.format = "binary", .zlib = true});
    const auto appended_at = [](const std::string& file) { return file.find("\n   _") + 5; };  // after the '_'
    const std::size_t data_at = appended_at(zraw);
    std::string broken_zlib = zraw;
    const std::size_t first_block = data_at + 4 * (3 + (v.byte_size() + 99) / 100);
    broken_zlib[first_block + 2] = static_cast<char>(~broken_zlib[first_block + 2]);  // inside the deflate stream
    std::string bad_zlib_header = zraw;
    bad_zlib_header[data_at + 4] = 7;  // block size 7: does not add up

    const std::vector<std::pair<std::string, std::string>> cases = {
        {raw.substr(0, raw.size() / 2), "truncated"},                             // cut inside the XML
        {raw.substr(0, appended_at(raw) + 40), "truncated"},                         // cut inside the appended bytes
        {zraw.substr(0, zraw.size() - 60), "truncated"},                          // cut inside a zlib block
        {vti({vector3}, dims, {}), "3 channels: pick one with --channel C"},      // components, none picked
        {vti({u32}, dims, {}), "unsupported VTK data type 'UInt32'"},             // no kdskip type for it
        {replace(raw, "<DataArray", "<Skip"), "no PointData arrays"},             // no array at all
        {replace(b64, "binary\">\n        g", "binary\">\n        *"), "bad base64 data"},  // not base64
        {replace(zb64, "==", "=A"), "bad base64 data"},                           // misplaced padding
        {broken_zlib, "bad zlib data in block 0"},                                // corrupt deflate stream
        {bad_zlib_header, "bad zlib block header"},                               // blocks do not add up
        {replace(raw, "ImageData\" version", "RectilinearGrid\" version"), "kdskip reads ImageData"},
        {replace(raw, "LittleEndian", "MiddleEndian"), "bad byte_order"},
        {replace(raw, "UInt32\">", "UInt16\">"), "bad header_type"},
        {replace(zraw, "vtkZLibDataCompressor", "vtkLZ4DataCompressor"), "unsupported compressor"},
        {replace(raw, "WholeExtent=\"0 7", "WholeExtent=\"0 8"), "is not the WholeExtent"},
        {replace(raw, "</Piece>", "</Piece><Piece Extent=\"0 7 0 5 0 3\"></Piece>"), "in 2 pieces"},
        {replace(raw, "\n   _", "\n   x"), "does not start with '_'"},
        {replace(raw, "<AppendedData encoding=\"raw\">", "<Other>"), "malformed XML"},
        {replace(vti({good}, dims, {.format = "ascii"}), "-32768", "-32769"), "bad ascii value '-32769'"},
        {replace(vti({good}, dims, {.format = "ascii"}), "-32768", ""), "holds 191 values, expected 192"},
        {"<html><body>no</body></html>", "not a VTK XML file"},
        {"", "expected a VTK XML file"},
    };
    for (std::size_t i = 0; i < cases.size(); ++i) {
        const auto& [bytes, word] = cases[i];
        SCOPED_TRACE(word);
        const fs::path p = put("bad" + std::to_string(i) + ".vti", bytes);
        expect_load_error(p, word);
        if (word.find("--channel") != std::string::npos) continue;  // (info shows the channels)
        const auto r = run_cli("info " + p.string());
        EXPECT_EQ(r.status, 2) << r.err;
        EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    }
}

// --- channels and time steps: read exactly the one picked ---------------------

// uint16 values 0, 1, 2, ...: every element of a file tells where it lay.
std::vector<std::uint16_t> counting(std::size_t n) {
    std::vector<std::uint16_t> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<std::uint16_t>(i * 7 + 3);
    return v;
}

std::string le_bytes(const std::vector<std::uint16_t>& v) {
    std::string s;
    for (std::uint16_t x : v) s += static_cast<char>(x & 0xff), s += static_cast<char>(x >> 8);
    return s;
}

// The volume must be dims, its voxel (x, y, z) element first + x*sx + y*sy + z*sz of `all`.
void expect_plane(const Volume& got, const Dims& dims, const std::vector<std::uint16_t>& all, std::uint64_t first,
                  std::uint64_t sx, std::uint64_t sy, std::uint64_t sz) {
    ASSERT_EQ(got.dims(), dims);
    ASSERT_EQ(got.type(), ScalarType::UInt16);
    const std::uint16_t* p = got.as<std::uint16_t>();
    std::int64_t wrong = 0;
    for (std::int64_t z = 0; z < dims[2]; ++z)
        for (std::int64_t y = 0; y < dims[1]; ++y)
            for (std::int64_t x = 0; x < dims[0]; ++x)
                wrong += *p++ != all[first + std::uint64_t(x) * sx + std::uint64_t(y) * sy + std::uint64_t(z) * sz];
    EXPECT_EQ(wrong, 0) << "voxels not of the picked plane";
}

LoadOptions pick(std::int64_t channel, std::int64_t time) {
    LoadOptions o;
    o.channel = channel;
    o.time = time;
    return o;
}

class Axes : public testing::TempDirTest {};

TEST_F(Axes, NrrdKindsMakeChannelAndTimeAxesAnywhere) {
    // sizes fastest first; the kinds; the strides of x, y, z and of c and t.
    struct Case {
        const char* sizes;
        const char* kinds;
        std::array<std::uint64_t, 5> stride;  // x, y, z, c, t (0: none)
        std::int64_t channels, times;
        const char* axes;
    };
    const Case cases[] = {
        {"3 5 4 2 2", "vector domain domain domain time", {3, 15, 60, 1, 120}, 3, 2, "t 2, z 2, y 4, x 5, c 3"},
        {"5 4 2 3", "domain domain domain time", {1, 5, 20, 0, 40}, 1, 3, "t 3, z 2, y 4, x 5"},
        {"5 4 2 3", "space space space RGB-color", {1, 5, 20, 40, 0}, 3, 1, "c 3, z 2, y 4, x 5"},
        {"5 4 3 2", "domain domain time domain", {1, 5, 60, 0, 20}, 1, 3, "z 2, t 3, y 4, x 5"},
        {"1 5 4 2 2", "stub domain domain domain list", {1, 5, 20, 40, 0}, 2, 1, "c 2, z 2, y 4, x 5"},
    };
    for (const Case& c : cases)
        for (const char* encoding : {"raw", "gzip"}) {
            SCOPED_TRACE(std::string(c.kinds) + " " + encoding);
            std::size_t n = 1;
            for (std::string_view w = c.sizes; !w.empty();) {
                const std::size_t sp = w.find(' ');
                n *= std::stoul(std::string(w.substr(0, sp)));
                w = sp == std::string_view::npos ? std::string_view() : w.substr(sp + 1);
            }
            const auto all = counting(n);
            const std::string body = std::string(encoding) == "gzip" ? testing::gzip(le_bytes(all)) : le_bytes(all);
            const fs::path p = write(std::string("k") + std::to_string(&c - cases) + encoding + ".nrrd",
                                     "NRRD0004\ntype: uint16\ndimension: " + std::to_string(std::count(c.sizes, c.sizes + std::strlen(c.sizes), ' ') + 1) +
                                         "\nsizes: " + c.sizes + "\nkinds: " + c.kinds + "\nendian: little\nencoding: " +
                                         encoding + "\n\n" + body);
            const VolumeFileInfo info = inspect_volume(p);
            EXPECT_EQ(info.axes_text(), c.axes);
            const Dims dims = info.dims();
            if (c.channels > 1 || c.times > 1) expect_load_error(p, c.channels > 1 ? "--channel C" : "--time T");
            for (std::int64_t ch = 0; ch < c.channels; ++ch)
                for (std::int64_t t = 0; t < c.times; ++t)
                    expect_plane(load_volume(p, pick(ch, t)), dims, all, ch * c.stride[3] + t * c.stride[4], c.stride[0],
                                 c.stride[1], c.stride[2]);
            // Parts of a plain file: only where the plane is one block.
            const auto located = locate_voxels(p, pick(c.channels - 1, c.times - 1));
            const bool block = c.stride[0] == 1 && c.stride[1] == 5 && c.stride[2] == 20;
            EXPECT_EQ(located.has_value(), block && std::string(encoding) == "raw");
            if (located)
                expect_plane(read_voxel_box(*located, {0, 0, 0}, dims), dims, all,
                             (c.channels - 1) * c.stride[3] + (c.times - 1) * c.stride[4], 1, 5, 20);
        }
    const std::string data = le_bytes(counting(5 * 4 * 2 * 3));
    const auto header = [&](const std::string& sizes, const std::string& extra) {
        return "NRRD0004\ntype: uint16\ndimension: " + std::to_string(std::count(sizes.begin(), sizes.end(), ' ') + 1) +
               "\nsizes: " + sizes + "\nendian: little\nencoding: raw\n" + extra + "\n" + data;
    };
    expect_load_error(write("nokinds.nrrd", header("5 4 2 3", "")), "4-D NRRD without kinds: say which axis is channel or time");
    expect_load_error(write("twoc.nrrd", header("5 4 2 3 2", "kinds: vector domain domain domain list\n")), "are both channel axes");
    expect_load_error(write("unknown.nrrd", header("5 4 2 3", "kinds: domain domain domain banana\n")), "unknown NRRD kind 'banana'");
    expect_load_error(write("count.nrrd", header("5 4 2 3", "kinds: domain domain domain\n")), "do not give 4 values");
    expect_load_error(write("flat.nrrd", header("5 4 6", "kinds: domain domain vector\n")), "2 space axes");
    expect_load_error(write("short.nrrd", header("5 4 2 4", "kinds: domain domain domain time\n")), "truncated", pick(0, 0));
    // The spacing of the space axes, whichever the other axes are.
    const fs::path spaced = write("spaced.nrrd", header("3 5 4 2", "kinds: 3-vector domain domain domain\n"
                                                       "space directions: none (0.5,0,0) (0,0.25,0) (0,0,4)\n"));
    EXPECT_EQ(inspect_volume(spaced).spacing, (std::array<double, 3>{0.5, 0.25, 4}));
}

// A little-endian NIfTI-1 file of uint16 voxels: dim[0..] `dim`, pixdim 0.5, 0.75, 2; xyzt_units mm.
std::string nifti_uint16(const std::vector<std::int16_t>& dim, const std::string& data) {
    std::string h(352, '\0');
    const auto put = [&](std::size_t off, auto v) { std::memcpy(h.data() + off, &v, sizeof v); };
    put(0, std::int32_t{348});
    put(40, static_cast<std::int16_t>(dim.size()));
    for (std::size_t i = 0; i < dim.size(); ++i) put(42 + 2 * i, dim[i]);
    put(70, std::int16_t{512});
    put(72, std::int16_t{16});
    put(76, 1.0f), put(80, 0.5f), put(84, 0.75f), put(88, 2.0f);
    put(108, 352.0f);
    h[123] = 2;  // mm
    std::memcpy(h.data() + 344, "n+1\0", 4);
    return h + data;
}

TEST_F(Axes, NiftiTimeStepsAndComponentsReadAlone) {
    const std::size_t volume = 5 * 4 * 3;
    const auto all = counting(volume * 3 * 2);
    for (const char* name : {"five.nii", "five.nii.gz"}) {
        SCOPED_TRACE(name);
        const std::string file = nifti_uint16({5, 4, 3, 3, 2}, le_bytes(all));
        const fs::path p = write(name, std::string(name).ends_with(".gz") ? testing::gzip(file) : file);
        const VolumeFileInfo info = inspect_volume(p);
        EXPECT_EQ(info.format, "NIfTI-1");
        EXPECT_EQ(info.axes_text(), "c 2, t 3, z 3, y 4, x 5");
        EXPECT_EQ(info.spacing, (std::array<double, 3>{0.5, 0.75, 2}));
        EXPECT_EQ(info.details, std::vector<std::string>{"spacing in mm"});
        expect_load_error(p, "2 channels: pick one with --channel C (Python: channel=), C from 0 to 1; and 3 time steps");
        for (std::int64_t c = 0; c < 2; ++c)
            for (std::int64_t t = 0; t < 3; ++t) {
                const Volume v = load_volume(p, pick(c, t));
                expect_plane(v, {5, 4, 3}, all, (std::uint64_t(c) * 3 + std::uint64_t(t)) * volume, 1, 5, 20);
                EXPECT_EQ(v.spacing(), (std::array<double, 3>{0.5, 0.75, 2}));
            }
        expect_load_error(p, "--time 3 is not one of its 3 time steps", pick(0, 3));
        // The file must hold every volume, not only the one picked.
        const std::string cut = file.substr(0, file.size() - 2);
        const fs::path q = write(std::string("cut_") + name, std::string(name).ends_with(".gz") ? testing::gzip(cut) : cut);
        expect_load_error(q, "truncated", pick(0, 0));
    }
    // A time step of a plain file is found in place (kdskip-mpi reads its bricks).
    const fs::path p = write("four.nii", nifti_uint16({5, 4, 3, 3}, le_bytes(counting(volume * 3))));
    const auto located = locate_voxels(p, pick(0, 2));
    ASSERT_TRUE(located);
    EXPECT_EQ(located->offset, 352 + 2 * volume * 2);
    expect_load_error(write("six.nii", nifti_uint16({5, 4, 3, 1, 1, 2}, le_bytes(all))), "dim[6] is 2");
    const auto r = run_cli("build " + p.string() + " --alpha-range 1:2");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("NIfTI-1 with 3 time steps: pick one with --time T"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST_F(Axes, TiffImageJHyperstackAndOmeXmlPickPages) {
    // 12 pages of 6 x 5: ImageJ's order t, z, c (c fastest).
    const Volume pages = ramp(ScalarType::UInt16, {6, 5, 12});
    const auto page = [&](std::int64_t i) { return pages.as<std::uint16_t>() + i * 30; };
    const auto expect_pages = [&](const Volume& got, const std::vector<std::int64_t>& which) {
        ASSERT_EQ(got.dims(), (Dims{6, 5, std::int64_t(which.size())}));
        for (std::size_t z = 0; z < which.size(); ++z)
            EXPECT_EQ(std::memcmp(got.as<std::uint16_t>() + z * 30, page(which[z]), 60), 0) << "slice " << z;
    };
    write_tiff(dir_ / "hyper.tif", pages, 0, 12, {},
               "ImageJ=1.53t\nimages=12\nchannels=2\nslices=3\nframes=2\nhyperstack=true\nunit=micron\nspacing=1.5\n", 4.0f);
    const VolumeFileInfo info = inspect_volume(dir_ / "hyper.tif");
    EXPECT_EQ(info.format, "TIFF (ImageJ hyperstack)");
    EXPECT_EQ(info.axes_text(), "t 2, z 3, c 2, y 5, x 6");
    EXPECT_EQ(info.spacing, (std::array<double, 3>{0.25, 0.5, 1.5}));
    EXPECT_EQ(info.details, std::vector<std::string>{"spacing in \u00b5m"});
    expect_load_error(dir_ / "hyper.tif", "2 channels: pick one with --channel C");
    for (std::int64_t t = 0; t < 2; ++t)
        for (std::int64_t c = 0; c < 2; ++c)
            expect_pages(load_volume(dir_ / "hyper.tif", pick(c, t)), {(t * 3 + 0) * 2 + c, (t * 3 + 1) * 2 + c, (t * 3 + 2) * 2 + c});
    write_tiff(dir_ / "lying.tif", pages, 0, 12, {}, "ImageJ=1.53t\nimages=24\nchannels=2\nslices=12\n");
    expect_load_error(dir_ / "lying.tif", "ImageJ says 24 images, the file has 12 pages");
    write_tiff(dir_ / "sum.tif", pages, 0, 12, {}, "ImageJ=1.53t\nimages=12\nchannels=2\nslices=5\n");
    expect_load_error(dir_ / "sum.tif", "which is not its images=12");

    // OME-XML: DimensionOrder XYZTC (c slowest), the planes of c 1 stored first (TiffData).
    const auto ome = [](const std::string& pixels, const std::string& tiff_data) {
        return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" "
               "UUID=\"urn:uuid:42\"><Image ID=\"Image:0\" Name=\"cells\"><Pixels ID=\"Pixels:0\" Type=\"uint16\" SizeX=\"6\" "
               "SizeY=\"5\" " + pixels + ">" + tiff_data + "</Pixels></Image></OME>";
    };
    const std::string pixels = "DimensionOrder=\"XYZTC\" SizeZ=\"3\" SizeT=\"2\" SizeC=\"2\" PhysicalSizeX=\"0.5\" "
                               "PhysicalSizeY=\"0.5\" PhysicalSizeZ=\"2\" PhysicalSizeZUnit=\"mm\"";
    const std::string mapped = ome(pixels, "<TiffData IFD=\"6\" PlaneCount=\"6\"/><TiffData FirstC=\"1\" IFD=\"0\" "
                                           "PlaneCount=\"6\"><UUID FileName=\"ome.tif\">urn:uuid:42</UUID></TiffData>");
    write_tiff(dir_ / "ome.tif", pages, 0, 12, {}, mapped.c_str());
    const VolumeFileInfo o = inspect_volume(dir_ / "ome.tif");
    EXPECT_EQ(o.format, "OME-TIFF");
    EXPECT_EQ(o.axes_text(), "c 2, t 2, z 3, y 5, x 6");
    EXPECT_EQ(o.spacing, (std::array<double, 3>{0.5, 0.5, 2000}));  // mm and µm: in µm
    for (std::int64_t t = 0; t < 2; ++t) {
        expect_pages(load_volume(dir_ / "ome.tif", pick(0, t)), {6 + t * 3, 7 + t * 3, 8 + t * 3});
        expect_pages(load_volume(dir_ / "ome.tif", pick(1, t)), {t * 3, 1 + t * 3, 2 + t * 3});
    }
    const std::pair<std::string, std::string> bad[] = {
        {ome(pixels, "<TiffData IFD=\"0\" PlaneCount=\"6\"/>"), "map no IFD to the plane of z 0, c 1, t 0"},
        {ome(pixels, "<TiffData><UUID FileName=\"other.ome.tif\">urn:uuid:7</UUID></TiffData>"), "several files"},
        {ome("DimensionOrder=\"XYZTC\" SizeZ=\"12\" SizeT=\"1\" SizeC=\"1\" PhysicalSizeX=\"1\" PhysicalSizeXUnit=\"reference frame\"", ""),
         "PhysicalSizeXUnit 'reference frame' is not a length"},
        {ome("DimensionOrder=\"XYZTC\" SizeZ=\"6\" SizeT=\"1\" SizeC=\"1\"", ""), "OME-XML says 6 planes"},
        {ome("DimensionOrder=\"ZYXCT\" SizeZ=\"12\" SizeT=\"1\" SizeC=\"1\"", ""), "DimensionOrder 'ZYXCT'"},
        {"<?xml version=\"1.0\"?><OME><Image><Pixels", "malformed OME-XML"},
        {"<?xml version=\"1.0\"?><OME><BinaryOnly MetadataFile=\"a.companion.ome\"/></OME>", "BinaryOnly"},
    };
    for (std::size_t i = 0; i < std::size(bad); ++i) {
        SCOPED_TRACE(bad[i].second);
        const fs::path p = dir_ / ("bad_ome" + std::to_string(i) + ".tif");
        write_tiff(p, pages, 0, 12, {}, bad[i].first.c_str());
        expect_load_error(p, bad[i].second);
    }
    // Two images: listed by inspect, refused by load.
    const std::string two = "<?xml version=\"1.0\"?><OME><Image Name=\"a\"><Pixels DimensionOrder=\"XYZCT\" Type=\"uint16\" "
                            "SizeX=\"6\" SizeY=\"5\" SizeZ=\"6\" SizeC=\"1\" SizeT=\"1\"/></Image><Image Name=\"b\"><Pixels "
                            "DimensionOrder=\"XYZCT\" Type=\"uint16\" SizeX=\"6\" SizeY=\"5\" SizeZ=\"6\" SizeC=\"1\" SizeT=\"1\"/></Image></OME>";
    write_tiff(dir_ / "two.tif", pages, 0, 12, {}, two.c_str());
    const VolumeFileInfo t = inspect_volume(dir_ / "two.tif");
    EXPECT_TRUE(t.axes.empty());
    ASSERT_EQ(t.details.size(), 2u);
    EXPECT_EQ(t.details[1], "image 1: 'b', 6 x 5 x 6, 1 channels, 1 time steps");
    expect_load_error(dir_ / "two.tif", "OME-TIFF with 2 images (series)");
}

TEST_F(Vti, ComponentsAreChannels) {
    const Dims dims{5, 4, 3};
    const Volume all = ramp(ScalarType::UInt16, {2 * 5, 4, 3});  // components interleaved
    std::vector<std::uint16_t> values(all.as<std::uint16_t>(), all.as<std::uint16_t>() + all.voxel_count());
    VtiArray a = array_of(all, "velocity");
    a.components = 2;
    for (const VtiStyle& st : {VtiStyle{.format = "ascii"}, VtiStyle{.format = "binary", .zlib = true},
                               VtiStyle{.format = "appended", .encoding = "raw"}}) {
        SCOPED_TRACE(st.format);
        const fs::path p = put("c_" + st.format + ".vti", vti({a}, dims, st));
        EXPECT_EQ(inspect_volume(p).axes_text(), "z 3, y 4, x 5, c 2");
        expect_load_error(p, "VTK image data with 2 channels: pick one with --channel C");
        for (std::int64_t c = 0; c < 2; ++c) {
            const Volume v = load_volume(p, pick(c, 0));
            expect_plane(v, dims, values, std::uint64_t(c), 2, 10, 40);
            EXPECT_EQ(v.spacing(), (std::array<double, 3>{0.5, 1, 2}));
        }
    }
}

// --- resample's outputs read back -------------------------------------------

class ResampleOutput : public testing::TempDirTest {};

TEST_F(ResampleOutput, NrrdAndNamedRawReadBackWithTheSameValues) {
    const std::string in = blobs({24, 20, 16}, 3, 5);
    const fs::path nrrd = dir_ / "small.nrrd", raw = dir_ / "small_12x10x8_uint8.raw";
    ASSERT_EQ(run_cli("resample " + in + " " + nrrd.string() + " --dims 12,10,8").status, 0);
    ASSERT_EQ(run_cli("resample " + in + " " + raw.string() + " --dims 12,10,8").status, 0);
    const Volume a = load_volume(nrrd), b = load_volume(raw);
    EXPECT_EQ(a.dims(), (Dims{12, 10, 8}));
    expect_same_voxels(a, b);
    EXPECT_EQ(a.spacing(), load_volume(in).spacing());

    // A raw name that cannot be read back is refused, with the name it needs.
    const auto r = run_cli("resample " + in + " " + (dir_ / "small.raw").string() + " --dims 12,10,8");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("did you mean " + (dir_ / "small_12x10x8_uint8.raw").string() + "?"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "small.raw"));
    const auto again = run_cli("resample " + in + " " + nrrd.string() + " --dims 12,10,8");
    EXPECT_EQ(again.status, 2);
    EXPECT_NE(again.err.find("already exists"), std::string::npos) << again.err;
}

TEST_F(ResampleOutput, SaveVolumeKeepsEveryTypeAndSpacingInNrrd) {
    for (ScalarType t : kAllTypes) {
        Volume v = ramp(t, {5, 4, 3});
        v.set_spacing({0.1, 2.5, 1.0 / 3});
        const fs::path p = dir_ / ("v_" + std::string(scalar_name(t)) + ".nrrd");
        save_volume(v, p);
        const Volume got = load_volume(p);
        expect_same_voxels(got, v);
        EXPECT_EQ(got.spacing(), v.spacing());
        EXPECT_THROW(save_volume(v, p), Error);  // never over an existing file
    }
    const Volume v = ramp(ScalarType::UInt8, {5, 4, 3});
    EXPECT_THROW(save_volume(v, dir_ / "plain.raw"), Error);
    EXPECT_THROW(save_volume(v, dir_ / "v_5x4x4_uint8.raw"), Error);
    EXPECT_THROW(save_volume(v, dir_ / "v_5x4x3_int8.raw"), Error);
    save_volume(v, dir_ / "v_5x4x3_uint8.raw.gz");
    expect_same_voxels(load_volume(dir_ / "v_5x4x3_uint8.raw.gz"), v);
}

}  // namespace
}  // namespace kdskip
