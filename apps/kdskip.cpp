// SPDX-License-Identifier: Apache-2.0
// kdskip: k-d trees for empty-space skipping in direct volume rendering.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <string>
#include <string_view>

#include "commands.hpp"
#include "kdskip/version.hpp"
#include "util/interrupt.hpp"

namespace {

// Every error is one line (control characters escaped: kdskip::cli::one_line).
void print_error(std::string_view message) {
    std::fprintf(stderr, "kdskip: error: %s\n", kdskip::cli::one_line(message).c_str());
}

// Edit distance, for "did you mean" on a mistyped subcommand.
std::size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diagonal = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
            diagonal = up;
        }
    }
    return row[b.size()];
}

// CLI11 answers an unknown first word with "A subcommand is required";
// this names the word and the closest command instead.
void check_command(const CLI::App& app, int argc, char** argv) {
    if (argc >= 2 && argv[1][0] == '-') return;
    std::vector<std::string> names;
    for (const CLI::App* sub : app.get_subcommands({})) names.push_back(sub->get_name());
    std::string all;
    for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
    if (argc < 2) throw kdskip::Error("a command is required: " + all + " (kdskip --help describes them)");
    const std::string word = argv[1];
    if (std::find(names.begin(), names.end(), word) != names.end()) return;
    std::string best;
    std::size_t best_distance = std::string::npos;
    for (const auto& n : names) {
        const std::size_t d = edit_distance(word, n);
        if (d < best_distance) best_distance = d, best = n;
    }
    std::string message = "unknown command \"" + word + "\"";
    if (best_distance <= std::max<std::size_t>(2, word.size() / 3))
        message += "; did you mean \"" + best + "\"?";
    else
        message += "; commands: " + all;
    throw kdskip::Error(message);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"kdskip: rapid k-d tree construction for empty-space skipping in sparse volumes"};
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string("kdskip ") + kdskip::kVersion);

    kdskip::cli::BuildOptions build;
    auto* b = app.add_subcommand("build", "build the k-d tree of a volume under a transfer function");
    kdskip::cli::add_input_options(b, build.input, true, true);
    kdskip::cli::add_build_options(b, build);
    b->add_option("--toggle", build.toggle,
                  "with --labels: rebuild alternately with label ID shown and hidden (a label toggled in a viewer), "
                  "timed like --alternate; the tree reported is the table's")
        ->type_name("ID");
    auto* save = b->add_option("--save", build.save, "write the tree to a kdskip tree file (docs/tree-format.md)")
                     ->type_name("FILE");
    b->add_flag("--force", build.force, "let --save replace an existing file")->needs(save);
    b->add_flag("--read-pass", build.read_pass,
                "fast builder: also time one plain read of the voxels it classified (the memory floor)");

    kdskip::cli::InfoOptions info;
    auto* i = app.add_subcommand("info", "print dims, type, value range and a histogram of a volume, or the header "
                                         "and counts of a tree file");
    kdskip::cli::add_input_options(i, info.input, false);
    i->add_flag("--json", info.json, "print one JSON object (tree files, --devices, --labels)");
    kdskip::cli::add_labels_option(i, info.labels,
                                   "list the labels of an integer volume with their voxel counts (after the volume), "
                                   "and names, colours and visibility from TABLE (docs/labels.md)");
    i->add_flag("--devices", info.devices,
                "list the GPU devices and displays EGL offers, and the OpenGL renderer of each (for --device gl)");
    i->get_option("volume")->required(false);

    std::optional<int> demo_threads;
    auto* d = app.add_subcommand("demo", "all builders on a built-in procedural sparse volume");
    kdskip::cli::add_threads_option(d, demo_threads);

    kdskip::cli::RenderOptions render;
    auto* r = app.add_subcommand("render", "ray-cast an image of a volume, with lossless empty-space skipping");
    kdskip::cli::add_input_options(r, render.input, true, true);
    kdskip::cli::add_render_options(r, render);

    kdskip::cli::BenchOptions bench;
    auto* bn = app.add_subcommand("bench", "time every builder on every (volume, TF) pair; tables, CSV, charts");
    bn->add_option("volume", bench.volumes, "volume files");
    kdskip::cli::add_volume_source_options(bn, bench.source);
    // Repeatable, and kept in command-line order across both options.
    bn->add_option_function<std::string>("--tf", [&](const std::string& v) { bench.tfs.push_back("file:" + v); },
                                         "ParaView transfer function preset (JSON); repeatable")
        ->type_name("FILE")
        ->trigger_on_parse()
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    bn->add_option_function<std::string>("--alpha-range", [&](const std::string& v) { bench.tfs.push_back("range:" + v); },
                                         "opacity 1 for LO <= value <= HI; repeatable")
        ->type_name("LO:HI")
        ->trigger_on_parse()
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    bn->add_option("--tf-range", bench.tf_range, kdskip::cli::tf_range_help() + "; for every --tf")
        ->type_name("data|preset|auto|LO:HI")
        ->capture_default_str();
    bn->add_option("--builders", bench.builders, "comma-separated builders: " + kdskip::cli::builder_list() + " (default: all)");
    kdskip::cli::one_of(bn->add_option("--mode", bench.mode, "occupancy: voxel (the paper's), cell or label"), "mode",
                        kdskip::cli::mode_names())
        ->capture_default_str();
    kdskip::cli::add_threads_option(bn, bench.threads);
    bn->add_flag("--scaling", bench.scaling, "also run every builder on 1 thread");
    bn->add_option("--repeat", bench.repeat, "prepare once, rebuild N times, report medians")->capture_default_str();
    bn->add_flag("--json", bench.json, "print {\"machine\", \"results\"} as JSON");
    bn->add_option("--out", bench.out, "also write table.md, results.csv, bench.json and PNG charts here")
        ->type_name("DIR");
    bn->add_flag("--force", bench.force, "overwrite existing files in --out");
    bn->add_option("--merge", bench.merge, "report on earlier `bench --json` outputs instead of running");
    kdskip::cli::BenchEditOptions bench_edit;
    auto* be = bn->add_subcommand("edit", "time a viewer's edit: a label toggled (--labels) beside --skip none, or one "
                                          "channel's TF dragged (several --channel) beside each channel alone");
    kdskip::cli::add_bench_edit_options(be, bench_edit);

    kdskip::cli::ChartOptions chart;
    auto* ch = app.add_subcommand("chart", "draw a stacked-bar PNG from a JSON description (for report scripts)");
    ch->add_option("spec", chart.spec, "JSON: title, y_label, series, groups of bars with one segment per series")
        ->required();
    ch->add_option("--out", chart.out, "PNG to write")->required();
    ch->add_flag("--force", chart.force, "overwrite --out if it exists");

    kdskip::cli::ResampleOptions resample;
    auto* rs = app.add_subcommand("resample", "trilinear resampling to new dims (synthetic volumes for benchmarks)");
    rs->add_option("in", resample.in, "volume file")->required();
    kdskip::cli::add_volume_source_options(rs, resample.source);
    rs->add_option("out", resample.out, "file to write (never overwritten): .nrrd, or name_XxYxZ_type.raw (.raw.gz)")
        ->required();
    rs->add_option("--dims", resample.dims, "new dims")->type_name("X,Y,Z|XxYxZ")->required();
    kdskip::cli::add_threads_option(rs, resample.threads);

    kdskip::cli::ViewOptions view;
    auto* v = app.add_subcommand("view", "an interactive window: the volume, a transfer-function editor, the tree "
                                         "rebuilt at every edit (docs/viewer.md)");
    kdskip::cli::add_input_options(v, view.input, true, true);
    kdskip::cli::add_view_options(v, view);

    kdskip::cli::refuse_empty_values(app);
    try {
        check_command(app, argc, argv);
        app.parse(argc, argv);
    } catch (const kdskip::Error& e) {
        print_error(e.what());
        return 2;
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        print_error(e.what());
        return 2;
    }
#ifdef KDSKIP_CLI_PARSE_ONLY  // fuzz/fuzz_cli.cpp: the arguments are parsed, nothing is run
    return 0;
#endif
    try {
        build.mode_given = b->get_option("--mode")->count() > 0;
        if (b->parsed()) return kdskip::cli::run_build(build);
        if (i->parsed()) return kdskip::cli::run_info(info);
        if (d->parsed()) return kdskip::cli::run_demo(demo_threads);
        if (r->parsed()) return kdskip::cli::run_render(render);
        if (be->parsed()) return kdskip::cli::run_bench_edit(bench_edit);
        if (bn->parsed()) return kdskip::cli::run_bench(bench);
        if (rs->parsed()) return kdskip::cli::run_resample(resample);
        if (ch->parsed()) return kdskip::cli::run_chart(chart);
        if (v->parsed()) return kdskip::cli::run_view(view);
    } catch (const kdskip::Error& e) {
        print_error(e.what());
        return 2;
    } catch (const std::bad_alloc&) {
        print_error("out of memory");
        return 2;
    } catch (const kdskip::interrupt::Interrupted& e) {
        // The command stopped between work items and removed its partial output.
        std::fprintf(stderr, "kdskip: interrupted by %s; no partial output left\n",
                     kdskip::interrupt::signal_name(e.signal()).c_str());
        return kdskip::interrupt::exit_status(e.signal());
    }
    return 0;
}
