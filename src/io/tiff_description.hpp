// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the ImageDescription of a TIFF file's first page says of its pages:
// ImageJ's hyperstack properties ("ImageJ=..." lines) or OME-XML's Pixels
// element (OME-TIFF), so that tiff.cpp reads the pages of the picked channel
// and time step as z slices, and the spacing they give.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kdskip/io.hpp"

namespace kdskip::io_detail {

struct TiffDescription {
    std::string format = "TIFF";
    // The axes the pages run over, slowest first (ImageJ: t, z, c; OME: as
    // its DimensionOrder says), axes of size 1 left out but for z.
    std::vector<FileAxis> page_axes;
    // The page of each plane (planes numbered along page_axes, the last
    // fastest); empty: plane i is page i.
    std::vector<std::int64_t> page_of_plane;
    // x, y, z in one unit (OME's physical sizes); unset: from the
    // resolution tags. ImageJ's "spacing=", the z spacing alone.
    std::optional<std::array<double, 3>> spacing;
    std::optional<double> z_spacing;
    // OME's Type, SizeX, SizeY, to be checked against the pages.
    std::optional<ScalarType> type;
    std::int64_t width = 0, height = 0;
    std::vector<std::string> details;
    // OME-TIFF with several images: their list (the file is then refused).
    std::vector<std::string> images;
};

// Parses `text`, the description of a file of `pages` pages named
// `file_name` (an OME TiffData may name its own file). A description that is
// neither ImageJ's nor OME-XML gives a plain stack: z over every page.
// Throws the one-line refusal of what the description says and kdskip
// cannot read exactly (pages that do not add up, an unknown unit, data in
// other files).
TiffDescription parse_tiff_description(std::string_view text, std::int64_t pages, const std::string& file_name,
                                       const std::string& where);

// The exponent of ten of a length unit in metres ("mm": -3; "µm", "um",
// "micron": -6; "Å": -10), for OME's and ImageJ's unit names; nullopt for
// anything else ("pixel", "reference frame").
std::optional<int> length_unit_exponent(std::string_view unit);

}  // namespace kdskip::io_detail
