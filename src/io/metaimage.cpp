// SPDX-License-Identifier: Apache-2.0
// MetaImage (placeholder until its reader lands: refuses by name).
#include "io/detail.hpp"
#include "io/formats.hpp"

namespace kdskip::io_detail {

Volume load_metaimage(const fs::path& path, const LoadOptions& options) {
    (void)options;
    fail(path.string(), "MetaImage files are not read yet", ErrorCode::Unsupported);
}

}  // namespace kdskip::io_detail
