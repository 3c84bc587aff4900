// SPDX-License-Identifier: Apache-2.0
// NIfTI-1 header and data: the input is a .nii file.
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    kdskip::fuzz::load_last_plane_and_touch(kdskip::fuzz::scratch().write("input.nii", data, size));
    return 0;
}
