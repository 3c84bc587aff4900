// SPDX-License-Identifier: Apache-2.0
// `kdskip bench`: the paper's study (Zellmann et al. 2018, Table 1 and
// Figures 5-8) on any volumes, TFs and builders.
//
// A run measures every (volume, TF, builder, threads) into a bench::Result
// (apps/bench.hpp); `--merge` reads results back from earlier runs' JSON, and
// every report (apps/bench_report.cpp) is made from them, so both paths
// produce the same files.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "bench.hpp"
#include "commands.hpp"
#include "util/interrupt.hpp"
#include "util/timer.hpp"

namespace kdskip::cli {

namespace {

namespace fs = std::filesystem;

struct NamedTf {
    std::string label;  // as the reports show it: "40:255" or the file name
    TransferFunction tf;  // before --tf-range places it on a volume (for_volume)
    TfRange range;        // --tf-range for presets; alpha ranges are in the volume's values already
};

std::vector<NamedTf> load_tfs(const std::vector<std::string>& specs, const std::string& tf_range) {
    std::vector<NamedTf> out;
    for (const auto& spec : specs) {
        InputOptions in;
        std::string label;
        if (spec.starts_with("file:")) {
            in.tf = {spec.substr(5)};
            in.tf_range = tf_range;
            label = fs::path(in.tf.front()).filename().string();
        } else {
            label = spec.substr(6);  // "range:LO:HI"
            in.alpha_range = {label};
        }
        for (const auto& t : out)
            if (t.label == label) throw Error("transfer function " + label + " is given twice");
        out.push_back({label, in.transfer_function(), in.range()});
    }
    return out;
}

std::vector<std::string> parse_builders(const std::string& list) {
    if (list.empty()) return builder_names();
    const auto& known = builder_names();
    std::vector<std::string> out;
    std::stringstream ss(list);
    for (std::string name; std::getline(ss, name, ',');) {
        if (std::find(known.begin(), known.end(), name) == known.end())
            throw Error("--builders: unknown builder \"" + name + "\" (known: " + builder_list() + ")");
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

void emit(const BenchOptions& o, std::optional<bench::OutPlan>& plan, const bench::Run& run) {
    if (plan) bench::write_reports(*plan, run);
    if (o.json)
        std::cout << report::dump(bench::to_json(run)) << '\n';
    else
        bench::print_table(run.results);
}

int run_merge(const BenchOptions& o) {
    if (!o.volumes.empty() || !o.tfs.empty()) throw Error("--merge takes no volumes or transfer functions");
    const bench::Run run = bench::merge_runs(o.merge);
    std::optional<bench::OutPlan> plan;
    if (!o.out.empty()) {
        const bench::Study s(run.results);
        std::vector<bool> scaling;
        for (const auto& v : s.volumes) scaling.push_back(s.scaling(v));
        plan = bench::prepare_out(o.out, o.force, bench::planned_files(s.volumes, scaling));
    }
    emit(o, plan, run);
    return 0;
}

}  // namespace

int run_bench(const BenchOptions& o) {
    if (o.repeat < 1) throw Error("--repeat must be at least 1, got " + std::to_string(o.repeat));
    const int threads = resolve_threads(o.threads);
    const Mode mode = resolve_mode(o.mode);
    const auto builders = parse_builders(o.builders);
    if (!o.merge.empty()) return run_merge(o);

    if (o.volumes.empty()) throw Error("bench: no volume given");
    if (o.tfs.empty()) throw Error("bench: a transfer function is required: --tf FILE or --alpha-range LO:HI (repeatable)");
    TfRange::parse(o.tf_range, "--tf-range");  // checked even when every TF is an alpha range
    const auto tfs = load_tfs(o.tfs, o.tf_range);  // the TFs first: their errors are cheaper to find than a volume's
    std::vector<std::string> names;
    for (const auto& v : o.volumes) {
        names.push_back(volume_name(v));
        if (std::count(names.begin(), names.end(), names.back()) > 1)
            throw Error("bench: two volumes are named " + names.back() + "; reports need distinct names");
    }
    std::vector<int> thread_counts = {threads};
    if (o.scaling && threads > 1) thread_counts.push_back(1);
    std::optional<bench::OutPlan> plan;
    if (!o.out.empty())
        plan = bench::prepare_out(o.out, o.force,
                                  bench::planned_files(names, std::vector<bool>(names.size(), thread_counts.size() > 1)));

    bench::Run run{report::machine_json(), {}, true, false};
    const std::size_t steps = o.volumes.size() * builders.size() * thread_counts.size() * tfs.size();
    std::size_t step = 0;
    const Stopwatch clock;
    // SIGINT/SIGTERM from here on stop the run between rebuilds; the
    // measurements finished so far are reported as usual (exit 130/143).
    const interrupt::Scope interruptible;
    auto stopped = [] { return interrupt::pending() != 0; };
    for (std::size_t vi = 0; vi < o.volumes.size() && !stopped(); ++vi) {
        const Volume volume = o.source.load(o.volumes[vi]);
        const auto& d = volume.dims();
        std::fprintf(stderr, "kdskip bench: loaded %s (%lldx%lldx%lld %s), %.1f s elapsed\n", names[vi].c_str(),
                     (long long)d[0], (long long)d[1], (long long)d[2], std::string(scalar_name(volume.type())).c_str(),
                     clock.ms() / 1000);
        // Results of this volume in report order (TF, builder, threads), while
        // the loops go builder-first so that each builder prepares once and
        // only one builder's memory is held at a time.
        std::vector<std::optional<bench::Result>> slots(tfs.size() * builders.size() * thread_counts.size());
        // The results so far, in report order: bench.json is rewritten with
        // them after every measurement, so that they survive whatever ends
        // the run.
        auto finished = [&] {
            bench::Run so_far{run.machine, run.results, run.builders_agree, false};
            for (const auto& r : slots)
                if (r) so_far.results.push_back(*r);
            return so_far;
        };
        std::vector<std::optional<Tree>> first(tfs.size());
        std::vector<TransferFunction> placed;  // each TF on this volume's values
        for (const auto& t : tfs) placed.push_back(for_volume(t.tf, t.range, volume));
        for (std::size_t bi = 0; bi < builders.size() && !stopped(); ++bi)
            for (std::size_t ci = 0; ci < thread_counts.size() && !stopped(); ++ci) {
                auto builder = make_builder(builders[bi], thread_counts[ci]);
                builder->prepare(volume, mode);
                for (std::size_t ti = 0; ti < tfs.size() && !stopped(); ++ti) {
                    std::vector<PhaseTimes> runs;
                    Tree tree;
                    for (int r = 0; r < o.repeat && !stopped(); ++r) {
                        tree = builder->build(placed[ti]);
                        runs.push_back(builder->last_times());
                    }
                    if (int(runs.size()) < o.repeat) break;  // stopped: an unfinished measurement is dropped
                    const PhaseTimes t = report::median_times(runs);
                    if (!first[ti])
                        first[ti] = tree;
                    else if (!(*first[ti] == tree)) {
                        run.builders_agree = false;
                        std::fprintf(stderr, "kdskip bench: error: %s and %s disagree on %s, TF %s\n",
                                     builders[0].c_str(), builders[bi].c_str(), names[vi].c_str(), tfs[ti].label.c_str());
                    }
                    slots[(ti * builders.size() + bi) * thread_counts.size() + ci] = bench::Result{
                        names[vi],
                        o.volumes[vi],
                        d,
                        std::string(scalar_name(volume.type())),
                        std::string(mode_name(mode)),
                        tfs[ti].label,
                        builders[bi],
                        thread_counts[ci],
                        o.repeat,
                        report::TreeSummary::of(tree),
                        t,
                        std::int64_t(builder->aux_bytes())};
                    if (plan) bench::write_results(*plan, finished());
                    std::fprintf(stderr, "kdskip bench: [%zu/%zu] %s, TF %s, %s, %d thread%s: total %s ms (median of %d), %.1f s elapsed\n",
                                 ++step, steps, names[vi].c_str(), tfs[ti].label.c_str(), builders[bi].c_str(),
                                 thread_counts[ci], thread_counts[ci] == 1 ? "" : "s", bench::ms(t.total).c_str(),
                                 o.repeat, clock.ms() / 1000);
                }
            }
        run.results = finished().results;
    }
    const int signal = interrupt::take();
    run.complete = signal == 0;
    if (signal != 0 && run.results.empty()) {
        if (o.json) std::cout << report::dump(bench::to_json(run)) << '\n';
        std::fprintf(stderr, "kdskip bench: interrupted by %s before any measurement finished; nothing written\n",
                     interrupt::signal_name(signal).c_str());
        return interrupt::exit_status(signal);
    }
    emit(o, plan, run);
    if (signal != 0) {
        std::fprintf(stderr, "kdskip bench: interrupted by %s after %zu of %zu measurements; the %zu finished are %s\n",
                     interrupt::signal_name(signal).c_str(), step, steps, step,
                     plan ? ("in " + plan->dir.string() + " (bench.json with \"complete\": false, and its reports)").c_str()
                          : "reported above");
        return interrupt::exit_status(signal);
    }
    return *run.builders_agree ? 0 : 1;
}

}  // namespace kdskip::cli
