// SPDX-License-Identifier: Apache-2.0
// NRRD header and data: the input is a .nrrd file (header, blank line, data;
// or a detached header whose "data file" may name data.raw, a small file
// beside it).
#include <array>

#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto& dir = kdskip::fuzz::scratch();
    static const bool companion = [&] {
        std::array<std::uint8_t, 512> bytes{};
        for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<std::uint8_t>(i * 37);
        dir.write("data.raw", bytes.data(), bytes.size());
        return true;
    }();
    (void)companion;
    kdskip::fuzz::load_last_plane_and_touch(dir.write("input.nrrd", data, size));
    return 0;
}
