// SPDX-License-Identifier: Apache-2.0
// `kdskip chart SPEC.json --out PNG`: a stacked-bar chart from a JSON
// description, for scripts that make their own reports (bench/fast_targets.sh).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "tools/chart.hpp"
#include "util/interrupt.hpp"

namespace kdskip::cli {

using nlohmann::json;

// The spec: {"title": T, "y_label": Y, "series": [S...], "groups": [{"label": G,
// "bars": [{"label": B, "segments": [v per series], "top": text (optional)}]}]}.
int run_chart(const ChartOptions& o) {
    check_png_out(o.out, o.force);
    std::ifstream in(o.spec);
    if (!in) throw Error(ErrorCode::Io, o.spec + ": cannot read");
    const json j = json::parse(in, nullptr, false);
    if (j.is_discarded()) throw Error(ErrorCode::Format, o.spec + ": not valid JSON");
    chart::StackedBars c;
    try {
        c.title = j.value("title", std::string());
        c.y_label = j.value("y_label", c.y_label);
        for (const auto& s : j.at("series")) c.series.push_back(s.get<std::string>());
        for (const auto& g : j.at("groups")) {
            chart::Group group{g.at("label").get<std::string>(), {}};
            for (const auto& b : g.at("bars")) {
                chart::Bar bar{b.at("label").get<std::string>(), {}, b.value("top", std::string())};
                for (const auto& v : b.at("segments")) {
                    const double x = v.get<double>();
                    if (!std::isfinite(x) || x < 0) throw Error(ErrorCode::Format, o.spec + ": segments must be finite and >= 0");
                    bar.segments.push_back(x);
                }
                if (bar.segments.size() != c.series.size())
                    throw Error(ErrorCode::Format, o.spec + ": bar \"" + bar.label + "\" has " + std::to_string(bar.segments.size()) +
                                " segments for " + std::to_string(c.series.size()) + " series");
                group.bars.push_back(std::move(bar));
            }
            c.groups.push_back(std::move(group));
        }
    } catch (const json::exception& e) {
        throw Error(ErrorCode::Format, o.spec + ": not a chart description (" + std::string(e.what()) + ")");
    }
    if (c.series.empty() || c.groups.empty()) throw Error(ErrorCode::Format, o.spec + ": no series or no groups");
    {
        const interrupt::Scope deferred;  // a signal waits until the PNG is whole (or its temporary file gone)
        chart::write_png(c, o.out, o.force);
    }
    std::printf("%s\n", o.out.c_str());
    return 0;
}

}  // namespace kdskip::cli
