// SPDX-License-Identifier: Apache-2.0
// NRRD writer: an attached header (type, sizes, spacings, little endian, raw
// encoding) and the voxels, written by the raw files' writer so that a NRRD
// output is written the way every other volume output is.
#include <cstdio>

#include "io/detail.hpp"
#include "io/formats.hpp"

namespace kdskip::io_detail {

namespace {

// kdskip's type names but for the floats, which NRRD calls float and double.
std::string nrrd_type_name(ScalarType t) {
    if (t == ScalarType::Float32) return "float";
    if (t == ScalarType::Float64) return "double";
    return std::string(scalar_name(t));
}

}  // namespace

void save_nrrd(const Volume& volume, const fs::path& path, bool overwrite) {
    const auto& d = volume.dims();
    const auto& s = volume.spacing();
    char spacings[128];
    std::snprintf(spacings, sizeof spacings, "%.17g %.17g %.17g", s[0], s[1], s[2]);
    const std::string header = std::string("NRRD0004\n# written by kdskip\ntype: ") + nrrd_type_name(volume.type()) +
                               "\ndimension: 3\nsizes: " + std::to_string(d[0]) + " " + std::to_string(d[1]) + " " +
                               std::to_string(d[2]) + "\nspacings: " + spacings +
                               "\nendian: little\nencoding: raw\n\n";
    save_little_endian(volume, path, overwrite, header);
}

}  // namespace kdskip::io_detail
