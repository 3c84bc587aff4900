// SPDX-License-Identifier: Apache-2.0
// `kdskip info`: a volume's dims, type, value range and histogram, or a tree
// file's header and counts; --devices lists EGL's (apps/gl_command.cpp);
// --labels the labels of a label volume (docs/labels.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>

#include "commands.hpp"
#include "kdskip/labels.hpp"
#include "kdskip/threads.hpp"
#include "tools/report.hpp"

namespace kdskip::cli {

namespace {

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

// "#rrggbb"
std::string hex_color(const std::array<double, 3>& c) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "#%02x%02x%02x", int(std::lround(c[0] * 255)), int(std::lround(c[1] * 255)),
                  int(std::lround(c[2] * 255)));
    return buf;
}

// "12.34 %", "<0.01 %" for a share too small to show but not nothing.
std::string percent(std::int64_t part, std::int64_t whole) {
    const double p = 100.0 * double(part) / double(whole);
    char buf[32];
    if (part > 0 && p < 0.005) return "<0.01 %";
    std::snprintf(buf, sizeof buf, "%.2f %%", p);
    return buf;
}

// At most 20 of `ids`, then "and N more".
std::string id_list(const std::vector<std::int64_t>& ids) {
    constexpr std::size_t kShown = 20;
    std::string out;
    for (std::size_t i = 0; i < ids.size() && i < kShown; ++i) out += (i ? " " : "") + std::to_string(ids[i]);
    if (ids.size() > kShown) out += " and " + std::to_string(ids.size() - kShown) + " more";
    return out;
}

// `info VOLUME --labels [TABLE]`: the values present with their voxel
// counts and share, and from a table their names, colours and visibility;
// the ids on one side only are said. `preamble` (the file and dims) comes
// first in the text form, once nothing can fail.
int print_labels(const Volume& v, const std::string& path, const std::string& table_path, bool json,
                 const std::string& preamble) {
    const std::vector<LabelCount> counts = label_counts(v, default_threads());
    const std::vector<std::int64_t> present = label_ids(counts);
    const bool with_table = !table_path.empty();
    const LabelTable table = with_table ? LabelTable::load(table_path) : LabelTable();
    std::vector<std::int64_t> absent;  // in the table, not in the volume
    for (const Label& l : table.labels())
        if (!std::binary_search(present.begin(), present.end(), l.id)) absent.push_back(l.id);
    const std::int64_t total = v.voxel_count();
    if (json) {
        namespace field = report::field;
        nlohmann::json out;
        out[field::file] = path;
        out[field::type] = scalar_name(v.type());
        out[field::volume_dims] = v.dims();
        out["table"] = with_table ? nlohmann::json(table_path) : nlohmann::json(nullptr);
        auto labels = nlohmann::json::array();
        for (const LabelCount& c : counts) {
            nlohmann::json e = {{"id", c.id}, {"voxels", c.voxels}, {"share", double(c.voxels) / double(total)}};
            if (with_table) {
                const Label* l = table.find(c.id);
                e["in_table"] = l != nullptr;
                if (l) {
                    e["name"] = l->name;
                    e["color"] = l->color;
                    e["opacity"] = l->opacity;
                    e["visible"] = l->visible;
                }
            }
            labels.push_back(std::move(e));
        }
        out["labels"] = std::move(labels);
        out["absent_from_volume"] = absent;
        std::cout << report::dump(out) << '\n';
        return 0;
    }
    std::fputs(preamble.c_str(), stdout);
    std::size_t unknown = 0;  // present, not in the table
    for (std::int64_t id : present) unknown += with_table && !table.find(id);
    std::printf("%zu labels present", counts.size());
    if (!counts.empty()) std::printf(" (ids %lld .. %lld)", (long long)present.front(), (long long)present.back());
    if (with_table)
        std::printf("; table %s: %zu entries, %zu of them present, %zu ids present not in it", table_path.c_str(),
                    table.size(), table.size() - absent.size(), unknown);
    std::printf("\n");
    std::printf(with_table ? "%11s %12s %9s  %-4s %-7s  %s\n" : "%11s %12s %9s\n", "id", "voxels", "share", "vis",
                "colour", "name");
    for (const LabelCount& c : counts) {
        std::printf("%11lld %12lld %9s", (long long)c.id, (long long)c.voxels, percent(c.voxels, total).c_str());
        if (with_table) {
            if (const Label* l = table.find(c.id))
                std::printf("  %-4s %-7s  %s", l->visible && l->opacity > 0 ? "yes" : "no", hex_color(l->color).c_str(),
                            one_line(l->name).c_str());
            else
                std::printf("  %-4s %-7s  %s", "-", "-", "(not in the table)");
        }
        std::printf("\n");
    }
    if (!absent.empty()) std::printf("%zu table ids absent from the volume: %s\n", absent.size(), id_list(absent).c_str());
    return 0;
}

// The dims, spacing, value range and histogram of a volume (or channel).
void print_values(const Volume& v) {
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
        return;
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
}

}  // namespace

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
    if (o.json && !o.labels) throw Error("info --json is for tree files and --labels; " + in.volume + " is not a tree file");
    const LoadOptions options = in.source.options();
    const VolumeFileInfo file = inspect_volume(in.volume, options);
    // (Printed once the volume is read: an error leaves stdout empty.)
    std::string header = in.volume + "\n" + file.format;
    if (!file.axes.empty()) header += ", axes " + file.axes_text() + " (slowest first)";
    header += "\n";
    for (const std::string& line : file.details) header += "  " + line + "\n";
    if (file.axes.empty()) {  // several volumes (series, datasets): details lists them
        std::fputs(header.c_str(), stdout);
        return 0;
    }
    std::string pick;  // what must be picked before the values can be shown
    const bool several = in.source.multi_channel();  // --channel all, several, or files
    if (several && o.labels) throw Error("--labels and several --channel: a label volume has one channel");
    if (file.size(AxisKind::Channel) > 1 && !options.channel && !several) pick = "--channel C (or --channel all)";
    if (file.size(AxisKind::Time) > 1 && !options.time) pick += (pick.empty() ? "" : " and ") + std::string("--time T");
    if (!pick.empty()) {
        std::fputs(header.c_str(), stdout);
        const auto& s = file.spacing;
        std::printf("%s, spacing %g %g %g\n", std::string(scalar_name(file.type)).c_str(), s[0], s[1], s[2]);
        std::printf("pick one with %s to see its values\n", pick.c_str());
        return 0;
    }
    const std::vector<Volume> channels = in.load_channels();
    if (o.labels) {
        const Volume& v = channels.front();
        const auto& d = v.dims();  // (the header goes out once nothing can fail)
        char dims[160];
        std::snprintf(dims, sizeof dims, "dims %lld x %lld x %lld, %s, %lld voxels\nspacing %g %g %g\n",
                      (long long)d[0], (long long)d[1], (long long)d[2], std::string(scalar_name(v.type())).c_str(),
                      (long long)v.voxel_count(), v.spacing()[0], v.spacing()[1], v.spacing()[2]);
        return print_labels(v, in.volume, *o.labels, o.json, header + dims);
    }
    std::fputs(header.c_str(), stdout);
    for (std::size_t c = 0; c < channels.size(); ++c) {
        if (channels.size() > 1) std::printf("channel %zu of %zu:\n", c, channels.size());
        print_values(channels[c]);
    }
    return 0;
}

}  // namespace kdskip::cli
