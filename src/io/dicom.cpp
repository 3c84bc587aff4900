// SPDX-License-Identifier: Apache-2.0
// DICOM (placeholder until its reader lands: refuses by name).
#include "io/detail.hpp"
#include "io/formats.hpp"

namespace kdskip::io_detail {

Volume load_dicom(const fs::path& path, const std::string& where, const LoadOptions& options) {
    (void)options;
    (void)where;
    std::error_code ec;
    if (fs::is_directory(path, ec))
        fail(path.string(), "is a directory without TIFF slices, DICOM files or a Zarr store, not a volume", ErrorCode::Io);
    fail(path.string(), "DICOM files are not read yet", ErrorCode::Unsupported);
}

}  // namespace kdskip::io_detail
