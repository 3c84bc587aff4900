// SPDX-License-Identifier: Apache-2.0
// HDF5 (placeholder until its reader lands: refuses by name).
#include "io/detail.hpp"
#include "io/formats.hpp"

namespace kdskip::io_detail {

Volume load_hdf5(const fs::path& file, const std::string& dataset, const LoadOptions& options) {
    (void)options;
    (void)dataset;
    fail(file.string(), "HDF5 files are not read yet", ErrorCode::Unsupported);
}

}  // namespace kdskip::io_detail
