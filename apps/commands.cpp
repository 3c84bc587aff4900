// SPDX-License-Identifier: Apache-2.0
#include "commands.hpp"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>

#include "kdskip/procedural.hpp"
#include "tools/read_pass.hpp"
#include "tools/report.hpp"
#include "util/atomic_file.hpp"
#include "util/interrupt.hpp"
#include "util/simd.hpp"
#include "util/text.hpp"

namespace kdskip::cli {

LoadOptions VolumeSource::options() const {
    LoadOptions opt;
    opt.max_memory = resolve_max_memory(max_memory);
    if (dims.empty() != type.empty())
        throw Error(prefix + "dims and " + prefix + "type go together: give both (" + prefix + "dims X,Y,Z " + prefix +
                    "type T) or neither");
    if (!dims.empty()) {
        opt.dims = report::parse_dims(dims, prefix + "dims");
        opt.type = parse_scalar_type(type);
        if (!opt.type)
            throw Error(prefix + "type: unknown scalar type \"" + type +
                        "\" (uint8, int8, uint16, int16, int32, float32 or float64)");
    }
    opt.array = array;
    return opt;
}

Volume VolumeSource::load(const std::string& path) const { return load_volume(path, options()); }

void add_volume_source_options(CLI::App* cmd, VolumeSource& source) {
    const std::string& p = source.prefix;
    cmd->add_option(p + "dims", source.dims, "dims of a raw file whose name does not give them (with " + p + "type)")
        ->type_name("X,Y,Z|XxYxZ");
    one_of(cmd->add_option(p + "type", source.type, "scalar type of such a raw file (with " + p + "dims)"),
           "scalar type", {"uint8", "int8", "uint16", "int16", "int32", "float32", "float64"});
    cmd->add_option(p + "array", source.array, "the point-data array of a .vti file (default: the first)")
        ->type_name("NAME");
    cmd->add_option("--max-memory", source.max_memory, kMaxMemoryHelp)->type_name("SIZE");
}

Volume InputOptions::load() const { return source.load(volume); }

TransferFunction InputOptions::transfer_function() const {
    if (!tf.empty()) return TransferFunction::load_paraview(tf, tf_name);
    if (tf_name) throw Error("--tf-name needs --tf");
    if (!alpha_range.empty()) {
        if (range().kind != TfRange::Kind::Auto && range().kind != TfRange::Kind::Preset)
            throw Error("--tf-range " + tf_range + " needs --tf: an alpha range is in the volume's values already");
        auto r = report::parse_alpha_range(alpha_range);
        return TransferFunction::alpha_range(r[0], r[1]);
    }
    throw Error("a transfer function is required: --tf FILE or --alpha-range LO:HI");
}

TfRange InputOptions::range() const { return TfRange::parse(tf_range, "--tf-range"); }

std::string tf_range_help() {
    return "where the --tf preset's points lie: data (spread from their own first..last over the volume's min..max, "
           "as ParaView applies a preset), preset (the file's values as they are), LO:HI (spread over LO..HI), or "
           "auto: data for presets whose points all lie in [0, 1] (ParaView's colour maps), preset otherwise";
}

void add_input_options(CLI::App* cmd, InputOptions& in, bool with_tf) {
    cmd->add_option("volume", in.volume,
                    "volume file (.raw, .raw.gz, .nrrd, .nhdr, .nii, .nii.gz, .vti, .tif: a stack, a folder or glob of slices)")
        ->required();
    add_volume_source_options(cmd, in.source);
    if (!with_tf) return;
    auto* tf = cmd->add_option("--tf", in.tf, "ParaView transfer function preset file (JSON)")->type_name("FILE");
    cmd->add_option("--tf-name", in.tf_name, "preset to use from the --tf file, by \"Name\", any case (default: the first)")
        ->type_name("NAME");
    cmd->add_option("--tf-range", in.tf_range, tf_range_help())
        ->type_name("data|preset|auto|LO:HI")
        ->capture_default_str();
    auto* range = cmd->add_option("--alpha-range", in.alpha_range, "opacity 1 for LO <= value <= HI, else 0")
                      ->type_name("LO:HI");
    tf->excludes(range);
    range->excludes(tf);
}

std::string one_line(std::string_view message) {
    std::string line;
    for (const char c : message) {
        const auto byte = static_cast<unsigned char>(c);
        if (byte >= 0x20 && byte != 0x7f) {
            line += c;
            continue;
        }
        char escaped[8];
        if (c == '\n')
            std::snprintf(escaped, sizeof escaped, "\\n");
        else if (c == '\r')
            std::snprintf(escaped, sizeof escaped, "\\r");
        else if (c == '\t')
            std::snprintf(escaped, sizeof escaped, "\\t");
        else
            std::snprintf(escaped, sizeof escaped, "\\x%02x", unsigned(byte));
        line += escaped;
    }
    return line;
}

void refuse_empty_values(CLI::App& app) {
    const CLI::Validator non_empty(
        [](std::string& value) { return value.empty() ? std::string("an empty value (give one, or leave the option out)") : std::string(); },
        "", "non-empty");
    for (CLI::Option* option : app.get_options())
        if (option->get_type_size() != 0) option->check(non_empty);
    for (CLI::App* sub : app.get_subcommands({})) refuse_empty_values(*sub);
}

void warn(const std::string& message) { std::fprintf(stderr, "kdskip: warning: %s\n", one_line(message).c_str()); }

TransferFunction for_volume(const TransferFunction& tf, const TfRange& range, const Volume& volume) {
    return for_values(tf, range, value_range(volume));
}

TransferFunction for_values(const TransferFunction& tf, const TfRange& range,
                            const std::optional<std::array<double, 2>>& values, bool warnings) {
    TransferFunction placed = tf.mapped(range, values);
    if (!warnings) return placed;
    if (!values)
        warn("every voxel is NaN: nothing is visible");
    else if (const std::string w = placed.visibility_warning(*values); !w.empty())
        warn(w + (placed.opacity_points().empty() ? "" : "; --tf-range says where a preset's points lie"));
    return placed;
}

void check_png_out(const std::string& path, bool force, const std::string& option) {
    namespace fs = std::filesystem;
    const fs::path p(path);
    if (ascii_lower(p.extension().string()) != ".png")
        throw Error(option + ": " + path + ": kdskip writes PNG images only; give a name ending in .png");
    std::error_code ec;
    const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    if (!fs::is_directory(dir, ec)) throw Error(option + ": " + path + ": no such folder " + dir.string());
    if (::access(dir.c_str(), W_OK) != 0) throw Error(option + ": " + path + ": folder " + dir.string() + " is not writable");
    check_output(path, force, option + ": ");  // never a device, directory or link; a file only with --force
}

std::optional<std::uint64_t> resolve_max_memory(const std::string& text) {
    if (text.empty()) return std::nullopt;
    const auto bytes = parse_memory_size(text);
    if (!bytes || *bytes == 0)
        throw Error("--max-memory: \"" + text + "\" is not a size such as 4G, 512M or 100000 (bytes)");
    return bytes;
}

int resolve_threads(std::optional<int> requested) {
    if (!requested) return default_threads();
    check_threads(*requested, "--threads");
    return *requested;
}

std::string builder_list() {
    std::string all;
    for (const auto& n : builder_names()) all += (all.empty() ? "" : ", ") + n;
    return all;
}

std::vector<std::string> mode_names() {
    std::vector<std::string> out;
    for (Mode m : {Mode::Voxel, Mode::Cell}) out.emplace_back(mode_name(m));
    return out;
}

std::vector<std::string> skip_names() {
    std::vector<std::string> out;
    for (Skip s : {Skip::None, Skip::KdTree, Skip::Grid, Skip::Hybrid}) out.emplace_back(skip_name(s));
    return out;
}

CLI::Option* one_of(CLI::Option* option, const std::string& what, const std::vector<std::string>& names) {
    std::string braces, words;
    for (std::size_t i = 0; i < names.size(); ++i) {
        braces += (i ? "," : "") + names[i];
        words += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
    }
    return option->check(CLI::Validator(
        [=](std::string& value) -> std::string {
            if (std::find(names.begin(), names.end(), value) != names.end()) return {};
            return "unknown " + what + " \"" + value + "\" (" + words + ")";
        },
        "{" + braces + "}"));
}

Mode resolve_mode(const std::string& name) {
    auto m = parse_mode(name);
    if (!m) throw Error("--mode: unknown mode \"" + name + "\" (voxel or cell)");
    return *m;
}

void check_output(const std::string& path, bool force, const std::string& option) {
    check_output_file(path, true);  // what is never replaced, --force or not: a device, directory, link
    std::error_code ec;
    if (!force && std::filesystem::exists(std::filesystem::symlink_status(path, ec)))
        throw Error(option + path + " already exists; pass --force to overwrite it");
}

namespace {

void check_positive(int v, const char* option) {
    if (v < 1) throw Error(std::string(option) + " must be at least 1, got " + std::to_string(v));
}

void print_summary(const Tree& tree, const PhaseTimes& t, const Builder& b, int repeat) {
    std::printf("grid %lld x %lld x %lld (%s mode), %lld occupied cells\n", (long long)tree.grid_dims[0],
                (long long)tree.grid_dims[1], (long long)tree.grid_dims[2], std::string(mode_name(b.mode())).c_str(),
                (long long)tree.occupied);
    std::printf("%zu nodes, %zu leaves, %.2f %% of the grid removed as empty space\n", tree.nodes.size(),
                tree.leaves.size(), 100.0 * report::empty_space_removed(tree));
    std::printf("builder %s, %d threads, %s%d rebuild%s: classify %.3f ms, index %.3f ms, split %.3f ms, total %.3f ms"
                " (prepare %.3f ms)\n",
                std::string(b.name()).c_str(), b.threads(), repeat > 1 ? "median of " : "", repeat,
                repeat > 1 ? "s" : "", t.classify, t.index, t.split, t.total, t.prepare);
    std::printf("auxiliary memory %.2f MiB\n", double(b.aux_bytes()) / (1024.0 * 1024.0));
}

std::string hex64(std::uint64_t v) {
    char buf[19];
    std::snprintf(buf, sizeof buf, "0x%016llx", (unsigned long long)v);
    return buf;
}

int print_tree_info(const std::string& path, bool json) {
    const Tree tree = Tree::load(path);
    const BuiltWith& w = tree.built_with;
    const bool volume_known = w.volume_dims != Dims{0, 0, 0};
    const std::size_t bytes = sizeof(TreeFileHeader) + tree.nodes.size() * sizeof(Node);
    if (json) {
        namespace field = report::field;
        nlohmann::json out;
        out[field::file] = path;
        out[field::format_version] = kTreeFormatVersion;
        out[field::bytes] = bytes;
        out[field::mode] = mode_name(w.mode);
        out[field::grid_dims] = tree.grid_dims;
        out[field::params] = {{field::dl, w.params.dl}, {field::leaf_div, w.params.leaf_div}, {field::gain_div, w.params.gain_div}};
        out[field::volume_dims] = volume_known ? nlohmann::json(w.volume_dims) : nlohmann::json(nullptr);
        out[field::type] = w.volume_type ? nlohmann::json(scalar_name(*w.volume_type)) : nlohmann::json(nullptr);
        out[field::tf_hash] = w.tf_hash ? nlohmann::json(hex64(w.tf_hash)) : nlohmann::json(nullptr);
        out[field::depth] = tree.depth();
        out[field::leaf_volume] = tree.leaf_volume();
        report::add_tree_summary(out, report::TreeSummary::of(tree));  // node_count, leaf_count, occupied, empty_removed
        std::cout << report::dump(out) << '\n';
        return 0;
    }
    const auto& g = tree.grid_dims;
    std::printf("%s: kdskip tree file, format version %u, %zu bytes\n", path.c_str(), kTreeFormatVersion, bytes);
    std::printf("%s mode, grid %lld x %lld x %lld, built with dl %d, leaf-div %d, gain-div %d\n",
                std::string(mode_name(w.mode)).c_str(), (long long)g[0], (long long)g[1], (long long)g[2],
                w.params.dl, w.params.leaf_div, w.params.gain_div);
    std::string type;
    if (w.volume_type) type.append(" ").append(scalar_name(*w.volume_type));
    if (volume_known)
        std::printf("volume %lld x %lld x %lld%s\n", (long long)w.volume_dims[0], (long long)w.volume_dims[1],
                    (long long)w.volume_dims[2], type.c_str());
    else
        std::printf("volume unknown%s\n", type.c_str());
    std::printf("transfer function: %s%s\n", w.tf_hash ? "visible-set hash " : "unknown",
                w.tf_hash ? hex64(w.tf_hash).c_str() : "");
    std::printf("%zu nodes, %zu leaves, depth %d\n", tree.nodes.size(), tree.leaves.size(), tree.depth());
    std::printf("%lld occupied cells, %lld cells in the leaves, %.2f %% of the grid removed as empty space\n",
                (long long)tree.occupied, (long long)tree.leaf_volume(), 100.0 * report::empty_space_removed(tree));
    return 0;
}

}  // namespace

void add_build_options(CLI::App* b, BuildOptions& build) {
    // [defaults] in --help are the options' initial values (commands.hpp).
    one_of(b->add_option("--mode", build.mode, "occupancy: voxel (the paper's) or cell (conservative for trilinear)"),
           "mode", mode_names())
        ->capture_default_str();
    one_of(b->add_option("--builder", build.builder, "k-d tree builder (all give the same tree)"), "builder",
           builder_names())
        ->capture_default_str();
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
}

int run_build(const BuildOptions& o) {
    const Mode mode = resolve_mode(o.mode);
    const int threads = resolve_threads(o.threads);
    check_positive(o.tree.dl, "--dl");
    check_positive(o.tree.leaf_div, "--leaf-div");
    check_positive(o.tree.gain_div, "--gain-div");
    check_positive(o.repeat, "--repeat");
    auto builder = make_builder(o.builder, threads);
    const TreeParams params = o.tree;
    // The TF first: its errors are cheaper to find than a volume's.
    const TfRange tf_range = o.input.range();
    const TransferFunction preset = o.input.transfer_function();
    const Volume volume = o.input.load();
    const TransferFunction tf = for_volume(preset, tf_range, volume);

    std::optional<TransferFunction> other;
    if (!o.alternate.empty()) {
        const auto r = report::parse_alpha_range(o.alternate, "--alternate");
        other = TransferFunction::alpha_range(r[0], r[1]);
    }

    if (!o.save.empty()) check_output(o.save, o.force, "--save: ");

    builder->prepare(volume, mode);
    Tree tree;
    std::vector<PhaseTimes> runs;
    // With --alternate the rebuilds go other, tf, other, tf, ...: each one
    // under a TF that differs from the one before it.
    for (int r = 0; r < o.repeat; ++r) {
        const bool use_other = other && r % 2 == 0;
        tree = builder->build(use_other ? *other : tf, params);
        runs.push_back(builder->last_times());
    }
    if (other && o.repeat % 2 == 1) tree = builder->build(tf, params);  // the TF's tree, untimed
    const PhaseTimes t = report::median_times(runs);
    // The memory floor of the fast builder's classification, measured the
    // same way (median over --repeat).
    std::optional<double> read_pass;
    std::int64_t classified = 0;
    if (o.read_pass) {
        const std::optional<ClassifiedBlocks> blocks = builder->classified_blocks();
        if (!blocks) throw Error("--read-pass is only for the fast builder");
        std::vector<double> passes;
        for (int r = 0; r < o.repeat; ++r) passes.push_back(tools::read_pass_ms(volume, mode, *blocks));
        read_pass = report::median(passes);
        classified = blocks->cells();
    }

    if (!o.save.empty()) {
        const interrupt::Scope deferred;  // a signal waits until the file is whole (or its temporary file gone)
        tree.save(o.save, o.force);
    }
    if (!o.json) {
        print_summary(tree, t, *builder, o.repeat);
        if (!o.save.empty())
            std::printf("tree saved to %s (%zu bytes)\n", o.save.c_str(),
                        sizeof(TreeFileHeader) + tree.nodes.size() * sizeof(Node));
        if (read_pass)
            std::printf("classified %lld cells voxel by voxel (%.1f %% of the grid); one plain read of their voxels: %.3f ms"
                        " (classify / read = %.2f)\n",
                        (long long)classified, 100.0 * double(classified) / double(std::max<std::int64_t>(1, tree.grid_dims[0] * tree.grid_dims[1] * tree.grid_dims[2])),
                        *read_pass, t.classify / std::max(1e-9, *read_pass));
        return 0;
    }
    namespace field = report::field;
    nlohmann::json out;
    out[field::volume_dims] = volume.dims();
    out[field::type] = scalar_name(volume.type());
    out[field::mode] = mode_name(mode);
    out[field::builder] = builder->name();
    out[field::threads] = threads;
    out[field::repeat] = o.repeat;
    out[field::simd_target] = simd::target_name();  // the SIMD target dispatch chose ("AVX2", "SCALAR", ...)
    report::add_tree(out, tree);
    out[field::timings_ms] = report::timings_json(t);
    report::add_memory(out, builder->aux_bytes());
    if (other) out[field::alternate] = o.alternate;
    if (read_pass) {
        out[field::read_pass_ms] = *read_pass;
        out[field::cells_classified] = classified;
    }
    std::cout << report::dump(out) << '\n';
    return 0;
}

int run_info(const InfoOptions& o) {
    const InputOptions& in = o.input;
    if (o.devices) {
        if (!in.volume.empty()) throw Error("info --devices takes no volume");
        return run_devices(o.json);
    }
    if (in.volume.empty()) throw Error("info needs a volume or tree file (or --devices)");
    if (is_tree_file(in.volume)) {
        if (!in.source.dims.empty() || !in.source.type.empty())
            throw Error("--dims and --type are for raw volumes, not tree files");
        return print_tree_info(in.volume, o.json);
    }
    if (o.json) throw Error("info --json is for tree files; " + in.volume + " is not one");
    const Volume v = in.load();
    const auto& d = v.dims();
    // The range and histogram are of the finite values; NaN and +-inf
    // voxels are counted apart (an infinite end would make every bin edge
    // NaN and put every count in one bin).
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    std::int64_t nans = 0, pos_inf = 0, neg_inf = 0;
    dispatch_scalar(v.type(), [&](auto t) {
        using T = decltype(t);
        const T* p = v.as<T>();
        for (std::int64_t i = 0; i < v.voxel_count(); ++i) {
            double x = double(p[i]);
            if (!std::isfinite(x)) {
                ++(std::isnan(x) ? nans : x > 0 ? pos_inf : neg_inf);
                continue;
            }
            lo = std::min(lo, x);
            hi = std::max(hi, x);
        }
    });
    std::printf("%s\n", in.volume.c_str());
    std::printf("dims %lld x %lld x %lld, %s, %lld voxels, %.2f MiB\n", (long long)d[0], (long long)d[1],
                (long long)d[2], std::string(scalar_name(v.type())).c_str(), (long long)v.voxel_count(),
                double(v.byte_size()) / (1024.0 * 1024.0));
    std::printf("spacing %g %g %g\n", v.spacing()[0], v.spacing()[1], v.spacing()[2]);
    std::string others;  // ", 3 NaN, 2 +inf voxels"
    for (const auto& [count, name] : {std::pair{nans, "NaN"}, std::pair{pos_inf, "+inf"}, std::pair{neg_inf, "-inf"}})
        if (count) others += ", " + std::to_string(count) + " " + name;
    if (!others.empty()) others += " voxels";
    if (lo > hi) {
        std::printf("value range: none (no finite values: %s)\n", others.substr(2).c_str());
        return 0;
    }
    std::printf("value range %g .. %g%s\n", lo, hi, others.empty() ? "" : (" (finite values)" + others).c_str());
    constexpr int kBins = 16;
    std::vector<std::int64_t> bins(kBins, 0);
    // A float64 range wider than the largest double (hi - lo = inf) is
    // binned in sixteenths, which cannot overflow.
    const double width = (hi - lo) / kBins;
    const bool wide = !std::isfinite(width);
    const double scaled_width = hi / kBins - lo / kBins;
    const auto edge = [&](int b) {
        return wide ? lo * (1 - double(b) / kBins) + hi * (double(b) / kBins) : lo + b * width;
    };
    dispatch_scalar(v.type(), [&](auto t) {
        using T = decltype(t);
        const T* p = v.as<T>();
        for (std::int64_t i = 0; i < v.voxel_count(); ++i) {
            double x = double(p[i]);
            if (!std::isfinite(x)) continue;
            int b = wide ? int((x / kBins - lo / kBins) / (scaled_width / kBins)) : width > 0 ? int((x - lo) / width) : 0;
            bins[std::size_t(std::clamp(b, 0, kBins - 1))]++;
        }
    });
    const std::int64_t peak = *std::max_element(bins.begin(), bins.end());
    std::printf("histogram (%d bins, bar length ~ log of count):\n", kBins);
    for (int b = 0; b < kBins; ++b) {
        int bar = bins[b] ? int(std::lround(40.0 * std::log1p(double(bins[b])) / std::log1p(double(peak)))) : 0;
        std::printf("  [%12.6g, %12.6g%c %12lld %s\n", edge(b), edge(b + 1), b + 1 == kBins ? ']' : ')',
                    (long long)bins[b], std::string(std::size_t(bar), '#').c_str());
    }
    return 0;
}

int run_demo(std::optional<int> requested_threads) {
    const int threads = resolve_threads(requested_threads);
    const Dims dims{192, 192, 192};
    std::printf("kdskip demo: procedural sparse volume %lldx%lldx%lld uint8 (24 blobs), TF alpha-range 40:255,"
                " %d threads, median of 5 rebuilds\n\n",
                (long long)dims[0], (long long)dims[1], (long long)dims[2], threads);
    const Volume volume = procedural::sparse_blobs(dims);
    const TransferFunction tf = TransferFunction::alpha_range(40, 255);
    bool agree = true;
    for (Mode mode : {Mode::Voxel, Mode::Cell}) {
        std::printf("%s mode\n", std::string(mode_name(mode)).c_str());
        std::printf("  %-10s %10s %10s %10s %10s %10s %8s %9s %10s\n", "builder", "prepare", "classify", "index",
                    "split", "total", "leaves", "removed", "aux MiB");
        std::optional<Tree> first;
        for (const auto& name : builder_names()) {
            auto b = make_builder(name, threads);
            b->prepare(volume, mode);
            std::vector<PhaseTimes> runs;
            Tree tree;
            for (int r = 0; r < 5; ++r) {
                tree = b->build(tf);
                runs.push_back(b->last_times());
            }
            const PhaseTimes t = report::median_times(runs);
            std::printf("  %-10s %8.2fms %8.2fms %8.2fms %8.2fms %8.2fms %8zu %8.2f%% %10.2f\n", name.c_str(),
                        t.prepare, t.classify, t.index, t.split, t.total, tree.leaves.size(),
                        100.0 * report::empty_space_removed(tree), double(b->aux_bytes()) / (1024.0 * 1024.0));
            if (!first)
                first = tree;
            else if (!(*first == tree))
                agree = false;
        }
        std::printf("\n");
    }
    std::printf(agree ? "all builders returned the same tree, node for node\n"
                      : "ERROR: the builders disagree\n");
    return agree ? 0 : 1;
}

}  // namespace kdskip::cli
