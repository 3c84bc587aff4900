// SPDX-License-Identifier: Apache-2.0
// The axes of volume files (io.hpp's FileAxis, VolumeFileInfo), the one
// check every reader makes of --channel and --time (pick_plane), and
// inspect_volume, which stops a reader right at that check.
#include <cstring>
#include <string>

#include "io/detail.hpp"
#include "kdskip/io.hpp"

namespace kdskip {

std::string_view axis_name(AxisKind kind) {
    switch (kind) {
        case AxisKind::X: return "x";
        case AxisKind::Y: return "y";
        case AxisKind::Z: return "z";
        case AxisKind::Channel: return "c";
        case AxisKind::Time: break;
    }
    return "t";
}

std::int64_t VolumeFileInfo::size(AxisKind kind) const {
    std::int64_t n = 1;
    for (const FileAxis& a : axes)
        if (a.kind == kind) n *= a.size;
    return n;
}

std::string VolumeFileInfo::axes_text() const {
    std::string out;
    for (const FileAxis& a : axes) {
        if (!out.empty()) out += ", ";
        out.append(axis_name(a.kind)).append(" ").append(std::to_string(a.size));
    }
    return out;
}

namespace io_detail {

namespace {

// What inspect_volume throws through a reader once pick_plane has the
// file's layout: not an std::exception, so that nothing on the way takes it
// for an error.
struct Inspected {};

VolumeFileInfo*& inspection() {
    thread_local VolumeFileInfo* info = nullptr;
    return info;
}

// The index picked along one kind of axis ("channel", --channel).
std::int64_t pick(const std::string& where, const VolumeFileInfo& info, AxisKind kind, const char* noun,
                  const char* option, const std::optional<std::int64_t>& picked) {
    const std::int64_t n = info.size(kind);
    if (!picked) return 0;
    if (*picked >= 0 && *picked < n) return *picked;
    const std::string axes = " (axes " + info.axes_text() + ", slowest first)";
    if (n == 1 && *picked != 0)
        fail(where, std::string(option) + " " + std::to_string(*picked) + ": the file has one " + noun + " only" + axes,
             ErrorCode::Argument);
    fail(where, std::string(option) + " " + std::to_string(*picked) + " is not one of its " + std::to_string(n) + " " +
                    noun + "s (0 to " + std::to_string(n - 1) + ")" + axes, ErrorCode::Argument);
}

}  // namespace

Plane pick_plane(const std::string& where, const VolumeFileInfo& info, const LoadOptions& options) {
    if (VolumeFileInfo* out = inspection()) {
        *out = info;
        throw Inspected{};
    }
    const std::int64_t channels = info.size(AxisKind::Channel), times = info.size(AxisKind::Time);
    std::string missing;  // what must be picked and is not
    if (channels > 1 && !options.channel)
        missing = std::to_string(channels) + " channels: pick one with --channel C (Python: channel=), C from 0 to " +
                  std::to_string(channels - 1);
    if (times > 1 && !options.time)
        missing += (missing.empty() ? "" : "; and ") + std::to_string(times) +
                   " time steps: pick one with --time T (Python: time=), T from 0 to " + std::to_string(times - 1);
    if (!missing.empty())
        fail(where, info.format + " with " + missing + " (axes " + info.axes_text() + ", slowest first)",
             ErrorCode::Argument);
    Plane plane;
    plane.channel = pick(where, info, AxisKind::Channel, "channel", "--channel", options.channel);
    plane.time = pick(where, info, AxisKind::Time, "time step", "--time", options.time);
    return plane;
}

Volume gather_volume(const std::byte* data, const VoxelLayout& layout, std::uint64_t first,
                     const std::array<std::uint64_t, 3>& step, const std::string& where) {
    const std::size_t width = scalar_size(layout.type);
    const std::size_t size = voxel_bytes(layout.dims, layout.type, where);
    std::shared_ptr<std::byte> voxels = allocate_voxels(size, where);
    std::byte* out = voxels.get();
    const auto copy = [&](auto element) {  // (a fixed width: one move per voxel)
        constexpr std::size_t w = sizeof(element);
        for (std::int64_t z = 0; z < layout.dims[2]; ++z)
            for (std::int64_t y = 0; y < layout.dims[1]; ++y) {
                const std::byte* row = data + (first + std::uint64_t(z) * step[2] + std::uint64_t(y) * step[1]) * w;
                for (std::int64_t x = 0; x < layout.dims[0]; ++x, out += w)
                    std::memcpy(out, row + std::uint64_t(x) * step[0] * w, w);
            }
    };
    switch (width) {
        case 1: copy(std::uint8_t{}); break;
        case 2: copy(std::uint16_t{}); break;
        case 4: copy(std::uint32_t{}); break;
        default: copy(std::uint64_t{}); break;
    }
    return Volume::adopt(layout.dims, layout.type, std::move(voxels), layout.spacing);
}

VolumeFileInfo space_info(std::string format, const Dims& dims, ScalarType type, const std::array<double, 3>& spacing) {
    return VolumeFileInfo{.format = std::move(format),
                          .axes = {{AxisKind::Z, dims[2]}, {AxisKind::Y, dims[1]}, {AxisKind::X, dims[0]}},
                          .type = type,
                          .spacing = spacing};
}

}  // namespace io_detail

VolumeFileInfo inspect_volume(const std::filesystem::path& path, const LoadOptions& options) {
    VolumeFileInfo info;
    struct Scope {  // the inspection is this thread's until load_volume returns or throws
        explicit Scope(VolumeFileInfo* p) { io_detail::inspection() = p; }
        ~Scope() { io_detail::inspection() = nullptr; }
    } scope(&info);
    try {
        load_volume(path, options);
    } catch (const io_detail::Inspected&) {
        return info;
    }
    // A reader that returned without pick_plane (none should).
    io_detail::fail(path.string(), "internal error: the reader told nothing of the file's axes", ErrorCode::Internal);
}

}  // namespace kdskip
