// SPDX-License-Identifier: Apache-2.0
// The front ends' input (input.hpp): the volume, TF, --tf-range, --threads
// and --alternate options of `kdskip` and `kdskip-mpi`, declared, parsed and
// checked here alone.
#include "input.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <charconv>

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
    if (channel.size() == 1 && !multi_channel()) opt.channel = std::stoll(channel.front());
    opt.time = time;
    if (!spacing.empty()) opt.spacing = report::parse_spacing(spacing, prefix + "spacing");
    opt.series = series;
    opt.level = level;
    return opt;
}

namespace {

// A --channel value that is a channel index (a number), not a file.
bool is_channel_index(const std::string& text) {
    return !text.empty() && text.size() <= 9 && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

bool VolumeSource::multi_channel() const {
    return channel.size() > 1 || (channel.size() == 1 && !is_channel_index(channel.front()));
}

Volume VolumeSource::load(const std::string& path) const {
    if (multi_channel())
        throw Error(prefix + "channel " + channel.front() + (channel.size() > 1 ? " ..." : "") +
                    ": this command reads one channel (--channel C); render, view and bench draw several");
    return load_volume(path, options());
}

void add_volume_source_options(CLI::App* cmd, VolumeSource& source) {
    const std::string& p = source.prefix;
    cmd->add_option(p + "dims", source.dims, "dims of a raw file whose name does not give them (with " + p + "type)")
        ->type_name("X,Y,Z|XxYxZ");
    one_of(cmd->add_option(p + "type", source.type, "scalar type of such a raw file (with " + p + "dims)"),
           "scalar type", {"uint8", "int8", "uint16", "int16", "int32", "float32", "float64"});
    cmd->add_option(p + "array", source.array, "the point-data array of a .vti file (default: the first)")
        ->type_name("NAME");
    cmd->add_option(p + "channel", source.channel,
                    "the channel to read of a file with several (kdskip info shows a file's axes); render, view and "
                    "bench take several: --channel 0 --channel 2, --channel all, or --channel FILE for each further "
                    "channel in its own file")
        ->type_name("C|all|FILE")
        ->expected(1)
        ->take_all();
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

namespace {

// One TF of the options: the i-th --tf or --alpha-range.
TransferFunction one_tf(const InputOptions& in, std::size_t i) {
    if (!in.tf.empty()) return TransferFunction::load_paraview(in.tf[i], in.tf_name);
    if (in.tf_name) throw Error("--tf-name needs --tf");
    if (!in.alpha_range.empty()) {
        if (in.range().kind != TfRange::Kind::Auto && in.range().kind != TfRange::Kind::Preset)
            throw Error("--tf-range " + in.tf_range + " needs --tf: an alpha range is in the volume's values already");
        auto r = report::parse_alpha_range(in.alpha_range[i]);
        return TransferFunction::alpha_range(r[0], r[1]);
    }
    if (in.fallback_tf) return *in.fallback_tf;
    throw Error("a transfer function is required: --tf FILE or --alpha-range LO:HI");
}

std::size_t tf_count(const InputOptions& in) { return std::max(in.tf.size(), in.alpha_range.size()); }

}  // namespace

TransferFunction InputOptions::transfer_function() const {
    if (tf_count(*this) > 1)
        throw Error(std::string(tf.size() > 1 ? "--tf" : "--alpha-range") + " given " + std::to_string(tf_count(*this)) +
                    " times: one transfer function here (several are for the channels of render, view and bench)");
    return one_tf(*this, 0);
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

void add_input_options(CLI::App* cmd, InputOptions& in, bool with_tf, bool with_labels) {
    cmd->add_option("volume", in.volume,
                    "volume file (.raw, .raw.gz, .nrrd, .nhdr, .nii, .nii.gz, .vti, .tif: a stack, a folder or glob of slices)")
        ->required();
    add_volume_source_options(cmd, in.source);
    if (!with_tf) return;
    auto* tf = cmd->add_option("--tf", in.tf, "ParaView transfer function preset file (JSON); one per channel, or one for all")
                   ->type_name("FILE")
                   ->expected(1)
                   ->take_all();
    cmd->add_option("--tf-name", in.tf_name, "preset to use from the --tf file, by \"Name\", any case (default: the first)")
        ->type_name("NAME");
    cmd->add_option("--tf-range", in.tf_range, tf_range_help())
        ->type_name("data|preset|auto|LO:HI")
        ->capture_default_str();
    auto* range = cmd->add_option("--alpha-range", in.alpha_range,
                                  "opacity 1 for LO <= value <= HI, else 0; one per channel, or one for all")
                      ->type_name("LO:HI")
                      ->expected(1)
                      ->take_all();
    tf->excludes(range);
    range->excludes(tf);
    if (!with_labels) return;
    add_labels_option(cmd, in.labels,
                      "a label volume (an integer id per voxel): nearest-voxel sampling, coloured by the label table "
                      "TABLE (kdskip JSON, ITK-SNAP, FreeSurfer; docs/labels.md) or by default colours");
    cmd->add_option("--show", in.show, "with --labels: only these labels visible, e.g. 2,5,17 or 1-9,12")->type_name("IDS");
    cmd->add_option("--hide", in.hide, "with --labels: these labels hidden (after --show)")->type_name("IDS");
}

std::vector<std::int64_t> parse_label_ids(const std::string& text, const std::string& option) {
    std::vector<std::int64_t> ids;
    auto number = [&](std::string_view part) {
        std::int64_t v = 0;
        const bool minus = !part.empty() && part.front() == '-';
        if (minus) part.remove_prefix(1);
        const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
        if (part.empty() || ec != std::errc() || end != part.data() + part.size() || v > kMaxLabelId)
            throw Error(option + ": expected label ids such as 2,5,17 or 1-9, got \"" + text + "\"");
        return minus ? -v : v;
    };
    std::string_view rest(text);
    while (!rest.empty()) {
        const auto comma = rest.find(',');
        const std::string_view part = rest.substr(0, comma);
        // A range "A-B" (a dash after the first character: "-3" is a number).
        const auto dash = part.find('-', 1);
        if (dash == std::string_view::npos) {
            ids.push_back(number(part));
        } else {
            const std::int64_t a = number(part.substr(0, dash)), b = number(part.substr(dash + 1));
            if (a > b || b - a > (std::int64_t{1} << 24))
                throw Error(option + ": the range " + std::string(part) + " is empty or too long");
            for (std::int64_t id = a; id <= b; ++id) ids.push_back(id);
        }
        if (comma == std::string_view::npos) break;
        rest.remove_prefix(comma + 1);
        if (rest.empty()) throw Error(option + ": a trailing comma in \"" + text + "\"");
    }
    if (ids.empty()) throw Error(option + ": no label ids given");
    return ids;
}

TransferFunction Scene::label_tf() const { return labels->transfer_function(&label_ids); }

std::unique_ptr<VolumeRenderer> Scene::make_renderer(RendererConfig config) const {
    config.sampling = sampling();
    std::unique_ptr<VolumeRenderer> r =
        channels.size() == 1 ? kdskip::make_renderer(channels.front(), config) : kdskip::make_renderer(channels, config);
    if (channels.size() == 1) {
        r->set_transfer_function(tfs.front());
    } else {
        for (std::size_t c = 0; c < channels.size(); ++c) r->set_transfer_function(int(c), tfs[c]);
    }
    return r;
}

void check_labels_present(const std::vector<std::int64_t>& ids, const std::vector<std::int64_t>& present,
                          const std::string& option) {
    for (const std::int64_t id : ids)
        if (!std::binary_search(present.begin(), present.end(), id))
            throw Error(option + ": the volume holds no label " + std::to_string(id) + " (" +
                        std::to_string(present.size()) + " labels from " + std::to_string(present.front()) + " to " +
                        std::to_string(present.back()) + "; kdskip info VOLUME --labels lists them)");
}

std::vector<Volume> InputOptions::load_channels() const {
    if (!source.multi_channel()) return {load()};
    if (std::all_of(source.channel.begin(), source.channel.end(), is_channel_index) ||
        (source.channel.size() == 1 && source.channel.front() == "all")) {
        // Channels of the volume's channel axis.
        std::vector<int> picked;
        if (source.channel.front() != "all")
            for (const std::string& c : source.channel) picked.push_back(std::stoi(c));
        return kdskip::load_channels(volume, source.options(), picked);
    }
    // The volume, then a file for each further channel.
    if (std::any_of(source.channel.begin(), source.channel.end(), is_channel_index))
        throw Error("--channel: give channel numbers of one file, or files for the further channels, not both");
    const LoadOptions options = source.options();
    std::vector<Volume> channels{load_volume(volume, options)};
    for (const std::string& file : source.channel) channels.push_back(load_volume(file, options));
    check_channels(channels);
    return channels;
}

Scene InputOptions::scene(int threads) const {
    Scene scene;
    const bool multi = source.multi_channel();
    if (labels) {
        if (tf_count(*this) > 0)
            throw Error(std::string(tf.empty() ? "--alpha-range" : "--tf") +
                        " and --labels: a label volume's colours and opacities come from its label table");
        if (multi) throw Error("--labels and several --channel: a label volume has one channel");
        const Volume volume = load();
        scene.label_counts = label_counts(volume, threads);
        scene.label_ids = label_ids(scene.label_counts);
        LabelTable table = labels->empty() ? LabelTable::for_ids(scene.label_ids)
                                           : LabelTable::load(*labels).completed(scene.label_ids);
        if (!show.empty()) {
            const auto ids = parse_label_ids(show, "--show");
            check_labels_present(ids, scene.label_ids, "--show");
            table.show_only(ids);
        }
        if (!hide.empty()) {
            const auto ids = parse_label_ids(hide, "--hide");
            check_labels_present(ids, scene.label_ids, "--hide");
            for (const std::int64_t id : ids) table.set_visible(id, false);
        }
        scene.labels = std::move(table);
        scene.channels.push_back(volume);
        scene.tfs.push_back(scene.label_tf());
        return scene;
    }
    if (!show.empty() || !hide.empty()) throw Error(std::string(show.empty() ? "--hide" : "--show") + " needs --labels");
    // The TFs first: their errors are cheaper than a volume's.
    const TfRange placement = range();
    std::vector<TransferFunction> presets;
    for (std::size_t i = 0, n = std::max<std::size_t>(1, tf_count(*this)); i < n; ++i) presets.push_back(one_tf(*this, i));
    scene.channels = load_channels();
    const std::size_t n = scene.channels.size();
    if (presets.size() != 1 && presets.size() != n)
        throw Error(std::to_string(n) + " channels need 1 or " + std::to_string(n) + " " +
                    (tf.empty() ? "--alpha-range" : "--tf") + ", got " + std::to_string(presets.size()));
    for (std::size_t c = 0; c < n; ++c) {
        TransferFunction placed = for_volume(presets[presets.size() == 1 ? 0 : c], placement, scene.channels[c]);
        // A channel's TF without colours of its own: the channel's colour.
        if (n > 1 && placed.color_points().empty()) placed = placed.tinted(channel_color(int(c)));
        scene.tfs.push_back(std::move(placed));
    }
    return scene;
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
