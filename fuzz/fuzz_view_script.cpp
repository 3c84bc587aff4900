// SPDX-License-Identifier: Apache-2.0
// `kdskip view --script`: the viewer's script parser (apps/view/script.cpp).
// A script parses or is a kdskip::Error; one that parses holds only actions
// the viewer can play as they are: frames 1..100000, point indices >= 0,
// buttons 0..2, finite numbers, a positive zoom factor, the text each action
// needs, screenshots named .png.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string_view>

#include "kdskip/error.hpp"
#include "util/text.hpp"
#include "view/script.hpp"

namespace {

void check(bool ok) {
    if (!ok) std::abort();
}

bool finite(const std::array<double, 2>& xy) { return std::isfinite(xy[0]) && std::isfinite(xy[1]); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using kdskip::view::Action;
    kdskip::view::Script script;
    try {
        script = kdskip::view::parse_script(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.json");
    } catch (const kdskip::Error&) {
        return 0;
    }
    for (const Action& a : script.actions) {
        check(a.name() != "?");
        check(a.frames >= 1 && a.frames <= 100000);
        switch (a.kind) {
            case Action::Kind::Wait:
            case Action::Kind::ResetView:
            case Action::Kind::Boxes: break;
            case Action::Kind::Orbit:
            case Action::Kind::Pan:
            case Action::Kind::AddPoint: check(finite(a.xy)); break;
            case Action::Kind::Zoom: check(std::isfinite(a.factor) && a.factor > 0); break;
            case Action::Kind::DragPoint: check(finite(a.xy)); [[fallthrough]];
            case Action::Kind::DeletePoint: check(a.index >= 0); break;
            case Action::Kind::Camera:
            case Action::Kind::Skip:
            case Action::Kind::ColorMap:
            case Action::Kind::LoadTf:
            case Action::Kind::SaveTf: check(!a.text.empty()); break;
            case Action::Kind::Screenshot:
                check(kdskip::ascii_lower(std::filesystem::path(a.text).extension().string()) == ".png");
                break;
            case Action::Kind::Mouse:
                check(finite(a.xy) && std::isfinite(a.wheel));
                check(a.index >= 0 && a.index <= 2);
                break;
        }
    }
    return 0;
}
