// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"

namespace kdskip::detail {

struct BuilderEntry {
    std::string name;
    std::function<std::unique_ptr<Builder>(int threads)> make;
};

// Every builder, in report order. Defined in registry.cpp.
const std::vector<BuilderEntry>& builder_registry();

}  // namespace kdskip::detail
