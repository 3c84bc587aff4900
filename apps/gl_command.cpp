// SPDX-License-Identifier: Apache-2.0
// `kdskip info --devices`: what EGL offers the GL renderer (--device gl).
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "kdskip/gl.hpp"
#include "tools/report.hpp"

namespace kdskip::cli {

int run_devices(bool json) {
    if (!gl::available()) throw Error("kdskip was built without OpenGL (libepoxy-dev and libegl-dev were not found)");
    const auto devices = gl::list_devices();
    const auto displays = gl::probe_displays();
    if (json) {
        nlohmann::json out;
        out["devices"] = nlohmann::json::array();
        for (const auto& d : devices)
            out["devices"].push_back({{"index", d.index}, {"name", d.name}, {"extensions", d.extensions}});
        out["displays"] = nlohmann::json::array();
        for (const auto& d : displays)
            out["displays"].push_back(
                {{"platform", d.platform}, {"renderer", d.renderer}, {"version", d.version}, {"error", d.error}});
        std::cout << report::dump(out) << '\n';
        return 0;
    }
    std::printf("EGL devices: %zu\n", devices.size());
    for (const auto& d : devices) std::printf("  device %d: %s\n", d.index, d.name.c_str());
    std::printf("displays (in the order --device gl tries them):\n");
    bool any = false;
    for (const auto& d : displays) {
        if (d.error.empty()) {
            std::printf("  %s: %s, OpenGL %s\n", d.platform.c_str(), d.renderer.c_str(), d.version.c_str());
            any = true;
        } else {
            std::printf("  %s: unusable (%s)\n", d.platform.c_str(), d.error.c_str());
        }
    }
    if (!any) std::printf("no display offers OpenGL 4.3: --device gl is unavailable here\n");
    return 0;
}

}  // namespace kdskip::cli
