// SPDX-License-Identifier: Apache-2.0
// Writes the seed corpora of the fuzz targets, generated (nothing copied
// from real data): fuzz_make_seeds OUT_DIR makes OUT_DIR/<target>/ with small
// valid inputs of every kind each target reads, from the library's own
// procedural volumes, writers and builders.
#include <zlib.h>

#include <bit>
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
std::string nifti(const Volume& v, std::int16_t datatype) {
    std::string s(352, '\0');
    const auto put = [&](std::size_t off, auto value) {
        std::memcpy(s.data() + off, &value, sizeof value);  // the host is little-endian (x86-64)
    };
    put(0, std::int32_t{348});
    put(40, std::int16_t{3});
    for (int a = 0; a < 3; ++a) put(42 + 2 * a, static_cast<std::int16_t>(v.dims()[a]));
    put(70, datatype);
    put(72, static_cast<std::int16_t>(8 * scalar_size(v.type())));
    for (int a = 0; a < 4; ++a) put(76 + 4 * a, 1.0f);
    put(108, 352.0f);
    put(112, 1.0f);
    std::memcpy(s.data() + 344, "n+1\0", 4);
    return s + bytes_of(v);
}

std::string nrrd(const Volume& v, const std::string& type, const std::string& encoding, const std::string& extra) {
    const auto& d = v.dims();
    const std::string header = "NRRD0004\n# fuzz seed\ntype: " + type + "\ndimension: 3\nsizes: " +
                               std::to_string(d[0]) + " " + std::to_string(d[1]) + " " + std::to_string(d[2]) +
                               "\nendian: little\nencoding: " + encoding + "\n" + extra;
    return header + "\n" + (encoding == "raw" ? bytes_of(v) : gzip(bytes_of(v)));
}

}  // namespace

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

    seed("fuzz_nifti", "uint8", nifti(blobs8, 2));
    seed("fuzz_nifti", "uint16", nifti(noise16, 512));
    seed("fuzz_nifti", "float32", nifti(floats, 16));

    seed("fuzz_gzip", "raw_uint8", std::string(1, '\0') + gzip(bytes_of(blobs8)));
    seed("fuzz_gzip", "raw_uint16", std::string(1, '\1') + gzip(bytes_of(noise16)));
    seed("fuzz_gzip", "nii", std::string(1, '\2') + gzip(nifti(floats, 16)));

    seed("fuzz_tf_json", "preset", R"([{"Name": "ramp", "Points": [0, 0, 0.5, 0, 100, 1, 0.5, 0],)"
                                   R"( "RGBPoints": [0, 0, 0, 1, 100, 1, 1, 1]}])");
    seed("fuzz_tf_json", "object", R"({"Name": "steps", "Points": [10, 0, 0.5, 0, 10, 0.8, 0.5, 0, 20, 0.8, 0.5, 0, 20.5, 0, 0.5, 0]})");
    seed("fuzz_tf_json", "two", R"([{"Name": "a", "Points": [-1e300, 0, 0.5, 0, 1e300, 1, 0.5, 0]}, {"Name": "b", "Points": []}])");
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
