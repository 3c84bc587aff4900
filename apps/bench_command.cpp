// `kdskip bench`: the paper's study (Zellmann et al. 2018, Table 1 and
// Figures 5-8) on any volumes, TFs and builders, and `kdskip resample`, which
// makes the synthetic large volumes for it.
//
// Results are JSON objects from the start: a run prints them, `--merge` reads
// them back from earlier runs, and every report (Markdown table, CSV, PNG
// charts) is made from them, so both paths produce the same files.
#include <omp.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "commands.hpp"
#include "kdskip/procedural.hpp"
#include "util/chart.hpp"
#include "util/report.hpp"
#include "util/timer.hpp"

namespace kdskip::cli {

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// ---------------------------------------------------------------- inputs

struct NamedTf {
    std::string label;  // as the reports show it: "40:255" or the file name
    TransferFunction tf;
};

std::vector<NamedTf> load_tfs(const std::vector<std::string>& specs) {
    std::vector<NamedTf> out;
    for (const auto& spec : specs) {
        InputOptions in;
        std::string label;
        if (spec.starts_with("file:")) {
            in.tf = spec.substr(5);
            label = fs::path(in.tf).filename().string();
        } else {
            in.alpha_range = label = spec.substr(6);  // "range:LO:HI"
        }
        for (const auto& t : out)
            if (t.label == label) throw Error("transfer function " + label + " is given twice");
        out.push_back({label, in.transfer_function()});
    }
    return out;
}

std::vector<std::string> parse_builders(const std::string& list) {
    if (list.empty()) return builder_names();
    const auto& known = builder_names();
    std::vector<std::string> out;
    std::stringstream ss(list);
    for (std::string name; std::getline(ss, name, ',');) {
        if (std::find(known.begin(), known.end(), name) == known.end()) {
            std::string all;
            for (const auto& k : known) all += (all.empty() ? "" : ", ") + k;
            throw Error("--builders: unknown builder \"" + name + "\" (known: " + all + ")");
        }
        if (std::find(out.begin(), out.end(), name) != out.end())
            throw Error("--builders: \"" + name + "\" is listed twice");
        out.push_back(name);
    }
    if (out.empty() || list.back() == ',') throw Error("--builders: expected a comma-separated list, got \"" + list + "\"");
    return out;
}

// "aneurism_256x256x256_uint8" for ".../aneurism_256x256x256_uint8.raw.gz".
std::string volume_name(const std::string& path) {
    fs::path p = fs::path(path).filename();
    if (p.extension() == ".gz") p = p.stem();
    return p.stem().string();
}
// "aneurism" for that: the data set, as table headers and chart titles say it.
std::string short_name(const std::string& name) { return name.substr(0, name.find('_')); }

// ---------------------------------------------------------------- machine

json machine_json() {
    std::string cpu = "unknown";
    std::ifstream info("/proc/cpuinfo");
    for (std::string line; std::getline(info, line);)
        if (line.starts_with("model name")) {
            cpu = line.substr(line.find(':') + 2);
            break;
        }
    utsname u{};
    ::uname(&u);
    char date[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    return {{"cpu", cpu},
            {"cores", omp_get_num_procs()},
            {"memory_bytes", std::int64_t(::sysconf(_SC_PHYS_PAGES)) * ::sysconf(_SC_PAGE_SIZE)},
            {"compiler", std::string("g++ ") + __VERSION__},
            {"os", std::string(u.sysname) + " " + u.release},
            {"date", date}};
}

// ---------------------------------------------------------------- outputs

// The files --out writes, all checked before any work so that a long run
// cannot end in "file exists".
struct OutPlan {
    fs::path dir;
    bool force = false;
    fs::path file(const std::string& name) const { return dir / name; }
};

std::vector<std::string> planned_files(const std::vector<std::string>& volumes, const std::vector<bool>& scaling) {
    std::vector<std::string> files = {"bench.json", "table.md", "results.csv"};
    for (std::size_t i = 0; i < volumes.size(); ++i) {
        files.push_back(volumes[i] + "_phases.png");
        if (scaling[i]) files.push_back(volumes[i] + "_scaling.png");
    }
    return files;
}

OutPlan prepare_out(const BenchOptions& o, const std::vector<std::string>& files) {
    OutPlan plan{o.out, o.force};
    std::error_code ec;
    fs::create_directories(plan.dir, ec);
    if (ec || !fs::is_directory(plan.dir)) throw Error("--out: cannot create directory " + o.out);
    if (::access(plan.dir.c_str(), W_OK) != 0) throw Error("--out: directory " + o.out + " is not writable");
    for (const auto& f : files)
        if (!o.force && fs::exists(plan.file(f)))
            throw Error("--out: " + plan.file(f).string() + " exists (use --force to overwrite)");
    return plan;
}

void write_text(const OutPlan& plan, const std::string& name, const std::string& text) {
    const fs::path p = plan.file(name);
    std::ofstream f(p, std::ios::binary);
    f << text;
    if (!f.flush()) throw Error(p.string() + ": cannot write");
}

std::string fmt(const char* format, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, format, v);
    return buf;
}
// About 3 significant digits, never an exponent.
std::string ms(double v) { return fmt(v < 10 ? "%.2f" : v < 100 ? "%.1f" : "%.0f", v); }

// Results indexed for reporting: volumes, TFs per volume and builders in
// order of first appearance.
struct Study {
    const json& results;
    std::vector<std::string> volumes, builders;
    std::map<std::string, std::vector<std::string>> tfs;        // per volume
    std::map<std::string, std::set<int, std::greater<>>> threads;  // per volume, most first

    explicit Study(const json& r) : results(r) {
        auto add = [](std::vector<std::string>& v, const std::string& s) {
            if (std::find(v.begin(), v.end(), s) == v.end()) v.push_back(s);
        };
        for (const auto& x : results) {
            const std::string v = x["volume"];
            add(volumes, v);
            add(tfs[v], x["tf"]);
            add(builders, x["builder"]);
            threads[v].insert(int(x["threads"]));
        }
    }
    const json* find(const std::string& v, const std::string& tf, const std::string& b, int t) const {
        for (const auto& x : results)
            if (x["volume"] == v && x["tf"] == tf && x["builder"] == b && x["threads"] == t) return &x;
        return nullptr;
    }
    int most_threads(const std::string& v) const { return *threads.at(v).begin(); }
    bool scaling(const std::string& v) const { return threads.at(v).size() > 1; }
};

double total(const json& x) { return double(x["timings_ms"]["total"]); }
double phase(const json& x, const char* p) { return double(x["timings_ms"][p]); }

// min-max (median) of a list, for the summary sentences.
std::string spread(std::vector<double> v, const char* unit) {
    std::sort(v.begin(), v.end());
    return fmt("%.2f", v.front()) + unit + " to " + fmt("%.2f", v.back()) + unit + " (median " +
           fmt("%.2f", report::median(v)) + unit + ")";
}

// The paper's Table 1: data sets x TFs as columns, builders as rows, total
// rebuild time; at most 4 data sets per table (as the paper's) to stay legible.
std::string markdown(const Study& s, const json& machine) {
    std::ostringstream md;
    md << "Machine: " << std::string(machine["cpu"]) << ", " << int(machine["cores"]) << " cores, "
       << fmt("%.0f", double(machine["memory_bytes"]) / (1 << 30)) << " GiB; " << std::string(machine["compiler"])
       << "; " << std::string(machine["date"]) << ".\n\n";
    md << "Median `total` rebuild time in ms (classify + index + split; `prepare` excluded) per data set and TF.\n\n";
    const std::size_t n = s.volumes.size(), tables = (n + 3) / 4, per = (n + tables - 1) / tables;
    for (std::size_t start = 0; start < n; start += per) {
        std::vector<std::pair<std::string, std::string>> cols;
        for (std::size_t i = start; i < std::min(n, start + per); ++i)
            for (const auto& tf : s.tfs.at(s.volumes[i])) cols.emplace_back(s.volumes[i], tf);
        auto first = [&](const std::string& v, const std::string& tf) -> const json& {
            for (const auto& x : s.results)
                if (x["volume"] == v && x["tf"] == tf) return x;
            throw Error("internal: no result for " + v + ", " + tf);
        };
        md << "| |";
        for (const auto& [v, tf] : cols) {
            const auto& d = first(v, tf)["dims"];
            md << " " << short_name(v) << "<br>" << int(d[0]) << "x" << int(d[1]) << "x" << int(d[2]) << "<br>TF "
               << tf << " |";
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
        row("leaves", [&](auto& v, auto& tf) { return std::to_string(int(first(v, tf)["leaves"])); });
        row("empty space removed", [&](auto& v, auto& tf) {
            return fmt("%.1f %%", 100.0 * double(first(v, tf)["empty_removed"]));
        });
        row("rebuilds (median of)", [&](auto& v, auto& tf) { return std::to_string(int(first(v, tf)["repeat"])); });
        std::set<int, std::greater<>> counts;
        for (std::size_t c = 0; c < cols.size(); ++c) counts.insert(s.threads.at(cols[c].first).begin(), s.threads.at(cols[c].first).end());
        for (int t : counts)
            for (const auto& b : s.builders)
                row("`" + b + "`, " + std::to_string(t) + (t == 1 ? " thread" : " threads"), [&](auto& v, auto& tf) {
                    const json* x = s.find(v, tf, b, t);
                    return x ? ms(total(*x)) : std::string("–");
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
                if (const json* x = s.find(v, tf, b, s.most_threads(v))) t.push_back(total(*x) / 1000);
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
                const json* x = s.find(v, tf, b, t);
                if (!x) continue;
                if (const json* y = s.find(v, tf, base, t); y && b != base) {
                    speedup.push_back(total(*y) / total(*x));
                    faster += total(*x) < total(*y);
                }
                if (const json* one = s.find(v, tf, b, 1); one && t > 1) scale.push_back(total(*one) / total(*x));
                const double share = phase(*x, "split") / total(*x);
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

std::string csv(const json& results) {
    std::ostringstream out;
    out << "volume,dims,tf,builder,threads,mode,repeat,leaves,nodes,occupied,empty_removed,"
           "prepare_ms,classify_ms,index_ms,split_ms,total_ms,aux_bytes\n";
    auto field = [](const std::string& s) {  // RFC 4180 quoting where needed
        if (s.find_first_of(",\"\n") == std::string::npos) return s;
        std::string q = "\"";
        for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
        return q + "\"";
    };
    for (const auto& x : results) {
        const auto& d = x["dims"];
        const auto& t = x["timings_ms"];
        out << field(x["volume"]) << "," << d[0] << "x" << d[1] << "x" << d[2] << "," << field(x["tf"]) << ","
            << std::string(x["builder"]) << "," << x["threads"] << "," << std::string(x["mode"]) << "," << x["repeat"]
            << "," << x["leaves"] << "," << x["nodes"] << "," << x["occupied"] << "," << x["empty_removed"];
        for (const char* p : {"prepare", "classify", "index", "split", "total"}) out << "," << t[p];
        out << "," << x["memory_bytes"]["aux"] << "\n";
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
                const json* x = s.find(v, tf, b, t);
                if (!x) continue;
                g.bars.push_back({scaling ? b + "\n" + std::to_string(t) + " thr" : b,
                                  {phase(*x, "classify"), phase(*x, "index"), phase(*x, "split")},
                                  ms(total(*x))});  // medians of the phases need not add up to the median total
            }
        c.groups.push_back(std::move(g));
    }
    return c;
}

void write_reports(const OutPlan& plan, const json& doc) {
    const Study s(doc["results"]);
    write_text(plan, "bench.json", doc.dump(1) + "\n");
    write_text(plan, "table.md", markdown(s, doc["machine"]));
    write_text(plan, "results.csv", csv(doc["results"]));
    for (const auto& v : s.volumes) {
        chart::write_png(phase_chart(s, v, false), plan.file(v + "_phases.png"), plan.force);
        if (s.scaling(v)) chart::write_png(phase_chart(s, v, true), plan.file(v + "_scaling.png"), plan.force);
    }
}

void print_table(const json& results) {
    std::printf("%-32s %-14s %-10s %4s %7s %8s %9s %9s %9s %9s %9s\n", "volume", "tf", "builder", "thr", "leaves",
                "removed", "classify", "index", "split", "total", "aux MiB");
    for (const auto& x : results) {
        const auto& t = x["timings_ms"];
        std::printf("%-32s %-14s %-10s %4d %7d %7.2f%% %9.3f %9.3f %9.3f %9.3f %9.2f\n",
                    std::string(x["volume"]).c_str(), std::string(x["tf"]).c_str(), std::string(x["builder"]).c_str(),
                    int(x["threads"]), int(x["leaves"]), 100.0 * double(x["empty_removed"]), double(t["classify"]),
                    double(t["index"]), double(t["split"]), double(t["total"]),
                    double(x["memory_bytes"]["aux"]) / (1024.0 * 1024.0));
    }
}

// ---------------------------------------------------------------- running

json merge_runs(const std::vector<std::string>& files) {
    json doc = {{"machine", nullptr}, {"results", json::array()}};
    for (const auto& f : files) {
        std::ifstream in(f);
        if (!in) throw Error("--merge: cannot read " + f);
        json j = json::parse(in, nullptr, false);
        if (j.is_discarded() || !j.is_object() || !j.contains("results") || !j["results"].is_array() ||
            !j.contains("machine"))
            throw Error("--merge: " + f + " is not the output of kdskip bench --json");
        if (doc["machine"].is_null()) doc["machine"] = j["machine"];  // the first run's machine
        for (auto& r : j["results"]) {
            // Every field the reports read, with its type, so that a hand-edited
            // file fails here with its name rather than deep in a report.
            try {
                (void)std::string(r.at("volume")), (void)std::string(r.at("tf")), (void)std::string(r.at("builder"));
                (void)std::string(r.at("mode")), (void)int(r.at("threads")), (void)int(r.at("repeat"));
                (void)std::int64_t(r.at("leaves")), (void)std::int64_t(r.at("nodes")), (void)std::int64_t(r.at("occupied"));
                (void)double(r.at("empty_removed")), (void)std::int64_t(r.at("memory_bytes").at("aux"));
                for (int a = 0; a < 3; ++a) (void)std::int64_t(r.at("dims").at(a));
                for (const char* p : {"prepare", "classify", "index", "split", "total"}) (void)double(r.at("timings_ms").at(p));
            } catch (const json::exception& e) {
                throw Error("--merge: " + f + ": a result lacks a field or has the wrong type (" + e.what() + ")");
            }
            doc["results"].push_back(std::move(r));
        }
    }
    return doc;
}

}  // namespace

int run_bench(const BenchOptions& o) {
    if (o.repeat < 1) throw Error("--repeat must be at least 1, got " + std::to_string(o.repeat));
    const int threads = resolve_threads(o.threads);
    const Mode mode = resolve_mode(o.mode);
    const auto builders = parse_builders(o.builders);

    json doc;
    if (!o.merge.empty()) {
        if (!o.volumes.empty() || !o.tfs.empty()) throw Error("--merge takes no volumes or transfer functions");
        doc = merge_runs(o.merge);
        if (!o.out.empty()) {
            const Study s(doc["results"]);
            std::vector<bool> scaling;
            for (const auto& v : s.volumes) scaling.push_back(s.scaling(v));
            write_reports(prepare_out(o, planned_files(s.volumes, scaling)), doc);
        }
        if (o.json) std::cout << doc.dump() << '\n';
        else print_table(doc["results"]);
        return 0;
    }

    if (o.volumes.empty()) throw Error("bench: no volume given");
    if (o.tfs.empty()) throw Error("bench: a transfer function is required: --tf FILE or --alpha-range LO:HI (repeatable)");
    const auto tfs = load_tfs(o.tfs);  // the TFs first: their errors are cheaper to find than a volume's
    std::vector<std::string> names;
    for (const auto& v : o.volumes) {
        names.push_back(volume_name(v));
        if (std::count(names.begin(), names.end(), names.back()) > 1)
            throw Error("bench: two volumes are named " + names.back() + "; reports need distinct names");
    }
    std::vector<int> thread_counts = {threads};
    if (o.scaling && threads > 1) thread_counts.push_back(1);
    std::optional<OutPlan> plan;
    if (!o.out.empty()) plan = prepare_out(o, planned_files(names, std::vector<bool>(names.size(), thread_counts.size() > 1)));

    doc = {{"machine", machine_json()}, {"results", json::array()}};
    const std::size_t steps = o.volumes.size() * builders.size() * thread_counts.size() * tfs.size();
    std::size_t step = 0;
    bool agree = true;
    const Stopwatch clock;
    for (std::size_t vi = 0; vi < o.volumes.size(); ++vi) {
        InputOptions in;
        in.volume = o.volumes[vi];
        const Volume volume = in.load();
        const auto& d = volume.dims();
        std::fprintf(stderr, "kdskip bench: loaded %s (%lldx%lldx%lld %s), %.1f s elapsed\n", names[vi].c_str(),
                     (long long)d[0], (long long)d[1], (long long)d[2], std::string(scalar_name(volume.type())).c_str(),
                     clock.ms() / 1000);
        // Results of this volume in report order (TF, builder, threads), while
        // the loops go builder-first so that each builder prepares once and
        // only one builder's memory is held at a time.
        std::vector<json> slots(tfs.size() * builders.size() * thread_counts.size());
        std::vector<std::optional<Tree>> first(tfs.size());
        for (std::size_t bi = 0; bi < builders.size(); ++bi)
            for (std::size_t ci = 0; ci < thread_counts.size(); ++ci) {
                auto builder = make_builder(builders[bi], thread_counts[ci]);
                builder->prepare(volume, mode);
                for (std::size_t ti = 0; ti < tfs.size(); ++ti) {
                    std::vector<PhaseTimes> runs;
                    Tree tree;
                    for (int r = 0; r < o.repeat; ++r) {
                        tree = builder->build(tfs[ti].tf);
                        runs.push_back(builder->last_times());
                    }
                    const PhaseTimes t = report::median_times(runs);
                    if (!first[ti])
                        first[ti] = tree;
                    else if (!(*first[ti] == tree)) {
                        agree = false;
                        std::fprintf(stderr, "kdskip bench: error: %s and %s disagree on %s, TF %s\n",
                                     builders[0].c_str(), builders[bi].c_str(), names[vi].c_str(), tfs[ti].label.c_str());
                    }
                    slots[(ti * builders.size() + bi) * thread_counts.size() + ci] = {
                        {"volume", names[vi]},
                        {"path", o.volumes[vi]},
                        {"dims", d},
                        {"type", scalar_name(volume.type())},
                        {"mode", mode_name(mode)},
                        {"tf", tfs[ti].label},
                        {"builder", builders[bi]},
                        {"threads", thread_counts[ci]},
                        {"repeat", o.repeat},
                        {"leaves", tree.leaves.size()},
                        {"nodes", tree.nodes.size()},
                        {"occupied", tree.occupied},
                        {"empty_removed", report::empty_space_removed(tree)},
                        {"timings_ms", report::timings_json(t)},
                        {"memory_bytes", {{"aux", builder->aux_bytes()}}}};
                    std::fprintf(stderr, "kdskip bench: [%zu/%zu] %s, TF %s, %s, %d thread%s: total %s ms (median of %d), %.1f s elapsed\n",
                                 ++step, steps, names[vi].c_str(), tfs[ti].label.c_str(), builders[bi].c_str(),
                                 thread_counts[ci], thread_counts[ci] == 1 ? "" : "s", ms(t.total).c_str(), o.repeat,
                                 clock.ms() / 1000);
                }
            }
        for (auto& r : slots) doc["results"].push_back(std::move(r));
    }
    doc["builders_agree"] = agree;

    if (plan) write_reports(*plan, doc);
    if (o.json)
        std::cout << doc.dump() << '\n';
    else
        print_table(doc["results"]);
    return agree ? 0 : 1;
}

int run_resample(const ResampleOptions& o) {
    const Dims dims = report::parse_dims(o.dims);
    const int threads = resolve_threads(o.threads);
    // A raw name that says other dims or type would be misread later.
    if (auto named = parse_raw_name(fs::path(o.out).filename().string()); named && named->dims != dims)
        throw Error(o.out + ": the name says other dims than --dims " + o.dims);
    const Stopwatch clock;
    const Volume in = load_volume(o.in);
    if (auto named = parse_raw_name(fs::path(o.out).filename().string()); named && named->type != in.type())
        throw Error(o.out + ": the name says type " + std::string(scalar_name(named->type)) + ", the volume is " +
                    std::string(scalar_name(in.type())));
    save_raw(procedural::resample(in, dims, threads), o.out);
    std::printf("%s: %lldx%lldx%lld %s resampled from %s (trilinear, synthetic), %.1f s\n", o.out.c_str(),
                (long long)dims[0], (long long)dims[1], (long long)dims[2], std::string(scalar_name(in.type())).c_str(),
                o.in.c_str(), clock.ms() / 1000);
    return 0;
}

// The spec: {"title": T, "y_label": Y, "series": [S...], "groups": [{"label": G,
// "bars": [{"label": B, "segments": [v per series], "top": text (optional)}]}]}.
int run_chart(const ChartOptions& o) {
    std::ifstream in(o.spec);
    if (!in) throw Error(o.spec + ": cannot read");
    const json j = json::parse(in, nullptr, false);
    if (j.is_discarded()) throw Error(o.spec + ": not valid JSON");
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
                    if (!std::isfinite(x) || x < 0) throw Error(o.spec + ": segments must be finite and >= 0");
                    bar.segments.push_back(x);
                }
                if (bar.segments.size() != c.series.size())
                    throw Error(o.spec + ": bar \"" + bar.label + "\" has " + std::to_string(bar.segments.size()) +
                                " segments for " + std::to_string(c.series.size()) + " series");
                group.bars.push_back(std::move(bar));
            }
            c.groups.push_back(std::move(group));
        }
    } catch (const json::exception& e) {
        throw Error(o.spec + ": not a chart description (" + std::string(e.what()) + ")");
    }
    if (c.series.empty() || c.groups.empty()) throw Error(o.spec + ": no series or no groups");
    chart::write_png(c, o.out, o.force);
    std::printf("%s\n", o.out.c_str());
    return 0;
}

}  // namespace kdskip::cli
