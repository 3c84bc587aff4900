// SPDX-License-Identifier: Apache-2.0
// kdskip: k-d trees for empty-space skipping in direct volume rendering.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "commands.hpp"
#include "kdskip/version.hpp"

namespace {

void add_input_options(CLI::App* cmd, kdskip::cli::InputOptions& in, bool with_tf) {
    cmd->add_option("volume", in.volume, "volume file (.raw, .raw.gz, .nrrd, .nhdr, .nii, .nii.gz)")->required();
    cmd->add_option("--dims", in.dims, "dims X,Y,Z of a raw file whose name does not give them");
    cmd->add_option("--type", in.type, "scalar type of such a raw file (uint8, int8, uint16, int16, int32, float32, float64)");
    cmd->add_option("--max-memory", in.max_memory, kdskip::cli::kMaxMemoryHelp)->type_name("SIZE");
    if (!with_tf) return;
    auto* tf = cmd->add_option("--tf", in.tf, "ParaView transfer function preset (JSON)");
    cmd->add_option("--tf-name", in.tf_name, "preset to use from the --tf file (default: the first)");
    auto* range = cmd->add_option("--alpha-range", in.alpha_range, "opacity 1 for LO <= value <= HI, else 0")
                      ->type_name("LO:HI");
    tf->excludes(range);
    range->excludes(tf);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"kdskip: rapid k-d tree construction for empty-space skipping in sparse volumes"};
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string("kdskip ") + kdskip::kVersion);

    kdskip::cli::BuildOptions build;
    auto* b = app.add_subcommand("build", "build the k-d tree of a volume under a transfer function");
    add_input_options(b, build.input, true);
    // [defaults] in --help are the options' initial values (commands.hpp).
    b->add_option("--mode", build.mode, "occupancy: voxel (the paper's) or cell (conservative for trilinear)")
        ->capture_default_str();
    b->add_option("--builder", build.builder, kdskip::cli::builder_list())->capture_default_str();
    b->add_option("--threads", build.threads, "threads (default: all cores)");
    b->add_option("--dl", build.tree.dl, "candidate plane spacing")->capture_default_str();
    b->add_option("--leaf-div", build.tree.leaf_div, "leaf divisor Dleaf")->capture_default_str();
    b->add_option("--gain-div", build.tree.gain_div, "gain divisor Dgain")->capture_default_str();
    b->add_option("--repeat", build.repeat, "prepare once, rebuild N times, report medians")->capture_default_str();
    b->add_flag("--json", build.json, "print one JSON object");
    b->add_option("--alternate", build.alternate,
                  "rebuild alternately under this alpha range and the TF, so that every rebuild follows a TF change "
                  "(a TF being dragged); the tree reported is the TF's")
        ->type_name("LO:HI");
    auto* save = b->add_option("--save", build.save, "write the tree to a kdskip tree file (docs/tree-format.md)")
                     ->type_name("FILE");
    b->add_flag("--force", build.force, "let --save replace an existing file")->needs(save);
    b->add_flag("--read-pass", build.read_pass,
                "fast builder: also time one plain read of the voxels it classified (the memory floor)");

    kdskip::cli::InfoOptions info;
    auto* i = app.add_subcommand("info", "print dims, type, value range and a histogram of a volume, or the header "
                                         "and counts of a tree file");
    add_input_options(i, info.input, false);
    i->add_flag("--json", info.json, "print one JSON object (tree files)");

    std::optional<int> demo_threads;
    auto* d = app.add_subcommand("demo", "all builders on a built-in procedural sparse volume");
    d->add_option("--threads", demo_threads, "threads (default: all cores)");

    kdskip::cli::RenderOptions render;
    auto* r = app.add_subcommand("render", "ray-cast an image of a volume, with lossless empty-space skipping");
    add_input_options(r, render.input, true);
    kdskip::cli::add_render_options(r, render);

    kdskip::cli::BenchOptions bench;
    auto* bn = app.add_subcommand("bench", "time every builder on every (volume, TF) pair; tables, CSV, charts");
    bn->add_option("volume", bench.volumes, "volume files");
    // Repeatable, and kept in command-line order across both options.
    bn->add_option_function<std::string>("--tf", [&](const std::string& v) { bench.tfs.push_back("file:" + v); },
                                         "ParaView transfer function preset (JSON); repeatable")
        ->trigger_on_parse()
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    bn->add_option_function<std::string>("--alpha-range", [&](const std::string& v) { bench.tfs.push_back("range:" + v); },
                                         "opacity 1 for LO <= value <= HI; repeatable")
        ->type_name("LO:HI")
        ->trigger_on_parse()
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    bn->add_option("--builders", bench.builders, "comma-separated builders: " + kdskip::cli::builder_list() + " (default: all)");
    bn->add_option("--mode", bench.mode, "occupancy: voxel (the paper's) or cell")->capture_default_str();
    bn->add_option("--threads", bench.threads, "threads (default: all cores)");
    bn->add_flag("--scaling", bench.scaling, "also run every builder on 1 thread");
    bn->add_option("--repeat", bench.repeat, "prepare once, rebuild N times, report medians")->capture_default_str();
    bn->add_flag("--json", bench.json, "print {\"machine\", \"results\"} as JSON");
    bn->add_option("--out", bench.out, "also write table.md, results.csv, bench.json and PNG charts here");
    bn->add_flag("--force", bench.force, "overwrite existing files in --out");
    bn->add_option("--merge", bench.merge, "report on earlier `bench --json` outputs instead of running");
    bn->add_option("--max-memory", bench.max_memory, kdskip::cli::kMaxMemoryHelp)->type_name("SIZE");

    kdskip::cli::ChartOptions chart;
    auto* ch = app.add_subcommand("chart", "draw a stacked-bar PNG from a JSON description (for report scripts)");
    ch->add_option("spec", chart.spec, "JSON: title, y_label, series, groups of bars with one segment per series")
        ->required();
    ch->add_option("--out", chart.out, "PNG to write")->required();
    ch->add_flag("--force", chart.force, "overwrite --out if it exists");

    kdskip::cli::ResampleOptions resample;
    auto* rs = app.add_subcommand("resample", "trilinear resampling to new dims (synthetic volumes for benchmarks)");
    rs->add_option("in", resample.in, "volume file")->required();
    rs->add_option("out", resample.out, "raw file to write (never overwritten)")->required();
    rs->add_option("--dims", resample.dims, "new dims X,Y,Z")->required();
    rs->add_option("--threads", resample.threads, "threads (default: all cores)");
    rs->add_option("--max-memory", resample.max_memory, kdskip::cli::kMaxMemoryHelp)->type_name("SIZE");

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "kdskip: error: %s\n", e.what());
        return 2;
    }
#ifdef KDSKIP_CLI_PARSE_ONLY  // fuzz/fuzz_cli.cpp: the arguments are parsed, nothing is run
    return 0;
#endif
    try {
        if (b->parsed()) return kdskip::cli::run_build(build);
        if (i->parsed()) return kdskip::cli::run_info(info);
        if (d->parsed()) return kdskip::cli::run_demo(demo_threads);
        if (r->parsed()) return kdskip::cli::run_render(render);
        if (bn->parsed()) return kdskip::cli::run_bench(bench);
        if (rs->parsed()) return kdskip::cli::run_resample(resample);
        if (ch->parsed()) return kdskip::cli::run_chart(chart);
    } catch (const kdskip::Error& e) {
        std::fprintf(stderr, "kdskip: error: %s\n", e.what());
        return 2;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "kdskip: error: out of memory\n");
        return 2;
    }
    return 0;
}
