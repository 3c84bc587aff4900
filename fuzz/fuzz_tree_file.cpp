// SPDX-License-Identifier: Apache-2.0
// The tree file loader (Tree::from_bytes): any bytes give a tree or a
// kdskip::Error; a tree that loads passes check() and writes the bytes of a
// tree that loads again.
#include <cstdlib>
#include <span>

#include "kdskip/error.hpp"
#include "kdskip/tree.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    kdskip::Tree tree;
    try {
        tree = kdskip::Tree::from_bytes(std::span(reinterpret_cast<const std::byte*>(data), size));
    } catch (const kdskip::Error&) {
        return 0;
    }
    try {
        tree.check("fuzzed tree");
        (void)kdskip::Tree::from_bytes(tree.to_bytes());
    } catch (const kdskip::Error&) {
        std::abort();  // from_bytes accepted a tree that its own checks refuse
    }
    return 0;
}
