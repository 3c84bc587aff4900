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
// z10); std::nullopt when `path` is neither (an existing file, a name
// without wildcards, a folder without TIFF files). Throws when the pattern
// matches no file.
std::optional<std::vector<fs::path>> tiff_slice_files(const fs::path& path);

// One TIFF file (all its pages, in order) or a stack of them (the pages of
// every file, in the order given): one page per z slice, all of one size and
// sample type, one sample per pixel. `where` names the stack in messages. Of
// `options` it uses max_memory only.
Volume load_tiff(const std::vector<fs::path>& files, const std::string& where, const LoadOptions& options);

// A VTK XML image data file (.vti): the point-data array named
// options.array, or the first one; options.max_memory bounds it.
Volume load_vti(const fs::path& path, const LoadOptions& options);

// A DICOM series: `path` a folder of its files (the series options.series
// names if the folder holds several; their list otherwise) or one file
// (multi-frame, or a single slice). A folder without DICOM files is refused
// as one without TIFF slices, DICOM files or a Zarr store.
Volume load_dicom(const fs::path& path, const std::string& where, const LoadOptions& options);

// MetaImage: .mha (header and data in one file) or .mhd (+ its ElementDataFile).
Volume load_metaimage(const fs::path& path, const LoadOptions& options);

// The dataset at `dataset` ("/group/data") of an HDF5 file; empty: the
// file's only 3-D-or-more dataset, or a refusal listing them.
Volume load_hdf5(const fs::path& file, const std::string& dataset, const LoadOptions& options);

// Whether a folder is a Zarr store (v2: .zarray, .zgroup; v3: zarr.json).
bool is_zarr_store(const fs::path& folder);
// A Zarr array, or of an OME-Zarr image the level options.level (default:
// the finest that fits options.max_memory).
Volume load_zarr(const fs::path& folder, const LoadOptions& options);

// An attached NRRD file: header, then the raw little-endian voxels.
void save_nrrd(const Volume& volume, const fs::path& path, bool overwrite);

}  // namespace kdskip::io_detail
