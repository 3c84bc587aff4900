// SPDX-License-Identifier: Apache-2.0
// gzip input: the first byte picks the file (a .raw.gz of two dims and types,
// or a .nii.gz); the rest is its content, a gzip stream or not.
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    static const char* const kNames[] = {"input_8x8x8_uint8.raw.gz", "input_16x8x4_uint16.raw.gz", "input.nii.gz"};
    const char* name = kNames[data[0] % 3];
    kdskip::fuzz::load_and_touch(kdskip::fuzz::scratch().write(name, data + 1, size - 1));
    return 0;
}
