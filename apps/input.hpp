// SPDX-License-Identifier: Apache-2.0
#pragma once
// The front ends' input, in one place for `kdskip` (every command) and
// `kdskip-mpi`: how the volume argument, the TF (--tf, --tf-name,
// --alpha-range), --tf-range, --threads and --alternate are declared as
// CLI11 options, parsed and checked. Problems are thrown as kdskip::Error
// with the messages the tests pin.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "kdskip/front.hpp"
#include "kdskip/io.hpp"
#include "kdskip/labels.hpp"
#include "kdskip/transfer_function.hpp"

namespace CLI {
class App;
}

namespace kdskip::cli {

// --dims and --type: what a raw file whose name does not say them needs;
// --array for .vti files; --channel, --time, --spacing, --series, --level;
// --max-memory. Every command that reads volumes
// takes them (resample as --in-dims, --in-type and --in-array, its --dims
// being the new dims).
struct VolumeSource {
    // (Every member initialised, so that a partial initialiser warns of nothing.)
    std::string dims = {};  // "X,Y,Z" or "XxYxZ"
    std::string type = {};  // "uint8", ...
    std::string prefix = "--";  // of the option names in messages
    std::optional<std::string> array = {};  // --array NAME: the point-data array of a .vti file
    std::string max_memory = {};  // --max-memory SIZE ("4G"); empty: the memory available
    // --channel C (repeatable): a channel of a file with several; given more
    // than once (or "all", or a file's path), the channels of a
    // multi-channel volume (Scene).
    std::vector<std::string> channel = {};
    // --time T: of a file with several
    std::optional<std::int64_t> time = {};
    std::string spacing = {};  // --spacing X,Y,Z: replaces the file's
    std::optional<std::string> series = {};  // --series UID|N: of a DICOM folder with several
    std::optional<int> level = {};  // --level N: of an OME-Zarr pyramid

    // LoadOptions of the options (LoadOptions::channel: the one --channel
    // C, if that is what was given).
    LoadOptions options() const;
    // One volume; kdskip::Error if --channel asks for several.
    Volume load(const std::string& path) const;
    // Whether --channel names several channels or a file: a multi-channel
    // volume.
    bool multi_channel() const;
};
void add_volume_source_options(CLI::App* cmd, VolumeSource& source);

// The TF of the options, parsed and checked before any voxel is read (its
// errors are cheaper to find than a volume's), not yet placed on values.
struct TfInput {
    TfRange range;            // --tf-range
    TransferFunction preset;  // --tf (--tf-name) or --alpha-range

    // `preset` placed by `range` on the volume's values (for_volume).
    TransferFunction on(const Volume& volume) const;
    // The same on values known without the voxels (for_values).
    TransferFunction on(const std::optional<std::array<double, 2>>& values, bool warnings = true) const;
};

// What render, view and bench draw (issue 28): a volume under a TF, a label
// volume under its label table (nearest sampling), or a multi-channel
// volume with a TF per channel.
struct Scene {
    std::vector<Volume> channels;        // the volume, or 2 to kMaxChannels channels
    std::vector<TransferFunction> tfs;   // per channel, placed on its values (labels: the table's TF)
    std::optional<LabelTable> labels;    // a label volume's table, completed with the ids it holds
    std::vector<LabelCount> label_counts;  // the ids the label volume holds and their voxels, sorted
    std::vector<std::int64_t> label_ids;   // those ids (label_ids(label_counts))

    const Volume& volume() const { return channels.front(); }
    Sampling sampling() const { return labels ? Sampling::Nearest : Sampling::Trilinear; }
    // The label table's TF over the volume's ids (after an edit of labels).
    TransferFunction label_tf() const;
    // make_renderer with `config` (its sampling set from the scene) and every
    // channel's TF.
    std::unique_ptr<VolumeRenderer> make_renderer(RendererConfig config) const;
};

// Options every command that reads a volume and a TF shares.
struct InputOptions {
    std::string volume;
    VolumeSource source;      // --dims X,Y,Z --type T for raw files without a telling name, --array NAME
    std::vector<std::string> tf;           // --tf FILE (ParaView preset JSON); one per channel, or one for all
    std::optional<std::string> tf_name;
    std::string tf_range = TfRange{kDefaultTfRange}.str();  // --tf-range data|preset|auto|LO:HI
    std::vector<std::string> alpha_range;  // --alpha-range LO:HI; likewise
    // --labels [TABLE] (with_labels): a label volume; "" for the default
    // table. --show / --hide IDS: which of its labels are visible.
    std::optional<std::string> labels;
    std::string show, hide;
    // The TF without --tf or --alpha-range (kdskip view: its default ramp),
    // placed by --tf-range; none: such a TF is an error.
    std::optional<TransferFunction> fallback_tf;

    Volume load() const;
    // The volume, or the channels --channel names (numbers of the volume's
    // channel axis, all, or files for further channels), checked alike.
    std::vector<Volume> load_channels() const;
    // The TF as the options give it, before --tf-range places it on a
    // volume's values (for_volume). kdskip::Error when several are given
    // (they are for the channels of a Scene).
    TransferFunction transfer_function() const;
    TfRange range() const;
    // range() and transfer_function(), in that order (the order of their errors).
    TfInput tf_input() const;
    // The scene: options checked first (their errors are cheaper than a
    // volume's), then the volume or channels read and their TFs placed.
    // `threads`: for counting a label volume's ids.
    Scene scene(int threads) const;
};
// Declares the volume argument, --dims and --type, with_tf the TF options
// (--tf, --tf-name, --tf-range, --alpha-range) and with_labels --labels,
// --show and --hide on a subcommand.
void add_input_options(CLI::App* cmd, InputOptions& in, bool with_tf, bool with_labels = false);
// IDS of --show / --hide: "2,5,17" or ranges "1-9,12" (integers); kdskip::Error naming `option`.
std::vector<std::int64_t> parse_label_ids(const std::string& text, const std::string& option);
// kdskip::Error naming `option` unless every id of `ids` is in `present`
// (sorted: Scene::label_ids).
void check_labels_present(const std::vector<std::int64_t>& ids, const std::vector<std::int64_t>& present,
                          const std::string& option);
// --labels [TABLE]: the volume is a label volume, coloured by the label
// table file TABLE (docs/labels.md: kdskip JSON, ITK-SNAP, FreeSurfer) or,
// without one, by kdskip's default table. Sets `labels` when given: the path,
// or "" for the default table.
void add_labels_option(CLI::App* cmd, std::optional<std::string>& labels, const std::string& help);
// The help text of --tf-range (build, render and bench take it).
std::string tf_range_help();

// The TF `range` places on the volume's values (TransferFunction::mapped),
// with a `kdskip: warning:` line on stderr when it makes nothing or every
// voxel visible.
TransferFunction for_volume(const TransferFunction& tf, const TfRange& range, const Volume& volume);
// The same for a volume whose value range (NaN ignored; nullopt: all NaN) is
// known without its voxels (kdskip-mpi); `warnings`: false to stay silent.
TransferFunction for_values(const TransferFunction& tf, const TfRange& range,
                            const std::optional<std::array<double, 2>>& values, bool warnings = true);

// --threads N on `cmd` (unset: the default of resolve_threads).
void add_threads_option(CLI::App* cmd, std::optional<int>& threads, const std::string& help = "threads (default: all cores)");
// The number asked for (which must be 1 to kMaxThreads), or else the cores
// this process may run on (kdskip::default_threads) shared by `sharing`
// processes (kdskip-mpi: the ranks on one node), at least 1.
int resolve_threads(std::optional<int> requested, int sharing = 1);

// --max-memory: LoadOptions::max_memory (unset when `text` is empty).
std::optional<std::uint64_t> resolve_max_memory(const std::string& text);
// The help text of --max-memory, shared by every command that reads volumes.
inline constexpr const char* kMaxMemoryHelp =
    "largest volume to load, e.g. 4G, 512M (default: the memory available now)";

// --alternate LO:HI with --repeat N (kdskip build, kdskip-mpi build and
// render): the rebuilds go other, tf, other, tf, ...: each one under a TF
// that differs from the one before it (a TF being dragged).
void add_alternate_option(CLI::App* cmd, std::string& alternate, const std::string& help);
struct Rebuilds {
    int repeat = 1;
    std::optional<TransferFunction> other;  // --alternate's alpha range; none without it

    // kdskip::Error naming --alternate for a bad range.
    static Rebuilds parse(int repeat, const std::string& alternate);
    // The one rebuild loop: `rebuild(tf, true)` for each of the `repeat`
    // timed rebuilds, and with --alternate and an odd `repeat` once more,
    // untimed, under `tf`, so that the last rebuild is always the TF's.
    void run(const TransferFunction& tf, const std::function<void(const TransferFunction&, bool timed)>& rebuild) const;
};

}  // namespace kdskip::cli
