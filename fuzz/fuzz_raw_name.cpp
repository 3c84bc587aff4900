// SPDX-License-Identifier: Apache-2.0
// The raw-file-name parser (aneurism_256x256x256_uint8.raw): any string
// either parses to dims and a type or does not; what parses must be what a
// name built from it parses to again.
#include <cstdlib>
#include <string>

#include "kdskip/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string name(reinterpret_cast<const char*>(data), size);
    const auto parsed = kdskip::parse_raw_name(name);
    if (!parsed) return 0;
    const auto& d = parsed->dims;
    const std::string again = "v_" + std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]) +
                              "_" + std::string(kdskip::scalar_name(parsed->type)) + ".raw";
    const auto reparsed = kdskip::parse_raw_name(again);
    if (!reparsed || reparsed->dims != d || reparsed->type != parsed->type) std::abort();
    return 0;
}
