// SPDX-License-Identifier: Apache-2.0
// HDF5 files through libhdf5: the input is a .h5 file, loaded whole (its
// only volume, or the refusal listing its datasets) and as input.h5:/v (the
// seeds' dataset name), with channel 0 and time step 0 picked.
#include "fuzz_util.hpp"

// libhdf5 1.10.8 leaks on some of its error paths (H5Dopen2 of a dataset
// whose layout message is broken: the decoded message, 128 bytes, in
// H5O_msg_read_oh), which LeakSanitizer reports and libFuzzer stops at.
// Those are the library's; leaks through it are not looked for here (an id
// kdskip failed to close would be hidden too: the reader's ids are RAII).
extern "C" const char* __lsan_default_suppressions() { return "leak:libhdf5"; }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto path = kdskip::fuzz::scratch().write("input.h5", data, size);
    kdskip::LoadOptions options;
    options.channel = 0;
    options.time = 0;
    kdskip::fuzz::load_and_touch(path, options);
    kdskip::fuzz::load_and_touch(path.string() + ":/v", options);
    return 0;
}
