// SPDX-License-Identifier: Apache-2.0
#pragma once
// TIFF files written with libtiff for the readers' tests: the pages of a
// volume, with a layout (compression, tiles, strips, samples, byte order)
// and an ImageJ or OME-XML description.
#include <gtest/gtest.h>
#include <tiffio.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <vector>

#include "kdskip/volume.hpp"

namespace kdskip::testing {

struct TiffLayout {
    std::uint16_t compression = COMPRESSION_NONE;
    std::uint32_t tile = 0;  // tile width and length (multiple of 16), 0: strips
    std::uint32_t rows_per_strip = 3;
    std::uint16_t samples = 1;
    bool big_endian = false;
};

inline void tiff_format(ScalarType t, std::uint16_t& bits, std::uint16_t& format) {
    bits = static_cast<std::uint16_t>(8 * scalar_size(t));
    format = t == ScalarType::Float32 || t == ScalarType::Float64   ? SAMPLEFORMAT_IEEEFP
             : t == ScalarType::UInt8 || t == ScalarType::UInt16 ? SAMPLEFORMAT_UINT
                                                                  : SAMPLEFORMAT_INT;
}

// Writes slices [z0, z1) of `v` as the pages of one TIFF file.
inline void write_tiff(const std::filesystem::path& path, const Volume& v, std::int64_t z0, std::int64_t z1, const TiffLayout& layout = {},
                const char* description = nullptr, float resolution = 0) {
    TIFF* tif = TIFFOpen(path.string().c_str(), layout.big_endian ? "wb" : "wl");
    ASSERT_NE(tif, nullptr) << path;
    const auto& d = v.dims();
    const std::size_t sample = scalar_size(v.type());
    const std::size_t row = static_cast<std::size_t>(d[0]) * sample * layout.samples;
    std::uint16_t bits, format;
    tiff_format(v.type(), bits, format);
    for (std::int64_t z = z0; z < z1; ++z) {
        TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, std::uint32_t(d[0]));
        TIFFSetField(tif, TIFFTAG_IMAGELENGTH, std::uint32_t(d[1]));
        TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, bits);
        TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, format);
        TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, layout.samples);
        TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, layout.samples == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
        TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
        TIFFSetField(tif, TIFFTAG_COMPRESSION, layout.compression);
        if (description && z == z0) TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, description);
        if (resolution > 0) {
            TIFFSetField(tif, TIFFTAG_XRESOLUTION, resolution);
            TIFFSetField(tif, TIFFTAG_YRESOLUTION, resolution / 2);
            TIFFSetField(tif, TIFFTAG_RESOLUTIONUNIT, RESUNIT_NONE);
        }
        if (z1 - z0 > 1) {
            TIFFSetField(tif, TIFFTAG_SUBFILETYPE, FILETYPE_PAGE);
            TIFFSetField(tif, TIFFTAG_PAGENUMBER, std::uint16_t(z - z0), std::uint16_t(z1 - z0));
        }
        const auto* slice = v.data() + static_cast<std::size_t>(z * d[0] * d[1]) * sample;
        std::vector<std::byte> rgb;
        if (layout.samples != 1) {  // every sample the grey value
            rgb.resize(static_cast<std::size_t>(d[0] * d[1]) * sample * layout.samples);
            for (std::size_t i = 0; i < static_cast<std::size_t>(d[0] * d[1]); ++i)
                for (std::uint16_t s = 0; s < layout.samples; ++s)
                    std::memcpy(&rgb[(i * layout.samples + s) * sample], slice + i * sample, sample);
            slice = rgb.data();
        }
        if (layout.tile) {
            TIFFSetField(tif, TIFFTAG_TILEWIDTH, layout.tile);
            TIFFSetField(tif, TIFFTAG_TILELENGTH, layout.tile);
            std::vector<std::byte> tile(std::size_t{layout.tile} * layout.tile * sample, std::byte{0});
            for (std::uint32_t y = 0; y < d[1]; y += layout.tile)
                for (std::uint32_t x = 0; x < d[0]; x += layout.tile) {
                    std::fill(tile.begin(), tile.end(), std::byte{0});
                    for (std::uint32_t r = 0; r < layout.tile && y + r < d[1]; ++r)
                        std::memcpy(&tile[std::size_t{r} * layout.tile * sample], slice + (y + r) * row + x * sample,
                                    std::min<std::size_t>(layout.tile, std::size_t(d[0]) - x) * sample);
                    ASSERT_GE(TIFFWriteTile(tif, tile.data(), x, y, 0, 0), 0);
                }
        } else {
            TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, layout.rows_per_strip);
            std::vector<std::byte> line(row);  // libtiff byte-swaps what it is given in place
            for (std::uint32_t y = 0; y < d[1]; ++y) {
                std::memcpy(line.data(), slice + y * row, row);
                ASSERT_EQ(TIFFWriteScanline(tif, line.data(), y, 0), 1);
            }
        }
        ASSERT_TRUE(TIFFWriteDirectory(tif));
    }
    TIFFClose(tif);
}

}  // namespace kdskip::testing
