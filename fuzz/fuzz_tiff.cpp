// SPDX-License-Identifier: Apache-2.0
// TIFF through libtiff: the input is one .tif file (pages, strips or tiles,
// any compression libtiff decodes), loaded as a stack.
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    kdskip::fuzz::load_last_plane_and_touch(kdskip::fuzz::scratch().write("input.tif", data, size));
    return 0;
}
