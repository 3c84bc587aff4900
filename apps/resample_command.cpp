// SPDX-License-Identifier: Apache-2.0
// `kdskip resample IN OUT --dims X,Y,Z`: trilinear resampling to new dims, for
// the synthetic large volumes of the benchmarks. OUT is NRRD (.nrrd) or a raw
// file whose name says its dims and type, so that the output reads back.
#include <cstdio>
#include <filesystem>

#include "commands.hpp"
#include "kdskip/procedural.hpp"
#include "tools/report.hpp"
#include "util/atomic_file.hpp"
#include "util/interrupt.hpp"
#include "util/text.hpp"
#include "util/timer.hpp"

namespace kdskip::cli {

namespace fs = std::filesystem;

namespace {

// The raw name that says dims and type: "small.raw" -> "small_64x64x64_uint8.raw".
std::string raw_name_for(const std::string& out, const Dims& dims, ScalarType type) {
    const fs::path p(out);
    std::string stem = p.filename().string();
    const bool gz = ends_with_nocase(stem, ".gz");
    if (gz) stem.resize(stem.size() - 3);
    if (const std::size_t dot = stem.rfind('.'); dot != std::string::npos && dot > 0) stem.resize(dot);
    const std::string name = stem + "_" + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                             std::to_string(dims[2]) + "_" + std::string(scalar_name(type)) + ".raw" + (gz ? ".gz" : "");
    return (p.parent_path() / name).string();
}

}  // namespace

int run_resample(const ResampleOptions& o) {
    const Dims dims = report::parse_dims(o.dims);
    const LoadOptions in_options = o.source.options();
    const int threads = resolve_threads(o.threads);
    const bool nrrd = ends_with_nocase(o.out, ".nrrd");
    const auto named = nrrd ? std::nullopt : parse_raw_name(fs::path(o.out).filename().string());
    // A raw name that says other dims or type would be misread later.
    if (named && named->dims != dims) throw Error(o.out + ": the name says other dims than --dims " + o.dims);
    const Stopwatch clock;
    const Volume in = load_volume(o.in, in_options);
    if (!nrrd && !named)
        throw Error(o.out + ": a raw output must say its dims and type in its name to be read back; did you mean " +
                    raw_name_for(o.out, dims, in.type()) + "? (or write a .nrrd file)");
    if (named && named->type != in.type())
        throw Error(o.out + ": the name says type " + std::string(scalar_name(named->type)) + ", the volume is " +
                    std::string(scalar_name(in.type())));
    check_output_file(o.out, false);  // before the work: never overwritten, never a device
    // The input and the output at once, within --max-memory (as every reader's volume).
    const std::uint64_t out_bytes = std::uint64_t(dims[0] * dims[1] * dims[2]) * scalar_size(in.type());
    check_memory(in.byte_size() + out_bytes, in_options.max_memory, o.out,
                 "resampling to " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]) +
                     " " + std::string(scalar_name(in.type())) + " (the input and the output)");
    {
        // SIGINT/SIGTERM stop the resampling between slices and nothing is
        // written (exit 130/143); during the writing, the signal waits until
        // the file is whole.
        const interrupt::Scope interruptible;
        std::fprintf(stderr, "kdskip resample: resampling %s to %lldx%lldx%lld, %d thread%s\n", o.in.c_str(),
                     (long long)dims[0], (long long)dims[1], (long long)dims[2], threads, threads == 1 ? "" : "s");
        const Volume out = procedural::resample(in, dims, threads);
        interrupt::check();
        save_volume(out, o.out);
    }
    std::printf("%s: %lldx%lldx%lld %s resampled from %s (trilinear, synthetic), %.1f s\n", o.out.c_str(),
                (long long)dims[0], (long long)dims[1], (long long)dims[2], std::string(scalar_name(in.type())).c_str(),
                o.in.c_str(), clock.ms() / 1000);
    return 0;
}

}  // namespace kdskip::cli
