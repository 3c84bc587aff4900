// SPDX-License-Identifier: Apache-2.0
#pragma once
// `kdskip view --script FILE.json`: UI actions played one frame at a time
// (docs/viewer.md gives the format). Parsing checks everything up front, so
// that a bad script is one error line before any window opens.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kdskip::view {

struct Action {
    enum class Kind {
        Wait, Camera, Orbit, Zoom, Pan, ResetView, DragPoint, AddPoint, DeletePoint,
        Boxes, Skip, ColorMap, LoadTf, SaveTf, Screenshot, Mouse, Label, LabelsShow
    };
    Kind kind = Kind::Wait;
    int frames = 1;                // frames the action spans (one step each)
    std::array<double, 2> xy{};    // orbit (daz, del), pan (dx, dy), drag/add target (value, opacity)
    double factor = 1;             // zoom
    int index = 0;                 // drag / delete: the point; mouse: the button (0 left, 1 right, 2 middle)
    std::optional<bool> down;      // mouse: press (true) or release (false) the button at the end
    double wheel = 0;              // mouse: wheel turns in the action's first frame
    bool on = false;               // boxes
    std::string text;              // camera, skip, colour map, file paths
    int channel = 0;               // TF actions: whose TF editor (of a multi-channel volume)
    std::int64_t id = 0;           // label: the label id
    std::optional<bool> visible;   // label: the edits asked for
    std::optional<double> opacity;
    std::optional<std::array<double, 3>> color;
    std::optional<std::vector<std::int64_t>> ids;  // labels_show: those ids only; none: all
    std::string name() const;      // "drag_point", ... as the script spells it
};

struct Script {
    std::vector<Action> actions;
    // Each frame waits for its own image (default), so that the log has
    // every frame's tree; false: frames go on as in the window, showing the
    // newest image when it comes (`"wait_for_images": false`).
    bool wait_for_images = true;
};

// A script file; kdskip::Error naming the file and action.
Script load_script(const std::string& path);
// The same from the file's text; `path` only names it in errors (the fuzz
// target fuzz/fuzz_view_script.cpp parses through here).
Script parse_script(std::string_view text, const std::string& path);

}  // namespace kdskip::view
