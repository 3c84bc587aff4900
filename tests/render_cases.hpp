// SPDX-License-Identifier: Apache-2.0
#pragma once
// The TFs and cameras of the image-equality tests, shared by the CPU
// renderer's (test_render.cpp) and the GL renderer's (test_gl.cpp).
#include <string>
#include <utility>
#include <vector>

#include "kdskip/render.hpp"
#include "kdskip/transfer_function.hpp"
#include "test_util.hpp"

namespace kdskip {

inline std::vector<TransferFunction> test_tfs(double lo, double hi) {
    const double w = hi - lo;
    std::vector<TransferFunction> tfs;
    tfs.push_back(TransferFunction::alpha_range(lo + 0.3 * w, hi));
    // ParaView-like: a semi-transparent ramp with colours.
    tfs.push_back(TransferFunction::from_points({{lo + 0.15 * w, 0}, {lo + 0.5 * w, 0.1}, {hi, 0.6}},
                                                {{lo, 0.2, 0.3, 0.9}, {lo + 0.6 * w, 1, 0.5, 0.2}, {hi, 1, 1, 0.8}}));
    // A narrow open band (alpha 0 at both ends) and a step: boundaries where
    // the visible set is open.
    tfs.push_back(TransferFunction::from_points(
        {{lo + 0.2 * w, 0}, {lo + 0.3 * w, 0.5}, {lo + 0.4 * w, 0}, {lo + 0.7 * w, 0}, {lo + 0.7 * w, 0.05}, {hi, 0.05}},
        {{lo, 0, 1, 0}, {hi, 1, 0, 1}}));
    return tfs;
}

// Cameras of every kind (fewer in the sanitizer run).
inline std::vector<std::pair<std::string, Camera>> test_cameras() {
    std::vector<std::pair<std::string, Camera>> c;
    c.push_back({"default", Camera{}});
    Camera ortho;
    ortho.ortho = true;
    ortho.azimuth = -50;
    ortho.elevation = 35;
    c.push_back({"ortho", ortho});
    // Axis-aligned: rays with zero direction components, the centre row and
    // column of an odd-sized image exactly in mid planes (split planes when
    // the centre is an integer), samples exactly on cell faces.
    Camera axis_ortho;
    axis_ortho.ortho = true;
    axis_ortho.azimuth = 0;
    axis_ortho.elevation = 0;
    c.push_back({"ortho along +y", axis_ortho});
    Camera top;
    top.azimuth = 90;
    top.elevation = 90;
    c.push_back({"perspective from the top (-z)", top});
    Camera side;
    side.azimuth = 270;
    side.elevation = 0;
    side.fov = 50;
    c.push_back({"perspective along +x", side});
    Camera inside;
    inside.azimuth = 200;
    inside.elevation = -30;
    inside.distance = 0.4;  // the eye inside the volume
    inside.fov = 90;
    c.push_back({"inside", inside});
    if (testing::quick()) c = {c[0], c[2], c[5]};
    return c;
}

inline std::string describe(const std::string& cam, std::size_t tf, const RenderOptions& o) {
    return "camera " + cam + ", tf " + std::to_string(tf) + (o.shading ? ", shaded" : "") +
           (o.transparent ? ", transparent" : "") + ", step " + std::to_string(o.step);
}

}  // namespace kdskip
