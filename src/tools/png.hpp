// SPDX-License-Identifier: Apache-2.0
#pragma once
// PNG files through libpng: 8-bit RGBA, rows top to bottom.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace kdskip::png {

// Writes width x height RGBA pixels (4 bytes each, rows top to bottom).
// Refuses to replace an existing file unless `overwrite`; every failure is a
// kdskip::Error naming the file; the file is written whole or not at all
// (util/atomic_file.hpp: never a half file, never a device replaced).
void write_png(const std::filesystem::path& path, int width, int height, const std::uint8_t* rgba,
               bool overwrite = false);

struct Pixels {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;
};
// Reads any PNG, converted to 8-bit RGBA.
Pixels read_png(const std::filesystem::path& path);

}  // namespace kdskip::png
