#pragma once
// The small shared layer for the CLI, tests and benchmarks: JSON of trees and
// timings, medians, option parsing helpers with the project's error messages.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"

namespace kdskip::report {

nlohmann::json box_json(const Box& b);
// "root", "nodes", "leaves", "occupied", "grid_dims" of the CLI contract.
void add_tree(nlohmann::json& out, const Tree& tree);
nlohmann::json timings_json(const PhaseTimes& t);

double median(std::vector<double> v);
// Median of each phase over repeated builds.
PhaseTimes median_times(const std::vector<PhaseTimes>& runs);

// "LO:HI" -> {lo, hi}; throws kdskip::Error with a clear message.
std::array<double, 2> parse_alpha_range(const std::string& text, const std::string& option = "--alpha-range");
// "X,Y,Z" -> dims; throws kdskip::Error.
Dims parse_dims(const std::string& text);

// Share of the grid's cells outside every leaf, in [0, 1].
double empty_space_removed(const Tree& tree);

}  // namespace kdskip::report
