// SPDX-License-Identifier: Apache-2.0
// load_channels and check_channels: the channels of a multi-channel volume,
// each plane read through load_volume (LoadOptions::channel), checked
// against one another.
#include <algorithm>
#include <string>

#include "io/detail.hpp"
#include "kdskip/io.hpp"
#include "util/format.hpp"

namespace kdskip {

using namespace io_detail;

namespace {

std::string spacing_text(const std::array<double, 3>& s) {
    return format_number(s[0]) + " " + format_number(s[1]) + " " + format_number(s[2]);
}

std::string count_text(std::size_t n) { return std::to_string(n) + (n == 1 ? " channel" : " channels"); }

}  // namespace

void check_channels(const std::vector<const Volume*>& channels) {
    if (channels.empty()) throw Error("channels: no channels");
    if (channels.size() > std::size_t(kMaxChannels))
        throw Error("channels: " + count_text(channels.size()) + ", more than kdskip's " + std::to_string(kMaxChannels));
    const Volume& first = *channels.front();
    for (std::size_t c = 1; c < channels.size(); ++c) {
        const Volume& v = *channels[c];
        const std::string which = "channels: channel " + std::to_string(c);
        if (v.dims() != first.dims() || v.type() != first.type())
            throw Error(which + " is " + describe(v.dims(), v.type()) + ", channel 0 " +
                        describe(first.dims(), first.type()));
        if (v.spacing() != first.spacing())
            throw Error(which + " has spacing " + spacing_text(v.spacing()) + ", channel 0 " +
                        spacing_text(first.spacing()));
    }
}

void check_channels(const std::vector<Volume>& channels) {
    std::vector<const Volume*> pointers;
    for (const Volume& v : channels) pointers.push_back(&v);
    check_channels(pointers);
}

std::vector<Volume> load_channels(const std::filesystem::path& path, const LoadOptions& options,
                                  const std::vector<int>& channels) {
    const std::string where = path.string();
    const VolumeFileInfo info = inspect_volume(path, options);
    const std::int64_t n = info.size(AxisKind::Channel);
    const bool has_axis = std::any_of(info.axes.begin(), info.axes.end(),
                                      [](const FileAxis& a) { return a.kind == AxisKind::Channel; });
    const std::string axes = " (axes " + info.axes_text() + ", slowest first)";
    std::vector<std::int64_t> picked(channels.begin(), channels.end());
    if (picked.empty())
        for (std::int64_t c = 0; c < n; ++c) picked.push_back(c);
    else if (!has_axis)
        fail(where, info.format + " without a channel axis: no channels to pick" + axes, ErrorCode::Argument);
    for (std::size_t i = 0; i < picked.size(); ++i) {
        if (picked[i] < 0 || picked[i] >= n)
            fail(where, "channel " + std::to_string(picked[i]) + " of " + std::to_string(n) + " (0 to " +
                            std::to_string(n - 1) + ")" + axes, ErrorCode::Argument);
        if (std::find(picked.begin(), picked.begin() + std::ptrdiff_t(i), picked[i]) != picked.begin() + std::ptrdiff_t(i))
            fail(where, "channel " + std::to_string(picked[i]) + " asked for twice", ErrorCode::Argument);
    }
    if (picked.size() > std::size_t(kMaxChannels))
        fail(where, count_text(picked.size()) + ", more than kdskip's " + std::to_string(kMaxChannels) +
                        ": pick at most " + std::to_string(kMaxChannels) + axes, ErrorCode::Argument);
    const std::uint64_t each = voxel_bytes(info.dims(), info.type, where);
    check_memory(each * picked.size(), options.max_memory, where, count_text(picked.size()));
    std::vector<Volume> out;
    out.reserve(picked.size());
    LoadOptions one = options;
    for (const std::int64_t c : picked) {
        one.channel = c;
        out.push_back(load_volume(path, one));
    }
    return out;
}

}  // namespace kdskip
