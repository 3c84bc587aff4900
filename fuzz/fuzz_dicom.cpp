// SPDX-License-Identifier: Apache-2.0
// DICOM through GDCM: the input is one .dcm file (a slice or a multi-frame
// file, any transfer syntax GDCM decodes), alone in its folder, loaded as
// the series it is.
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    kdskip::fuzz::load_and_touch(kdskip::fuzz::scratch().write("input.dcm", data, size));
    return 0;
}
