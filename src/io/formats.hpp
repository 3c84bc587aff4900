// SPDX-License-Identifier: Apache-2.0
#pragma once
// The readers of the image-stack formats (TIFF through libtiff, VTK XML image
// data through expat) and the NRRD writer; load_volume and save_volume
// (load.cpp) dispatch to them by name.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "kdskip/io.hpp"
#include "kdskip/volume.hpp"

namespace kdskip::io_detail {

namespace fs = std::filesystem;

// Whether the file starts with a TIFF or BigTIFF signature (II*\0, MM\0*,
// II+\0, MM\0+).
bool has_tiff_magic(const fs::path& path);

// The slice files of a TIFF stack given as a folder (every .tif / .tiff in
// it) or a glob pattern ("slices/z*.tif"), in natural order (z2 before
// z10); std::nullopt when `path` is neither (an existing file, or a name
// without wildcards). Throws when the folder or the pattern holds no TIFF file.
std::optional<std::vector<fs::path>> tiff_slice_files(const fs::path& path);

// One TIFF file (all its pages, in order) or a stack of them (the pages of
// every file, in the order given): one page per z slice, all of one size and
// sample type, one sample per pixel. `where` names the stack in messages. Of
// `options` it uses max_memory only.
Volume load_tiff(const std::vector<fs::path>& files, const std::string& where, const LoadOptions& options);

// A VTK XML image data file (.vti): the point-data array named
// options.array, or the first one; options.max_memory bounds it.
Volume load_vti(const fs::path& path, const LoadOptions& options);

// An attached NRRD file: header, then the raw little-endian voxels.
void save_nrrd(const Volume& volume, const fs::path& path, bool overwrite);

}  // namespace kdskip::io_detail
