// SPDX-License-Identifier: Apache-2.0
#pragma once
// The pieces of `kdskip bench`: one result type (serialised once, here), the
// study a set of results makes, and its reports (apps/bench_report.cpp). The
// run loop is apps/bench_command.cpp.
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"
#include "tools/report.hpp"

namespace kdskip::cli::bench {

// One (volume, TF, builder, threads) measurement: median phase times of
// `repeat` rebuilds and the tree they made.
struct Result {
    std::string volume;  // the data set's name ("aneurism_256x256x256_uint8")
    std::string path;    // its file
    Dims volume_dims{};
    std::string type, mode, tf, builder;
    int threads = 1, repeat = 1;
    report::TreeSummary tree;
    PhaseTimes times;
    std::int64_t aux_bytes = 0;
};
nlohmann::json to_json(const Result& r);
// Throws nlohmann::json::exception naming the missing or mistyped field.
Result result_from(const nlohmann::json& in);

// A run, or several merged: the machine (as report::machine_json gives it),
// the results in report order, whether the builders agreed (runs only) and
// whether the run measured everything it was asked to (false: in progress,
// or stopped by a signal; merged: false if any input was).
struct Run {
    nlohmann::json machine;
    std::vector<Result> results;
    std::optional<bool> builders_agree;
    std::optional<bool> complete;
};
nlohmann::json to_json(const Run& run);
// Earlier `bench --json` outputs, one run (the first file's machine).
Run merge_runs(const std::vector<std::string>& files);

// Results indexed for reporting: volumes, TFs per volume and builders in
// order of first appearance.
struct Study {
    const std::vector<Result>& results;
    std::vector<std::string> volumes, builders;
    std::map<std::string, std::vector<std::string>> tfs;           // per volume
    std::map<std::string, std::set<int, std::greater<>>> threads;  // per volume, most first

    explicit Study(const std::vector<Result>& r);
    const Result* find(const std::string& v, const std::string& tf, const std::string& b, int t) const;
    // The first result of a (volume, TF): what the TF makes of the tree is the same for every builder.
    const Result& first(const std::string& v, const std::string& tf) const;
    int most_threads(const std::string& v) const { return *threads.at(v).begin(); }
    bool scaling(const std::string& v) const { return threads.at(v).size() > 1; }
};

// The files --out writes, all checked before any work so that a long run
// cannot end in "file exists".
struct OutPlan {
    std::filesystem::path dir;
    bool force = false;
    std::set<std::string> written;  // files this run wrote: rewritten without --force
    std::filesystem::path file(const std::string& name) const { return dir / name; }
};
// bench.json, table.md, results.csv and the charts of these volumes.
std::vector<std::string> planned_files(const std::vector<std::string>& volumes, const std::vector<bool>& scaling);
OutPlan prepare_out(const std::string& dir, bool force, const std::vector<std::string>& files);

// Every file of --out (write_results first), each written whole or not at
// all (util/atomic_file.hpp).
void write_reports(OutPlan& plan, const Run& run);
// bench.json alone: what a run rewrites after every measurement.
void write_results(OutPlan& plan, const Run& run);
void print_table(const std::vector<Result>& results);

// About 3 significant digits, never an exponent.
std::string ms(double v);
// `v` printed with a printf `format` of one double ("%.2fx").
std::string fmt(const char* format, double v);

}  // namespace kdskip::cli::bench
