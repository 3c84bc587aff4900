// SPDX-License-Identifier: Apache-2.0
// MetaImage header and data: the input is a .mha file (header, then LOCAL
// data; or a header whose ElementDataFile names data.raw, or a LIST or
// pattern of s0.raw ... s3.raw, small files beside it). Channel 0 and time
// step 0 are picked, so that files with several are read too.
#include <array>
#include <string>

#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto& dir = kdskip::fuzz::scratch();
    static const bool companions = [&] {
        std::array<std::uint8_t, 512> bytes{};
        for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<std::uint8_t>(i * 37);
        dir.write("data.raw", bytes.data(), bytes.size());
        for (int s = 0; s < 4; ++s) dir.write("s" + std::to_string(s) + ".raw", bytes.data(), 64);
        return true;
    }();
    (void)companions;
    kdskip::LoadOptions options;
    options.channel = 0;
    options.time = 0;
    kdskip::fuzz::load_and_touch(dir.write("input.mha", data, size), options);
    return 0;
}
