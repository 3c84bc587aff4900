// SPDX-License-Identifier: Apache-2.0
#pragma once
// Shared by the libFuzzer targets of fuzz/: the volume loaders read files, so
// each input is written to a file of the name the target picks in a scratch
// folder of this process (on tmpfs, /dev/shm, where there is one) and loaded
// through the public load_volume, the path every user's file takes.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "kdskip/error.hpp"
#include "kdskip/io.hpp"

namespace kdskip::fuzz {

// The largest volume an input may ask for: a header may promise any size;
// this keeps each run small and exercises the OutOfMemory refusal.
inline constexpr std::uint64_t kMaxMemory = std::uint64_t{64} << 20;

class ScratchDir {
public:
    ScratchDir() {
        std::error_code ec;
        const std::filesystem::path base = std::filesystem::is_directory("/dev/shm", ec)
                                               ? std::filesystem::path("/dev/shm")
                                               : std::filesystem::temp_directory_path();
        path_ = base / ("kdskip-fuzz-" + std::to_string(::getpid()));
        std::filesystem::create_directories(path_);
    }
    ~ScratchDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    ScratchDir(const ScratchDir&) = delete;
    ScratchDir& operator=(const ScratchDir&) = delete;

    // Writes `size` bytes to the file `name` of the folder; returns its path.
    std::filesystem::path write(const std::string& name, const std::uint8_t* data, std::size_t size) const {
        const std::filesystem::path p = path_ / name;
        std::ofstream out(p, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
        if (!out.flush()) std::abort();  // the harness, not the code under test, failed
        return p;
    }

private:
    std::filesystem::path path_;
};

inline const ScratchDir& scratch() {
    static const ScratchDir dir;
    return dir;
}

// Loads `path` with the fuzzing memory limit; a kdskip::Error is the expected
// answer to a bad file, but an Internal one (a broken invariant: a check
// that should have refused the file earlier) is a finding. A volume that
// loads is read to its last byte, so that a buffer (or mapping) shorter than
// the volume shows.
inline void load_and_touch(const std::filesystem::path& path, LoadOptions options = {}) {
    options.max_memory = kMaxMemory;
    try {
        const Volume v = load_volume(path, options);
        if (v.empty() || v.byte_size() == 0) std::abort();
        unsigned sum = 0;
        for (std::size_t i = 0; i < v.byte_size(); ++i) sum += std::to_integer<unsigned>(v.data()[i]);
        const auto& d = v.dims();
        (void)v.value(d[0] - 1, d[1] - 1, d[2] - 1);
        asm volatile("" : : "g"(sum) : "memory");  // every byte read: the sum must be computed
    } catch (const Error& e) {
        if (e.code() == ErrorCode::Internal) std::abort();
    }
}

// load_and_touch of the last channel and time step of a file that has
// several (inspect_volume tells), so that the reading of one picked plane
// out of many is fuzzed too, not only the refusal to fold them.
inline void load_last_plane_and_touch(const std::filesystem::path& path) {
    LoadOptions options;
    options.max_memory = kMaxMemory;
    try {
        const VolumeFileInfo info = inspect_volume(path, options);
        options.channel = info.size(AxisKind::Channel) - 1;
        options.time = info.size(AxisKind::Time) - 1;
    } catch (const Error& e) {
        if (e.code() == ErrorCode::Internal) std::abort();
    }
    load_and_touch(path, options);
}

}  // namespace kdskip::fuzz
