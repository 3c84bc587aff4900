// SPDX-License-Identifier: Apache-2.0
#include "builders/registry.hpp"

#include "builders/bricked.hpp"
#include "builders/fast.hpp"
#include "builders/ser.hpp"

namespace kdskip::detail {

const std::vector<BuilderEntry>& builder_registry() {
    static const std::vector<BuilderEntry> registry = {
        {"ser", [](int t) { return std::unique_ptr<Builder>(new SerBuilder(t)); }},
        {"ser-split", [](int t) { return std::unique_ptr<Builder>(new BrickedBuilder(t, false)); }},
        {"par", [](int t) { return std::unique_ptr<Builder>(new BrickedBuilder(t, true)); }},
        {"fast", [](int t) { return std::unique_ptr<Builder>(new FastBuilder(t)); }},
    };
    return registry;
}

}  // namespace kdskip::detail
