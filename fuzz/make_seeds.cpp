// SPDX-License-Identifier: Apache-2.0
// Writes the seed corpora of the fuzz targets, generated (nothing copied
// from real data): fuzz_make_seeds OUT_DIR makes OUT_DIR/<target>/ with small
// valid inputs of every kind each target reads, from the library's own
// procedural volumes, writers and builders.
#include <blosc.h>
#include <gdcmImageChangeTransferSyntax.h>
#include <gdcmImageReader.h>
#include <gdcmImageWriter.h>
#include <gdcmTrace.h>
#include <hdf5.h>
#include <tiffio.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <iterator>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/transfer_function.hpp"
#include "kdskip/tree.hpp"

namespace fs = std::filesystem;
using namespace kdskip;

namespace {

fs::path out_dir;

void seed(const std::string& target, const std::string& name, const std::string& bytes) {
    const fs::path dir = out_dir / target;
    fs::create_directories(dir);
    std::ofstream(dir / name, std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string bytes_of(const Volume& v) { return std::string(reinterpret_cast<const char*>(v.data()), v.byte_size()); }

std::string gzip(const std::string& in) {
    uLongf n = compressBound(static_cast<uLong>(in.size())) + 32;
    std::string out(n, '\0');
    z_stream zs{};
    deflateInit2(&zs, 9, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
    zs.avail_in = static_cast<uInt>(in.size());
    zs.next_out = reinterpret_cast<Bytef*>(out.data());
    zs.avail_out = static_cast<uInt>(out.size());
    deflate(&zs, Z_FINISH);
    out.resize(zs.total_out);
    deflateEnd(&zs);
    return out;
}

// A little-endian NIfTI-1 header (348 bytes, at the fixed offsets of
// nifti1.h), padded to vox_offset 352, then the voxels.
std::string nifti(const Volume& v, std::int16_t datatype, std::int16_t times = 1) {
    std::string s(352, '\0');
    const auto put = [&](std::size_t off, auto value) {
        std::memcpy(s.data() + off, &value, sizeof value);  // the host is little-endian (x86-64)
    };
    put(0, std::int32_t{348});
    put(40, static_cast<std::int16_t>(times > 1 ? 4 : 3));
    for (int a = 0; a < 3; ++a) put(42 + 2 * a, static_cast<std::int16_t>(v.dims()[a]));
    put(48, times);  // dim[4]: the volume repeated as time steps
    put(70, datatype);
    put(72, static_cast<std::int16_t>(8 * scalar_size(v.type())));
    for (int a = 0; a < 4; ++a) put(76 + 4 * a, 1.0f);
    put(108, 352.0f);
    put(112, 1.0f);
    std::memcpy(s.data() + 344, "n+1\0", 4);
    for (std::int16_t t = 0; t < times; ++t) s += bytes_of(v);
    return s;
}

std::string nrrd(const Volume& v, const std::string& type, const std::string& encoding, const std::string& extra) {
    const auto& d = v.dims();
    const std::string header = "NRRD0004\n# fuzz seed\ntype: " + type + "\ndimension: 3\nsizes: " +
                               std::to_string(d[0]) + " " + std::to_string(d[1]) + " " + std::to_string(d[2]) +
                               "\nendian: little\nencoding: " + encoding + "\n" + extra;
    return header + "\n" + (encoding == "raw" ? bytes_of(v) : gzip(bytes_of(v)));
}

// A TIFF of the volume's slices (one page each) as libtiff writes it, read
// back as bytes: strips of 3 rows, or 16x16 tiles, in `compression`.
std::string tiff_file(const Volume& v, std::uint16_t compression, bool tiled,
                      const char* description = "ImageJ=1.11a\nspacing=2.5\n") {
    const fs::path path = out_dir / "seed.tif";
    TIFF* tif = TIFFOpen(path.c_str(), "w");
    if (!tif) return {};
    const auto& d = v.dims();
    const std::size_t sample = scalar_size(v.type());
    for (std::int64_t z = 0; z < d[2]; ++z) {
        TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, std::uint32_t(d[0]));
        TIFFSetField(tif, TIFFTAG_IMAGELENGTH, std::uint32_t(d[1]));
        TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, std::uint16_t(8 * sample));
        TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_UINT);
        TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
        TIFFSetField(tif, TIFFTAG_COMPRESSION, compression);
        if (z == 0) TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, description);
        const auto* slice = reinterpret_cast<const unsigned char*>(v.data()) + std::size_t(z * d[0] * d[1]) * sample;
        std::vector<unsigned char> buf;
        if (tiled) {
            TIFFSetField(tif, TIFFTAG_TILEWIDTH, 16u);
            TIFFSetField(tif, TIFFTAG_TILELENGTH, 16u);
            for (std::uint32_t y = 0; y < d[1]; y += 16)
                for (std::uint32_t x = 0; x < d[0]; x += 16) {
                    buf.assign(16 * 16 * sample, 0);
                    for (std::uint32_t r = 0; r < 16 && y + r < d[1]; ++r)
                        std::memcpy(&buf[r * 16 * sample], slice + ((y + r) * d[0] + x) * sample,
                                    std::min<std::size_t>(16, std::size_t(d[0] - x)) * sample);
                    TIFFWriteTile(tif, buf.data(), x, y, 0, 0);
                }
        } else {
            TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, 3u);
            for (std::uint32_t y = 0; y < d[1]; ++y) {
                buf.assign(slice + y * d[0] * sample, slice + (y + 1) * d[0] * sample);
                TIFFWriteScanline(tif, buf.data(), y, 0);
            }
        }
        TIFFWriteDirectory(tif);
    }
    TIFFClose(tif);
    std::ifstream in(path, std::ios::binary);
    std::string out((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    fs::remove(path);
    return out;
}

std::string le64(std::uint64_t v) {
    std::string out(8, '\0');
    for (int i = 0; i < 8; ++i) out[std::size_t(i)] = static_cast<char>(v >> (8 * i));
    return out;
}

std::string zlib_block(const std::string& in) {
    uLongf n = compressBound(static_cast<uLong>(in.size()));
    std::string out(n, '\0');
    compress2(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(in.data()), static_cast<uLong>(in.size()), 9);
    out.resize(n);
    return out;
}

// A .vti of a 4x4x4 UInt8 array in `format`, the appended bytes `appended`.
std::string vti(const std::string& format, const std::string& inline_text, const std::string& appended, bool zlib,
                int components = 1) {
    std::string xml = "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                      "header_type=\"UInt64\"" + std::string(zlib ? " compressor=\"vtkZLibDataCompressor\"" : "") +
                      ">\n<ImageData WholeExtent=\"0 3 0 3 0 3\" Origin=\"0 0 0\" Spacing=\"0.5 1 2\">\n"
                      "<Piece Extent=\"0 3 0 3 0 3\">\n<PointData Scalars=\"v\">\n<DataArray type=\"UInt8\" Name=\"v\" NumberOfComponents=\"" +
                      std::to_string(components) + "\" format=\"" + format + "\"";
    if (format == "appended")
        return xml + " offset=\"0\"/>\n</PointData>\n</Piece>\n</ImageData>\n<AppendedData encoding=\"raw\">\n_" +
               appended + "\n</AppendedData>\n</VTKFile>\n";
    return xml + ">\n" + inline_text + "\n</DataArray>\n</PointData>\n</Piece>\n</ImageData>\n</VTKFile>\n";
}

// A MetaImage file: header, then the data (or ElementDataFile naming others).
std::string metaimage(const std::string& dims, const std::string& type, const std::string& extra, const std::string& data,
                      const std::string& payload) {
    const auto n = std::count(dims.begin(), dims.end(), ' ') + 1;
    return "ObjectType = Image\nNDims = " + std::to_string(n) + "\nBinaryData = True\nBinaryDataByteOrderMSB = False\n" +
           (n == 3 ? "TransformMatrix = 1 0 0 0 1 0 0 0 1\nElementSpacing = 1 1.5 2\n" : "ElementSpacing = 1 1.5 2 1\n") +
           "DimSize = " + dims + "\nElementType = " + type + "\n" + extra + "ElementDataFile = " + data + "\n" + payload;
}

std::string zlib_of(const std::string& in) {
    uLongf n = compressBound(static_cast<uLong>(in.size()));
    std::string out(n, '\0');
    compress(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(in.data()), static_cast<uLong>(in.size()));
    out.resize(n);
    return out;
}

// A small HDF5 file written with the C API (as h5py writes them): the
// dataset /v of `v` (z, y, x), chunked and compressed if `chunk`, with
// h5py's dimension labels (DIMENSION_LABELS, variable-length strings) and
// element_size_um when given; plus a group holding a second dataset if
// `group`.
std::string hdf5_file(const Volume& v, hid_t type, bool chunk, const std::vector<const char*>& labels, bool group) {
    const fs::path path = out_dir / "seed.h5";
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const auto& d = v.dims();
    std::vector<hsize_t> shape{hsize_t(d[2]), hsize_t(d[1]), hsize_t(d[0])};
    if (labels.size() == 4) shape.insert(shape.begin(), 1);  // a time axis of one step
    const hid_t space = H5Screate_simple(int(shape.size()), shape.data(), nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    if (chunk) {
        std::vector<hsize_t> c(shape);
        c.back() = std::max<hsize_t>(1, c.back() / 2);
        H5Pset_chunk(dcpl, int(c.size()), c.data());
        H5Pset_shuffle(dcpl);
        H5Pset_deflate(dcpl, 6);
    }
    const hid_t dset = H5Dcreate2(file, "v", type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    if (!labels.empty()) {
        const hid_t str = H5Tcopy(H5T_C_S1);
        H5Tset_size(str, H5T_VARIABLE);
        const hsize_t n = labels.size();
        const hid_t lspace = H5Screate_simple(1, &n, nullptr);
        const hid_t attr = H5Acreate2(dset, "DIMENSION_LABELS", str, lspace, H5P_DEFAULT, H5P_DEFAULT);
        H5Awrite(attr, str, labels.data());
        H5Aclose(attr);
        H5Sclose(lspace);
        H5Tclose(str);
    }
    const double size_um[3] = {2.0, 1.5, 1.0};  // z, y, x
    const hsize_t three = 3;
    const hid_t aspace = H5Screate_simple(1, &three, nullptr);
    const hid_t attr = H5Acreate2(dset, "element_size_um", H5T_IEEE_F64LE, aspace, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(attr, H5T_NATIVE_DOUBLE, size_um);
    H5Aclose(attr);
    H5Sclose(aspace);
    if (group) {
        const hid_t g = H5Gcreate2(file, "group", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        const hid_t other = H5Dcreate2(g, "data", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        H5Dwrite(other, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
        H5Dclose(other);
        H5Gclose(g);
    }
    H5Dclose(dset);
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Fclose(file);
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    fs::remove(path);
    return bytes;
}

}  // namespace

// A DICOM file written by hand: preamble, "DICM", the file meta group and
// a CT image's data set in Explicit VR Little Endian (or, `implicit`, the
// data set in Implicit VR): `frames` frames of the volume's 16-bit slices.
std::string dicom_element(std::uint16_t group, std::uint16_t element, const char* vr, std::string value, bool implicit) {
    if (value.size() % 2) value += (std::strcmp(vr, "UI") == 0 || std::strcmp(vr, "OB") == 0) ? '\0' : ' ';
    const auto le16 = [](std::uint32_t v) { return std::string{char(v & 0xff), char(v >> 8 & 0xff)}; };
    const auto le32 = [&](std::uint32_t v) { return le16(v & 0xffff) + le16(v >> 16); };
    std::string out = le16(group) + le16(element);
    const bool long_form = std::strcmp(vr, "OB") == 0 || std::strcmp(vr, "OW") == 0;
    if (implicit) return out + le32(std::uint32_t(value.size())) + value;
    out += vr;
    out += long_form ? le16(0) + le32(std::uint32_t(value.size())) : le16(std::uint32_t(value.size()));
    return out + value;
}

std::string dicom_us(std::uint16_t v) { return std::string{char(v & 0xff), char(v >> 8)}; }

std::string dicom_file(const Volume& v, bool implicit, bool multiframe) {
    const auto& d = v.dims();
    const std::string syntax = implicit ? "1.2.840.10008.1.2" : "1.2.840.10008.1.2.1";
    std::string meta_body = dicom_element(0x0002, 0x0001, "OB", std::string("\0\1", 2), false) +
                            dicom_element(0x0002, 0x0002, "UI", "1.2.840.10008.5.1.4.1.1.2", false) +
                            dicom_element(0x0002, 0x0003, "UI", "1.2.3.4.5.6.7", false) +
                            dicom_element(0x0002, 0x0010, "UI", syntax, false);
    const std::uint32_t n = std::uint32_t(meta_body.size());
    const std::string meta = dicom_element(0x0002, 0x0000, "UL", std::string{char(n & 0xff), char(n >> 8 & 0xff), char(n >> 16 & 0xff), char(n >> 24)}, false) + meta_body;
    const auto e = [&](std::uint16_t g, std::uint16_t el, const char* vr, const std::string& value) {
        return dicom_element(g, el, vr, value, implicit);
    };
    std::string ds = e(0x0008, 0x0016, "UI", "1.2.840.10008.5.1.4.1.1.2") + e(0x0008, 0x0018, "UI", "1.2.3.4.5.6.7") +
                     e(0x0008, 0x0060, "CS", "CT") + e(0x0008, 0x103e, "LO", "seed") +
                     e(0x0018, 0x0050, "DS", "2.5") + e(0x0020, 0x000e, "UI", "1.2.3.4.5.6") +
                     e(0x0020, 0x0032, "DS", "-10\\20.5\\3") + e(0x0020, 0x0037, "DS", "1\\0\\0\\0\\1\\0") +
                     e(0x0028, 0x0002, "US", dicom_us(1)) + e(0x0028, 0x0004, "CS", "MONOCHROME2");
    if (multiframe) ds += e(0x0028, 0x0008, "IS", std::to_string(d[2]));
    ds += e(0x0028, 0x0010, "US", dicom_us(std::uint16_t(d[1]))) + e(0x0028, 0x0011, "US", dicom_us(std::uint16_t(d[0]))) +
          e(0x0028, 0x0030, "DS", "0.5\\0.75") + e(0x0028, 0x0100, "US", dicom_us(16)) +
          e(0x0028, 0x0101, "US", dicom_us(12)) + e(0x0028, 0x0102, "US", dicom_us(11)) +
          e(0x0028, 0x0103, "US", dicom_us(0)) + e(0x0028, 0x1052, "DS", "-1024") + e(0x0028, 0x1053, "DS", "1");
    const std::size_t frame_bytes = std::size_t(d[0] * d[1]) * 2;
    std::string pixels = bytes_of(v).substr(0, multiframe ? frame_bytes * std::size_t(d[2]) : frame_bytes);
    for (std::size_t i = 1; i < pixels.size(); i += 2) pixels[i] = char(pixels[i] & 0x0f);  // 12 bits stored
    ds += e(0x7fe0, 0x0010, "OW", pixels);
    return std::string(128, '\0') + "DICM" + meta + ds;
}

// `file` as GDCM rewrites it in RLE Lossless, one of the compressed
// syntaxes GDCM decodes.
std::string dicom_rle(const std::string& file) {
    gdcm::Trace::WarningOff();
    const fs::path in = out_dir / "dicom_in.tmp", out = out_dir / "dicom_out.tmp";
    std::ofstream(in, std::ios::binary | std::ios::trunc).write(file.data(), std::streamsize(file.size()));
    gdcm::ImageReader reader;
    reader.SetFileName(in.c_str());
    if (!reader.Read()) return {};
    gdcm::ImageChangeTransferSyntax change;
    change.SetTransferSyntax(gdcm::TransferSyntax::RLELossless);
    change.SetInput(reader.GetImage());
    if (!change.Change()) return {};
    gdcm::ImageWriter writer;
    writer.SetFile(reader.GetFile());
    writer.SetImage(change.GetOutput());
    writer.SetFileName(out.c_str());
    if (!writer.Write()) return {};
    std::ifstream f(out, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    fs::remove(in);
    fs::remove(out);
    return bytes;
}

// A fuzz_zarr input: the version byte, the metadata's length, the metadata, the chunk.
std::string zarr_input(bool v3, const std::string& meta, const std::string& chunk) {
    return std::string(1, v3 ? '\1' : '\0') + static_cast<char>(meta.size() & 0xFF) + static_cast<char>(meta.size() >> 8) + meta + chunk;
}

std::string zarr_v2(const std::string& dtype, const std::string& compressor) {
    return R"({"zarr_format": 2, "shape": [4, 4, 4], "chunks": [4, 4, 4], "dtype": ")" + dtype +
           R"(", "compressor": )" + compressor + R"(, "fill_value": 0, "order": "C", "filters": null})";
}

std::string zarr_v3(const std::string& type, const std::string& codecs) {
    return R"({"zarr_format": 3, "node_type": "array", "shape": [4, 4, 4], "data_type": ")" + type +
           R"(", "chunk_grid": {"name": "regular", "configuration": {"chunk_shape": [4, 4, 4]}},)"
           R"( "chunk_key_encoding": {"name": "default"}, "fill_value": "NaN", "codecs": [{"name": "bytes",)"
           R"( "configuration": {"endian": "little"}})" + codecs + "]}";
}

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: fuzz_make_seeds OUT_DIR\n");
        return 2;
    }
    out_dir = argv[1];
    const Volume blobs8 = procedural::sparse_blobs({8, 8, 8}, 3, 7);
    const Volume noise16 = procedural::random({16, 8, 4}, ScalarType::UInt16, 0.3, 100, 4000, 0, 3);
    const Volume floats = procedural::random({4, 3, 2}, ScalarType::Float32, 0.5, -1, 1, 0, 5);

    seed("fuzz_raw_name", "plain", "aneurism_256x256x256_uint8.raw");
    seed("fuzz_raw_name", "underscores", "bonsai_hazeremoved_256x256x256_uint8.raw.gz");
    seed("fuzz_raw_name", "float", "/data/x_1x2x3_float64.RAW");

    seed("fuzz_nrrd", "raw_uchar", nrrd(blobs8, "uchar", "raw", "spacings: 1 1.5 2\n"));
    seed("fuzz_nrrd", "gzip_ushort", nrrd(noise16, "unsigned short", "gzip", "space directions: (1,0,0) (0,2,0) (0,0,3)\n"));
    seed("fuzz_nrrd", "float_skip", nrrd(floats, "float", "raw", "byte skip: -1\n"));
    seed("fuzz_nrrd", "detached", "NRRD0005\ntype: uint8\ndimension: 4\nsizes: 1 8 8 8\nencoding: raw\n"
                                  "line skip: 0\nbyte skip: 0\ndata file: data.raw\n");
    // Channels interleaved (fastest), and time steps after z.
    seed("fuzz_nrrd", "vector_time", "NRRD0004\ntype: uint8\ndimension: 5\nsizes: 2 4 4 4 2\nencoding: raw\n"
                                     "kinds: vector domain domain domain time\n"
                                     "space directions: none (1,0,0) (0,1,0) (0,0,2) none\n\n" + std::string(256, '\x05'));
    seed("fuzz_nrrd", "time", "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 4 4 4 3\nencoding: gzip\n"
                              "kinds: domain domain domain time\n\n" + gzip(std::string(192, '\x07')));

    seed("fuzz_nifti", "uint8", nifti(blobs8, 2));
    seed("fuzz_nifti", "uint16", nifti(noise16, 512));
    seed("fuzz_nifti", "float32", nifti(floats, 16));
    seed("fuzz_nifti", "time_steps", nifti(floats, 16, 3));

    seed("fuzz_metaimage", "local_uchar", metaimage("8 8 8", "MET_UCHAR", "", "LOCAL", bytes_of(blobs8)));
    seed("fuzz_metaimage", "zlib_ushort", metaimage("16 8 4", "MET_USHORT", "CompressedData = True\n", "LOCAL", zlib_of(bytes_of(noise16))));
    seed("fuzz_metaimage", "time_channels", metaimage("4 3 2 2", "MET_UCHAR", "ElementNumberOfChannels = 2\n", "LOCAL", std::string(96, '\7')));
    seed("fuzz_metaimage", "detached", metaimage("8 8 8", "MET_UCHAR", "HeaderSize = 0\n", "data.raw", ""));
    seed("fuzz_metaimage", "list", metaimage("8 8 4", "MET_UCHAR", "", "LIST 2D", "s0.raw\ns1.raw\ns2.raw\ns3.raw\n"));
    seed("fuzz_metaimage", "pattern", metaimage("8 8 4", "MET_UCHAR", "", "s%d.raw 0 3 1", ""));

    seed("fuzz_hdf5", "contiguous_uint8", hdf5_file(blobs8, H5T_NATIVE_UCHAR, false, {}, false));
    seed("fuzz_hdf5", "gzip_uint16_groups", hdf5_file(noise16, H5T_NATIVE_USHORT, true, {}, true));
    seed("fuzz_hdf5", "labelled_4d_float", hdf5_file(floats, H5T_NATIVE_FLOAT, true, {"t", "z", "y", "x"}, false));

    seed("fuzz_gzip", "raw_uint8", std::string(1, '\0') + gzip(bytes_of(blobs8)));
    seed("fuzz_gzip", "raw_uint16", std::string(1, '\1') + gzip(bytes_of(noise16)));
    seed("fuzz_gzip", "nii", std::string(1, '\2') + gzip(nifti(floats, 16)));

    for (const auto& [name, compression] : {std::pair{"none", COMPRESSION_NONE}, std::pair{"deflate", COMPRESSION_ADOBE_DEFLATE},
                                             std::pair{"lzw", COMPRESSION_LZW}, std::pair{"packbits", COMPRESSION_PACKBITS}}) {
        seed("fuzz_tiff", std::string("strips_") + name, tiff_file(blobs8, std::uint16_t(compression), false));
        seed("fuzz_tiff", std::string("tiles_") + name, tiff_file(blobs8, std::uint16_t(compression), true));
    }
    seed("fuzz_tiff", "uint16_deflate", tiff_file(noise16, COMPRESSION_ADOBE_DEFLATE, false));
    // 8 pages: an ImageJ hyperstack of 2 time steps, 2 slices, 2 channels;
    // an OME-TIFF of 4 slices and 2 channels (DimensionOrder XYCZT).
    seed("fuzz_tiff", "imagej_hyperstack", tiff_file(blobs8, COMPRESSION_NONE, false,
                                                     "ImageJ=1.53t\nimages=8\nchannels=2\nslices=2\nframes=2\n"
                                                     "hyperstack=true\nunit=micron\nspacing=2.5\n"));
    seed("fuzz_tiff", "ome", tiff_file(blobs8, COMPRESSION_LZW, false,
                                       "<?xml version=\"1.0\" encoding=\"UTF-8\"?><OME xmlns=\"http://www.openmicroscopy.org/"
                                       "Schemas/OME/2016-06\" UUID=\"urn:uuid:1\"><Image ID=\"Image:0\" Name=\"a\"><Pixels "
                                       "ID=\"Pixels:0\" DimensionOrder=\"XYCZT\" Type=\"uint8\" SizeX=\"8\" SizeY=\"8\" "
                                       "SizeC=\"2\" SizeZ=\"4\" SizeT=\"1\" PhysicalSizeX=\"0.25\" PhysicalSizeY=\"0.25\" "
                                       "PhysicalSizeZ=\"1.5\" PhysicalSizeZUnit=\"nm\"><Channel ID=\"Channel:0:0\" "
                                       "SamplesPerPixel=\"1\"/><TiffData IFD=\"0\" PlaneCount=\"4\"/><TiffData IFD=\"4\" "
                                       "FirstZ=\"2\" PlaneCount=\"4\"><UUID FileName=\"input.tif\">urn:uuid:1</UUID>"
                                       "</TiffData></Pixels></Image></OME>"));

    seed("fuzz_dicom", "slice_explicit", dicom_file(noise16, false, false));
    seed("fuzz_dicom", "slice_implicit", dicom_file(noise16, true, false));
    seed("fuzz_dicom", "multiframe", dicom_file(noise16, false, true));
    if (const std::string rle = dicom_rle(dicom_file(noise16, false, true)); !rle.empty())
        seed("fuzz_dicom", "multiframe_rle", rle);
    else
        std::fprintf(stderr, "fuzz_make_seeds: GDCM could not write the RLE seed\n");

    std::string values;
    for (int i = 0; i < 64; ++i) values += std::string(1, static_cast<char>(i * 7));
    std::string ascii;
    for (int i = 0; i < 64; ++i) ascii += std::to_string((i * 7) % 256) + " ";
    seed("fuzz_vti", "ascii", vti("ascii", ascii, "", false));
    seed("fuzz_vti", "appended_raw", vti("appended", "", le64(64) + values, false));
    seed("fuzz_vti", "two_components", vti("appended", "", le64(128) + values + values, false, 2));
    seed("fuzz_vti", "ascii_two_components", vti("ascii", ascii + ascii, "", false, 2));
    // VTK's small-array zlib header: one block of its 32 KiB default, the last (only) one partial.
    const std::string packed = zlib_block(values);
    seed("fuzz_vti", "appended_zlib", vti("appended", "", le64(1) + le64(32768) + le64(64) + le64(packed.size()) + packed, true));
    // Two full blocks of 32 bytes, the first one's stream longer than its block (a corrupt file).
    const std::string long0 = zlib_block(values + values), half1 = zlib_block(values.substr(32));
    seed("fuzz_vti", "appended_zlib_long_block",
         vti("appended", "", le64(2) + le64(32) + le64(0) + le64(long0.size()) + le64(half1.size()) + long0 + half1, true));

    {
        const std::string v8 = bytes_of(blobs8).substr(0, 64), v16 = bytes_of(noise16).substr(0, 128);
        seed("fuzz_zarr", "v2_plain", zarr_input(false, zarr_v2("|u1", "null"), v8));
        seed("fuzz_zarr", "v2_zlib", zarr_input(false, zarr_v2("<i2", R"({"id": "zlib", "level": 9})"), zlib_block(v16)));
        seed("fuzz_zarr", "v2_gzip_be", zarr_input(false, zarr_v2(">u2", R"({"id": "gzip", "level": 9})"), gzip(v16)));
        std::string z(ZSTD_compressBound(v16.size()), '\0');
        z.resize(ZSTD_compress(z.data(), z.size(), v16.data(), v16.size(), 3));
        seed("fuzz_zarr", "v2_zstd", zarr_input(false, zarr_v2("<u2", R"({"id": "zstd", "level": 3})"), z));
        std::string b(v16.size() + BLOSC_MAX_OVERHEAD, '\0');
        b.resize(std::size_t(blosc_compress_ctx(5, 1, 2, v16.size(), v16.data(), b.data(), b.size(), "lz4", 0, 1)));
        seed("fuzz_zarr", "v2_blosc", zarr_input(false, zarr_v2("<i2", R"({"id": "blosc", "cname": "lz4", "shuffle": 1})"), b));
        seed("fuzz_zarr", "v3_zstd", zarr_input(true, zarr_v3("uint16", R"(, {"name": "zstd", "configuration": {"level": 3}})"), z));
        seed("fuzz_zarr", "v3_gzip", zarr_input(true, zarr_v3("int16", R"(, {"name": "gzip"})"), gzip(v16)));
        seed("fuzz_zarr", "v3_missing", zarr_input(true, zarr_v3("float32", ""), ""));
        const std::string f32 = v16 + v16;
        std::uint32_t crc = 0xFFFFFFFFu;  // CRC-32C, bit by bit
        for (const char c : f32) {
            crc ^= static_cast<unsigned char>(c);
            for (int k = 0; k < 8; ++k) crc = crc & 1 ? 0x82F63B78u ^ (crc >> 1) : crc >> 1;
        }
        crc ^= 0xFFFFFFFFu;
        seed("fuzz_zarr", "v3_crc32c", zarr_input(true, zarr_v3("float32", R"(, {"name": "crc32c"})"), f32 + std::string(reinterpret_cast<const char*>(&crc), 4)));
    }

    seed("fuzz_tf_json", "preset", R"([{"Name": "ramp", "Points": [0, 0, 0.5, 0, 100, 1, 0.5, 0],)"
                                   R"( "RGBPoints": [0, 0, 0, 1, 100, 1, 1, 1]}])");
    seed("fuzz_tf_json", "object", R"({"Name": "steps", "Points": [10, 0, 0.5, 0, 10, 0.8, 0.5, 0, 20, 0.8, 0.5, 0, 20.5, 0, 0.5, 0]})");
    seed("fuzz_tf_json", "two", R"([{"Name": "a", "Points": [-1e300, 0, 0.5, 0, 1e300, 1, 0.5, 0]}, {"Name": "b", "Points": []}])");
    // Label tables (docs/labels.md), one of each format.
    seed("fuzz_tf_json", "labels_json", R"({"labels": [{"id": 0, "visible": false},)"
                                        R"( {"id": 7, "name": "a b", "color": [1, 0.5, 0], "opacity": 0.25}]})");
    seed("fuzz_tf_json", "labels_itksnap", "# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL\n"
                                           "    0     0    0    0        0  0  0    \"Clear Label\"\n"
                                           "    1   255    0    0     0.75  1  1    \"Label 1\"\r\n"
                                           "    2     0  255    0        1  0  1    \"Label 2\"\n");
    seed("fuzz_tf_json", "labels_freesurfer", "#No. Label Name:                R   G   B   A\n\n"
                                              "0   Unknown                     0   0   0   0\n"
                                              "2   Left-Cerebral-White-Matter  245 245 245 0\n"
                                              "17  Left-Hippocampus            220 216 20  0  3\n");
    // Every action of docs/viewer.md's table, and the bare-array form.
    seed("fuzz_view_script", "every_action",
         R"({"wait_for_images": false, "actions": [{"do": "wait", "frames": 2}, {"do": "camera", "camera": "30,20,3.5"},)"
         R"( {"do": "orbit", "by": [10, -5], "frames": 3}, {"do": "zoom", "factor": 0.5}, {"do": "pan", "by": [4, 2]},)"
         R"( {"do": "reset_view"}, {"do": "add_point", "at": [120, 0.5]}, {"do": "delete_point", "point": 1},)"
         R"( {"do": "boxes", "on": true}, {"do": "skip", "mode": "grid"}, {"do": "colormap", "name": "viridis"},)"
         R"( {"do": "load_tf", "file": "a.json"}, {"do": "save_tf", "file": "b.json"}, {"do": "screenshot", "file": "c.png"},)"
         R"( {"do": "mouse", "at": [100, 90], "frames": 5, "button": 1, "down": true, "wheel": -2}]})");
    seed("fuzz_view_script", "drag", R"([{"do": "drag_point", "point": 0, "to": [95, 0], "frames": 50}, {"do": "wait"}])");

    for (const auto& [name, volume] : {std::pair{"blobs", &blobs8}, std::pair{"noise", &noise16}}) {
        for (Mode mode : {Mode::Voxel, Mode::Cell}) {
            auto builder = make_builder("fast", 1);
            builder->prepare(*volume, mode);
            const Tree tree = builder->build(TransferFunction::alpha_range(50, 5000));
            const std::vector<std::byte> b = tree.to_bytes();
            seed("fuzz_tree_file", std::string(name) + "_" + std::string(mode_name(mode)),
                 std::string(reinterpret_cast<const char*>(b.data()), b.size()));
        }
    }

    seed("fuzz_cli", "build", "build\nvol_8x8x8_uint8.raw\n--alpha-range\n10:20\n--builder\npar\n--threads\n2\n--json");
    seed("fuzz_cli", "render", "render\nv.nrrd\n--tf\ntf.json\n--tf-name\nramp\n--size\n64x48\n--camera\n30,20\n--out\na.png");
    seed("fuzz_cli", "bench", "bench\na.raw\nb.nii.gz\n--tf\nt.json\n--alpha-range\n1:2\n--repeat\n3\n--max-memory\n1.5G");
    seed("fuzz_cli", "resample", "resample\nin.raw\nout_4x4x4_uint8.raw\n--dims\n4,4,4\n--max-memory\n512M");
    seed("fuzz_cli", "info", "info\ntree.kdt\n--json\n--dims\n3,3,3\n--type\nint16");
    seed("fuzz_cli", "help", "chart\n--help");
    return 0;
}
