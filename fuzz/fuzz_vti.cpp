// SPDX-License-Identifier: Apache-2.0
// VTK XML image data: the input is one .vti file (the XML through expat,
// ascii, base64 or appended arrays, zlib block headers).
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    kdskip::fuzz::load_last_plane_and_touch(kdskip::fuzz::scratch().write("input.vti", data, size));
    return 0;
}
