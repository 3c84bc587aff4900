// SPDX-License-Identifier: Apache-2.0
#pragma once
// Reading volumes from disk. Supported:
//  - raw files named name_XxYxZ_type.raw (Open SciVis naming), optionally
//    gzipped (.raw.gz); any other name with explicit dims and type;
//  - NRRD: attached (.nrrd) and detached (.nhdr) headers, raw and gzip
//    encodings, either endianness, spacings;
//  - NIfTI-1: .nii and .nii.gz, either byte order, the stored type, the first
//    volume of a 4-D file, pixdim spacings.
// Every failure is a kdskip::Error naming the file and the problem.
#include <filesystem>
#include <optional>
#include <string>

#include "kdskip/volume.hpp"

namespace kdskip {

// For raw files only: they override what the name says (either one alone
// fills in the other from the name). NRRD and NIfTI headers say for themselves
// and ignore them.
struct LoadOptions {
    std::optional<Dims> dims;        // for raw files whose name does not say
    std::optional<ScalarType> type;  // (both or neither)
};

Volume load_volume(const std::filesystem::path& path, const LoadOptions& options = {});

// Parses "name_XxYxZ_type" out of a raw file name (".raw" / ".raw.gz").
struct RawName {
    Dims dims;
    ScalarType type;
};
std::optional<RawName> parse_raw_name(const std::string& filename);

// Writes a little-endian raw file (gzipped if the name ends in .gz), whole or
// not at all (through a temporary file beside it). Refuses to overwrite an
// existing file unless `overwrite`, and never replaces anything but a
// regular file (a device, directory, FIFO or symbolic link: Error Io).
void save_raw(const Volume& volume, const std::filesystem::path& path, bool overwrite = false);

}  // namespace kdskip
