// SPDX-License-Identifier: Apache-2.0
// The reports of `kdskip bench`: the paper's Table 1 as Markdown with computed
// summary sentences, a CSV of every result, PNG charts of the phases (its
// Figures 5-8) and the text table of the terminal. All are made from results
// (a run's or --merge's), so both paths produce the same files.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "bench.hpp"
#include "kdskip/error.hpp"
#include "tools/chart.hpp"
#include "util/atomic_file.hpp"

namespace kdskip::cli::bench {

using nlohmann::json;
namespace fs = std::filesystem;
namespace field = report::field;

std::string fmt(const char* format, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, format, v);
    return buf;
}

namespace {

// "aneurism" for "aneurism_256x256x256_uint8": the data set, as table headers and chart titles say it.
std::string short_name(const std::string& name) { return name.substr(0, name.find('_')); }

// min-max (median) of a list, for the summary sentences.
std::string spread(std::vector<double> v, const char* unit) {
    std::sort(v.begin(), v.end());
    return fmt("%.2f", v.front()) + unit + " to " + fmt("%.2f", v.back()) + unit + " (median " +
           fmt("%.2f", report::median(v)) + unit + ")";
}

void write_text(OutPlan& plan, const std::string& name, const std::string& text) {
    write_file_atomically(plan.file(name), text, plan.force || plan.written.contains(name));
    plan.written.insert(name);
}

// The paper's Table 1: data sets x TFs as columns, builders as rows, total
// rebuild time; at most 4 data sets per table (as the paper's) to stay legible.
std::string markdown(const Study& s, const json& machine) {
    std::ostringstream md;
    md << "Machine: " << std::string(machine[field::cpu]) << ", " << int(machine[field::cores]) << " cores, "
       << fmt("%.0f", double(machine[field::memory_bytes]) / (1 << 30)) << " GiB; "
       << std::string(machine[field::compiler]) << "; " << std::string(machine[field::date]) << ".\n\n";
    md << "Median `total` rebuild time in ms (classify + index + split; `prepare` excluded) per data set and TF.\n\n";
    const std::size_t n = s.volumes.size(), tables = (n + 3) / 4, per = (n + tables - 1) / tables;
    for (std::size_t start = 0; start < n; start += per) {
        std::vector<std::pair<std::string, std::string>> cols;
        for (std::size_t i = start; i < std::min(n, start + per); ++i)
            for (const auto& tf : s.tfs.at(s.volumes[i])) cols.emplace_back(s.volumes[i], tf);
        md << "| |";
        for (const auto& [v, tf] : cols) {
            const auto& d = s.first(v, tf).volume_dims;
            md << " " << short_name(v) << "<br>" << d[0] << "x" << d[1] << "x" << d[2] << "<br>TF " << tf << " |";
        }
        md << "\n|---|";
        for (std::size_t c = 0; c < cols.size(); ++c) md << "---:|";
        md << "\n";
        // Rows: what the TF makes of the tree (equal for every builder), then times.
        auto row = [&](const std::string& head, auto cell) {
            md << "| " << head << " |";
            for (const auto& [v, tf] : cols) md << " " << cell(v, tf) << " |";
            md << "\n";
        };
        row("leaves", [&](auto& v, auto& tf) { return std::to_string(s.first(v, tf).tree.leaf_count); });
        row("empty space removed",
            [&](auto& v, auto& tf) { return fmt("%.1f %%", 100.0 * s.first(v, tf).tree.empty_removed); });
        row("rebuilds (median of)", [&](auto& v, auto& tf) { return std::to_string(s.first(v, tf).repeat); });
        std::set<int, std::greater<>> counts;
        for (const auto& col : cols) counts.insert(s.threads.at(col.first).begin(), s.threads.at(col.first).end());
        for (int t : counts)
            for (const auto& b : s.builders)
                row("`" + b + "`, " + std::to_string(t) + (t == 1 ? " thread" : " threads"), [&](auto& v, auto& tf) {
                    const Result* x = s.find(v, tf, b, t);
                    return x ? ms(x->times.total) : std::string("–");
                });
        md << "\n";
    }

    // The paper states its Table 1 as ranges over the TFs ("SER-SPLIT
    // 0.03-0.05 s"); the same here, in seconds, for comparison.
    md << "Range of `total` over the TFs of each data set, in seconds, at the most threads run:\n\n| data set |";
    for (const auto& b : s.builders) md << " `" << b << "` |";
    md << "\n|---|";
    for (std::size_t i = 0; i < s.builders.size(); ++i) md << "---:|";
    md << "\n";
    for (const auto& v : s.volumes) {
        md << "| " << short_name(v) << ", " << s.most_threads(v) << " threads |";
        for (const auto& b : s.builders) {
            std::vector<double> t;
            for (const auto& tf : s.tfs.at(v))
                if (const Result* x = s.find(v, tf, b, s.most_threads(v))) t.push_back(x->times.total / 1000);
            std::sort(t.begin(), t.end());
            md << " " << (t.empty() ? "–" : t.size() == 1 || fmt("%.3g", t.front()) == fmt("%.3g", t.back())
                                                  ? fmt("%.3g", t.front())
                                                  : fmt("%.3g", t.front()) + "–" + fmt("%.3g", t.back()))
               << " |";
        }
        md << "\n";
    }
    md << "\n";

    // Ratios, computed rather than written by hand so that a rerun keeps
    // them true: each builder against the first (the baseline, `ser`), thread
    // scaling, and where the split phase dominates.
    md << "Summary (computed from the results above):\n\n";
    const std::string& base = s.builders.front();
    for (const auto& b : s.builders) {
        std::vector<double> speedup, scale, split_share;
        std::vector<std::string> split_dominates, split_minor;
        int faster = 0;
        for (const auto& v : s.volumes) {
            const int t = s.most_threads(v);
            for (const auto& tf : s.tfs.at(v)) {
                const Result* x = s.find(v, tf, b, t);
                if (!x) continue;
                if (const Result* y = s.find(v, tf, base, t); y && b != base) {
                    speedup.push_back(y->times.total / x->times.total);
                    faster += x->times.total < y->times.total;
                }
                if (const Result* one = s.find(v, tf, b, 1); one && t > 1)
                    scale.push_back(one->times.total / x->times.total);
                const double share = x->times.split / x->times.total;
                split_share.push_back(share);
                (share > 0.5 ? split_dominates : split_minor).push_back(short_name(v) + " " + tf);
            }
        }
        if (split_share.empty()) continue;
        md << "- `" << b << "`:";
        if (!speedup.empty())
            md << " " << faster << " of " << speedup.size() << " cases faster than `" << base << "`, speed-up `" << base
               << "`/`" << b << "` " << spread(speedup, "x") << ";";
        if (!scale.empty()) md << " 1 thread -> all threads " << spread(scale, "x") << ";";
        for (double& x : split_share) x *= 100;
        md << " split phase " << spread(split_share, " %") << " of total";
        if (!split_dominates.empty()) {
            // Name the shorter list: where split dominates, or where it does not.
            const bool most = split_dominates.size() > split_minor.size();
            const auto& named = most ? split_minor : split_dominates;
            md << ", above half in " << split_dominates.size() << " of " << split_share.size();
            if (!named.empty()) md << (most ? " (all but " : " (");
            for (std::size_t i = 0; i < named.size(); ++i) md << (i ? ", " : "") << named[i];
            if (!named.empty()) md << ")";
        }
        md << ".\n";
    }
    return md.str();
}

// One row per result; the columns are the JSON's field names (phase times
// as PHASE_ms), numbers written as the JSON writes them.
std::string csv(const std::vector<Result>& results) {
    std::ostringstream out;
    out << field::volume << "," << field::volume_dims << "," << field::tf << "," << field::builder << ","
        << field::threads << "," << field::mode << "," << field::repeat << "," << field::leaf_count << ","
        << field::node_count << "," << field::occupied << "," << field::empty_removed;
    for (const char* p : field::phases) out << "," << p << "_ms";
    out << "," << field::aux_bytes << "\n";
    auto text = [](const std::string& s) {  // RFC 4180 quoting where needed
        if (s.find_first_of(",\"\n") == std::string::npos) return s;
        std::string q = "\"";
        for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
        return q + "\"";
    };
    auto number = [](double v) { return json(v).dump(); };
    for (const auto& x : results) {
        const auto& d = x.volume_dims;
        const PhaseTimes& t = x.times;
        out << text(x.volume) << "," << d[0] << "x" << d[1] << "x" << d[2] << "," << text(x.tf) << "," << x.builder
            << "," << x.threads << "," << x.mode << "," << x.repeat << "," << x.tree.leaf_count << ","
            << x.tree.node_count << "," << x.tree.occupied << "," << number(x.tree.empty_removed);
        for (double v : {t.prepare, t.classify, t.index, t.split, t.total}) out << "," << number(v);
        out << "," << x.aux_bytes << "\n";
    }
    return out.str();
}

// Figures 5-8 of the paper: per data set, one group of stacked bars per TF.
chart::StackedBars phase_chart(const Study& s, const std::string& v, bool scaling) {
    const int most = s.most_threads(v);
    chart::StackedBars c;
    c.title = short_name(v) + (scaling ? ": 1 vs " + std::to_string(most) + " threads"
                                       : ": phases per rebuild, " + std::to_string(most) + " threads");
    c.series = {"classify", "index", "split"};
    for (const auto& tf : s.tfs.at(v)) {
        chart::Group g{"TF " + tf, {}};
        for (const auto& b : s.builders)
            for (int t : s.threads.at(v)) {
                if (!scaling && t != most) continue;
                const Result* x = s.find(v, tf, b, t);
                if (!x) continue;
                g.bars.push_back({scaling ? b + "\n" + std::to_string(t) + " thr" : b,
                                  {x->times.classify, x->times.index, x->times.split},
                                  ms(x->times.total)});  // medians of the phases need not add up to the median total
            }
        c.groups.push_back(std::move(g));
    }
    return c;
}

}  // namespace

std::string ms(double v) { return fmt(v < 10 ? "%.2f" : v < 100 ? "%.1f" : "%.0f", v); }

Study::Study(const std::vector<Result>& r) : results(r) {
    auto add = [](std::vector<std::string>& v, const std::string& s) {
        if (std::find(v.begin(), v.end(), s) == v.end()) v.push_back(s);
    };
    for (const auto& x : results) {
        add(volumes, x.volume);
        add(tfs[x.volume], x.tf);
        add(builders, x.builder);
        threads[x.volume].insert(x.threads);
    }
}

const Result* Study::find(const std::string& v, const std::string& tf, const std::string& b, int t) const {
    for (const auto& x : results)
        if (x.volume == v && x.tf == tf && x.builder == b && x.threads == t) return &x;
    return nullptr;
}

const Result& Study::first(const std::string& v, const std::string& tf) const {
    for (const auto& x : results)
        if (x.volume == v && x.tf == tf) return x;
    throw Error(ErrorCode::Internal, "internal: no result for " + v + ", " + tf);
}

std::vector<std::string> planned_files(const std::vector<std::string>& volumes, const std::vector<bool>& scaling) {
    std::vector<std::string> files = {"bench.json", "table.md", "results.csv"};
    for (std::size_t i = 0; i < volumes.size(); ++i) {
        files.push_back(volumes[i] + "_phases.png");
        if (scaling[i]) files.push_back(volumes[i] + "_scaling.png");
    }
    return files;
}

OutPlan prepare_out(const std::string& dir, bool force, const std::vector<std::string>& files) {
    OutPlan plan{dir, force, {}};
    std::error_code ec;
    fs::create_directories(plan.dir, ec);
    if (ec || !fs::is_directory(plan.dir)) throw Error(ErrorCode::Io, "--out: cannot create directory " + dir);
    if (::access(plan.dir.c_str(), W_OK) != 0) throw Error(ErrorCode::Io, "--out: directory " + dir + " is not writable");
    for (const auto& f : files) {
        check_output_file(plan.file(f), true);  // never a device, directory or link, --force or not
        std::error_code missing;
        if (!force && fs::exists(fs::symlink_status(plan.file(f), missing)))
            throw Error(ErrorCode::Io, "--out: " + plan.file(f).string() + " exists (use --force to overwrite)");
    }
    return plan;
}

void write_results(OutPlan& plan, const Run& run) {
    write_text(plan, "bench.json", report::dump(to_json(run), 1) + "\n");
}

void write_reports(OutPlan& plan, const Run& run) {
    const Study s(run.results);
    write_results(plan, run);
    write_text(plan, "table.md", markdown(s, run.machine));
    write_text(plan, "results.csv", csv(run.results));
    for (const auto& v : s.volumes) {
        chart::write_png(phase_chart(s, v, false), plan.file(v + "_phases.png"), plan.force);
        if (s.scaling(v)) chart::write_png(phase_chart(s, v, true), plan.file(v + "_scaling.png"), plan.force);
    }
}

void print_table(const std::vector<Result>& results) {
    std::printf("%-32s %-14s %-10s %4s %7s %8s %9s %9s %9s %9s %9s\n", "volume", "tf", "builder", "thr", "leaves",
                "removed", "classify", "index", "split", "total", "aux MiB");
    for (const auto& x : results) {
        const PhaseTimes& t = x.times;
        std::printf("%-32s %-14s %-10s %4d %7d %7.2f%% %9.3f %9.3f %9.3f %9.3f %9.2f\n", x.volume.c_str(),
                    x.tf.c_str(), x.builder.c_str(), x.threads, int(x.tree.leaf_count), 100.0 * x.tree.empty_removed,
                    t.classify, t.index, t.split, t.total, double(x.aux_bytes) / (1024.0 * 1024.0));
    }
}

}  // namespace kdskip::cli::bench
