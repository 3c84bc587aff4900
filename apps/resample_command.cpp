// SPDX-License-Identifier: Apache-2.0
// `kdskip resample IN OUT --dims X,Y,Z`: trilinear resampling to new dims, for
// the synthetic large volumes of the benchmarks.
#include <cstdio>
#include <filesystem>

#include "commands.hpp"
#include "kdskip/procedural.hpp"
#include "util/report.hpp"
#include "util/timer.hpp"

namespace kdskip::cli {

namespace fs = std::filesystem;

int run_resample(const ResampleOptions& o) {
    const Dims dims = report::parse_dims(o.dims);
    const int threads = resolve_threads(o.threads);
    // A raw name that says other dims or type would be misread later.
    if (auto named = parse_raw_name(fs::path(o.out).filename().string()); named && named->dims != dims)
        throw Error(o.out + ": the name says other dims than --dims " + o.dims);
    const Stopwatch clock;
    LoadOptions load_options;
    load_options.max_memory = resolve_max_memory(o.max_memory);
    const Volume in = load_volume(o.in, load_options);
    if (auto named = parse_raw_name(fs::path(o.out).filename().string()); named && named->type != in.type())
        throw Error(o.out + ": the name says type " + std::string(scalar_name(named->type)) + ", the volume is " +
                    std::string(scalar_name(in.type())));
    save_raw(procedural::resample(in, dims, threads), o.out);
    std::printf("%s: %lldx%lldx%lld %s resampled from %s (trilinear, synthetic), %.1f s\n", o.out.c_str(),
                (long long)dims[0], (long long)dims[1], (long long)dims[2], std::string(scalar_name(in.type())).c_str(),
                o.in.c_str(), clock.ms() / 1000);
    return 0;
}

}  // namespace kdskip::cli
