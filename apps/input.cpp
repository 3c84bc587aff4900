// SPDX-License-Identifier: Apache-2.0
// The front ends' input (input.hpp): the volume, TF, --tf-range, --threads
// and --alternate options of `kdskip` and `kdskip-mpi`, declared, parsed and
// checked here alone.
#include "input.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>

#include "commands.hpp"
#include "kdskip/threads.hpp"
#include "tools/report.hpp"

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
    opt.channel = channel;
    opt.time = time;
    if (!spacing.empty()) opt.spacing = report::parse_spacing(spacing, prefix + "spacing");
    opt.series = series;
    opt.level = level;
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
    cmd->add_option(p + "channel", source.channel, "the channel to read of a file with several (kdskip info shows a file's axes)")
        ->type_name("C")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option(p + "time", source.time, "the time step to read of a file with several")
        ->type_name("T")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option(p + "spacing", source.spacing, "voxel spacing, replacing the file's (raw files: 1,1,1)")
        ->type_name("X,Y,Z");
    cmd->add_option(p + "series", source.series, "the series of a DICOM folder with several: its UID or its number in kdskip info's list")
        ->type_name("UID|N");
    cmd->add_option(p + "level", source.level, "the level of an OME-Zarr pyramid, 0 the finest (default: the finest that fits --max-memory)")
        ->type_name("N")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--max-memory", source.max_memory, kMaxMemoryHelp)->type_name("SIZE");
}

TransferFunction TfInput::on(const Volume& volume) const { return for_volume(preset, range, volume); }

TransferFunction TfInput::on(const std::optional<std::array<double, 2>>& values, bool warnings) const {
    return for_values(preset, range, values, warnings);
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

TfInput InputOptions::tf_input() const {
    TfInput in;
    in.range = range();
    in.preset = transfer_function();
    return in;
}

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

void add_labels_option(CLI::App* cmd, std::optional<std::string>& labels, const std::string& help) {
    // CLI11 hands a bare --labels and --labels '' alike as "" unless a
    // default stands for the bare one (help shows it); "" is then refused,
    // as every empty value is.
    static const std::string bare = "(default)";
    cmd->add_option_function<std::vector<std::string>>(
           "--labels",
           [&labels](const std::vector<std::string>& table) {
               const std::string value = table.empty() ? bare : table.front();
               if (value.empty()) throw CLI::ValidationError("--labels", "an empty value (give a table, or none)");
               labels = value == bare ? "" : value;
           },
           help)
        ->expected(0, 1)
        ->default_str(bare)
        ->type_name("[TABLE]");
}

void add_threads_option(CLI::App* cmd, std::optional<int>& threads, const std::string& help) {
    cmd->add_option("--threads", threads, help);
}

int resolve_threads(std::optional<int> requested, int sharing) {
    if (!requested) return std::max(1, default_threads() / std::max(1, sharing));
    check_threads(*requested, "--threads");
    return *requested;
}

std::optional<std::uint64_t> resolve_max_memory(const std::string& text) {
    if (text.empty()) return std::nullopt;
    const auto bytes = parse_memory_size(text);
    if (!bytes || *bytes == 0)
        throw Error("--max-memory: \"" + text + "\" is not a size such as 4G, 512M or 100000 (bytes)");
    return bytes;
}

void add_alternate_option(CLI::App* cmd, std::string& alternate, const std::string& help) {
    cmd->add_option("--alternate", alternate, help)->type_name("LO:HI");
}

Rebuilds Rebuilds::parse(int repeat, const std::string& alternate) {
    Rebuilds r;
    r.repeat = repeat;
    if (!alternate.empty()) {
        const auto range = report::parse_alpha_range(alternate, "--alternate");
        r.other = TransferFunction::alpha_range(range[0], range[1]);
    }
    return r;
}

void Rebuilds::run(const TransferFunction& tf,
                   const std::function<void(const TransferFunction&, bool timed)>& rebuild) const {
    for (int i = 0; i < repeat; ++i) rebuild(other && i % 2 == 0 ? *other : tf, true);
    if (other && repeat % 2 == 1) rebuild(tf, false);  // the TF's, untimed
}

}  // namespace kdskip::cli
