// SPDX-License-Identifier: Apache-2.0
// Zarr (placeholder until its reader lands: refuses by name).
#include "io/detail.hpp"
#include "io/formats.hpp"

namespace kdskip::io_detail {

bool is_zarr_store(const fs::path& folder) {
    std::error_code ec;
    return fs::exists(folder / ".zarray", ec) || fs::exists(folder / ".zgroup", ec) || fs::exists(folder / "zarr.json", ec);
}

Volume load_zarr(const fs::path& folder, const LoadOptions& options) {
    (void)options;
    fail(folder.string(), "Zarr files are not read yet", ErrorCode::Unsupported);
}

}  // namespace kdskip::io_detail
