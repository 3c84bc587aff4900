// SPDX-License-Identifier: Apache-2.0
#pragma once
// The viewer's transfer-function editor: opacity points over the volume's
// value histogram, a colour map spread over the editor's range, load and
// save as ParaView JSON presets. The model (points, colour map, range) is
// plain C++; draw() is the Dear ImGui widget over it, and the script
// actions call the same edit functions as the mouse.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "kdskip/transfer_function.hpp"
#include "kdskip/volume.hpp"

namespace kdskip::view {

// Counts of the finite values in `bins` equal bins over [lo, hi].
struct Histogram {
    double lo = 0, hi = 1;
    std::vector<double> counts;
    static Histogram of(const Volume& volume, double lo, double hi, int bins);
};

// RGB points over [0, 1] (spread over the editor's range when used).
struct ColorMap {
    std::string name;
    std::vector<ColorPoint> points;
};
// white (what a TF without colours gives), grey, viridis, cool-warm.
const std::vector<ColorMap>& builtin_color_maps();
// The RGBPoints of the first preset of a ParaView JSON file (opacity
// "Points" not needed), from their first..last onto [0, 1]; kdskip::Error
// naming the file otherwise.
ColorMap load_color_map(const std::string& path);

class TfEditor {
public:
    // The editor's value range: the volume's (integer types snap points to
    // whole values).
    TfEditor(double lo, double hi, bool integer, Histogram histogram);

    // The TF of the points and colour map; colours spread over the range.
    // Valid until the next edit.
    const TransferFunction& transfer_function() const;
    // Takes a TF's opacity points (an alpha range as its step points) and
    // its colours as the colour map "from file" (white if it has none).
    void set(const TransferFunction& tf);

    const std::vector<OpacityPoint>& points() const { return points_; }
    // Edits; each keeps the points sorted by value, in the range, opacity in
    // [0, 1]. They return false when nothing changed (an index out of range,
    // the last point deleted).
    int add(double x, double alpha);
    bool move(int index, double x, double alpha);
    bool remove(int index);
    void set_color_map(const ColorMap& map);
    const ColorMap& color_map() const { return map_; }
    double lo() const { return lo_; }
    double hi() const { return hi_; }

    // The ImGui widget (curve, histogram, colour bar, colour maps, load and
    // save). True when the TF changed this frame; dragging() while a point
    // is held.
    bool draw();
    bool dragging() const { return drag_ >= 0; }
    // Loads a preset onto the volume's values (as --tf-range auto does) or
    // saves one; false with message() set when the file is bad.
    bool load(const std::string& path);
    bool save(const std::string& path, bool overwrite);
    // Why the last load/save failed ("" after one that worked).
    const std::string& message() const { return message_; }
    void set_message(std::string m) { message_ = std::move(m); }

private:
    double snap(double x) const;
    double lo_, hi_;
    bool integer_;
    Histogram histogram_;
    double peak_log_ = 1;
    std::vector<OpacityPoint> points_;
    ColorMap map_;
    mutable std::optional<TransferFunction> tf_;  // of points_ and map_; reset by every edit
    std::string message_;
    int drag_ = -1;
    std::array<char, 512> path_{};
    bool overwrite_ = false;
    int map_choice_ = 0;
};

}  // namespace kdskip::view
