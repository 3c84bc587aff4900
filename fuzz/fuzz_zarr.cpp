// SPDX-License-Identifier: Apache-2.0
// Zarr stores: the input is a folder's metadata and one chunk file. Byte 0
// picks the version (even: v2, .zarray and chunk 0.0.0; odd: v3, zarr.json
// and chunk c/0/0/0), bytes 1-2 (little-endian) the length of the metadata
// text that follows; the rest is the chunk.
#include <filesystem>

#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 3) return 0;
    const auto& dir = kdskip::fuzz::scratch();
    static const std::filesystem::path store = [&] {
        const std::filesystem::path p = dir.write("probe", data, 0).parent_path() / "store";
        std::filesystem::create_directories(p / "c" / "0" / "0");
        return p;
    }();
    const bool v3 = data[0] & 1;
    const std::size_t meta = std::min<std::size_t>(size - 3, data[1] | std::size_t(data[2]) << 8);
    std::error_code ec;
    std::filesystem::remove(store / (v3 ? ".zarray" : "zarr.json"), ec);
    std::filesystem::remove(store / (v3 ? "0.0.0" : "c/0/0/0"), ec);
    dir.write(v3 ? "store/zarr.json" : "store/.zarray", data + 3, meta);
    dir.write(v3 ? "store/c/0/0/0" : "store/0.0.0", data + 3 + meta, size - 3 - meta);
    kdskip::fuzz::load_and_touch(store);
    return 0;
}
