// SPDX-License-Identifier: Apache-2.0
#pragma once
// Small PNG charts for the benchmark reports: stacked bars, grouped (e.g. one
// group per transfer function, one bar per builder, one segment per phase),
// with a legend, a linear y axis with "nice" ticks and text from
// stb_easy_font. Enough to reproduce the paper's Figures 5-8, no more.
#include <filesystem>
#include <string>
#include <vector>

#include "tools/png.hpp"

namespace kdskip::chart {

struct Bar {
    std::string label;              // under the bar; may contain '\n'
    std::vector<double> segments;   // one value per series, bottom to top
    std::string top;                // above the bar; empty: the stacked sum
};

struct Group {
    std::string label;  // under the group's bars
    std::vector<Bar> bars;
};

struct StackedBars {
    std::string title;
    std::string y_label = "time (ms)";
    std::vector<std::string> series;  // legend, bottom segment first
    std::vector<Group> groups;
};

png::Pixels render(const StackedBars& chart);

// render() and write it as PNG; kdskip::Error if the file exists and not
// `overwrite`, or cannot be written.
void write_png(const StackedBars& chart, const std::filesystem::path& path, bool overwrite);

}  // namespace kdskip::chart
