// SPDX-License-Identifier: Apache-2.0
// OME-Zarr images (OME-NGFF 0.4 on Zarr v2, 0.5 on Zarr v3): the first
// multiscale image of a group, its axes, the level --level names or the
// finest that fits the memory limit, and the spacing of that level (its
// scale times the image's, the three units made one).
#include <algorithm>
#include <cmath>
#include <map>

#include "io/zarr.hpp"

namespace kdskip::io_detail::zarr {

namespace {

using json = nlohmann::json;

// Meters per OME-NGFF space unit.
std::optional<double> meters_per(const std::string& unit) {
    static const std::map<std::string, double> units = {
        {"angstrom", 1e-10}, {"attometer", 1e-18}, {"centimeter", 1e-2}, {"decimeter", 1e-1}, {"exameter", 1e18},
        {"femtometer", 1e-15}, {"foot", 0.3048}, {"gigameter", 1e9}, {"hectometer", 1e2}, {"inch", 0.0254},
        {"kilometer", 1e3}, {"megameter", 1e6}, {"meter", 1}, {"micrometer", 1e-6}, {"mile", 1609.344},
        {"millimeter", 1e-3}, {"nanometer", 1e-9}, {"parsec", 3.0856775814913673e16}, {"petameter", 1e15},
        {"picometer", 1e-12}, {"terameter", 1e12}, {"yard", 0.9144}, {"yoctometer", 1e-24}, {"yottameter", 1e24},
        {"zeptometer", 1e-21}, {"zettameter", 1e21}};
    const auto it = units.find(unit);
    return it == units.end() ? std::nullopt : std::optional(it->second);
}

// The product of the "scale" transformations of a list (a "translation" is
// the origin, which kdskip does not keep); `rank` factors.
std::vector<double> scale_of(const json& transforms, std::size_t rank, const std::string& where) {
    std::vector<double> s(rank, 1.0);
    if (transforms.is_null()) return s;
    if (!transforms.is_array()) fail(where, "OME-Zarr coordinateTransformations is not a list");
    for (const json& t : transforms) {
        const std::string type = t.is_object() ? t.value("type", std::string()) : "";
        if (type == "translation" || type == "identity") continue;
        if (type != "scale") fail(where, "OME-Zarr coordinate transformation " + quote(t.dump()) + " is not read", ErrorCode::Unsupported);
        const json v = t.value("scale", json());
        if (!v.is_array() || v.size() != rank) fail(where, "OME-Zarr scale " + quote(v.dump()) + " is not " + std::to_string(rank) + " numbers");
        for (std::size_t d = 0; d < rank; ++d) {
            if (!v[d].is_number()) fail(where, "OME-Zarr scale " + quote(v.dump()) + " is not numbers");
            s[d] *= v[d].get<double>();
        }
    }
    return s;
}

struct Level {
    std::string path;
    Array array;
    std::vector<AxisKind> kinds;
    std::uint64_t plane_bytes = 0;
};

}  // namespace

Volume load_ome(const fs::path& folder, const json& ms_list, const std::string& format, bool v3, const LoadOptions& options) {
    const std::string where = folder.string();
    if (!ms_list.is_array() || ms_list.empty() || !ms_list[0].is_object()) fail(where, "OME-Zarr multiscales is not a list of images");
    const json& ms = ms_list[0];
    // The axes: OME-NGFF 0.4+ objects {name, type, unit}, 0.3 names; 0.1
    // and 0.2 images are 5-D t, c, z, y, x.
    std::vector<std::string> names, units;
    const json axes = ms.value("axes", json());
    for (const json& ax : axes.is_array() ? axes : json::array()) {
        const std::string name = ax.is_string() ? ax.get<std::string>() : ax.is_object() ? ax.value("name", std::string()) : "";
        const std::string type = ax.is_object() ? ax.value("type", std::string()) : "";
        names.push_back(type == "channel" ? "c" : type == "time" ? "t" : name);
        units.push_back(ax.is_object() && ax.value("unit", json()).is_string() ? ax["unit"].get<std::string>() : "");
    }
    if (axes.is_null() && (ms.value("version", "") == "0.1" || ms.value("version", "") == "0.2")) names = {"t", "c", "z", "y", "x"};
    const json datasets = ms.value("datasets", json());
    if (!datasets.is_array() || datasets.empty()) fail(where, "OME-Zarr multiscales without datasets");
    std::vector<Level> levels;
    for (const json& ds : datasets) {
        if (!ds.is_object() || !ds.value("path", json()).is_string()) fail(where, "OME-Zarr dataset without a path");
        Level l;
        l.path = ds["path"].get<std::string>();
        if (l.path.empty() || l.path.find("..") != std::string::npos || l.path[0] == '/')
            fail(where, "OME-Zarr dataset path " + quote(l.path) + " is not a folder of the image");
        const fs::path at = folder / l.path;
        if (v3) {
            const json m = read_json(at / "zarr.json");
            if (!m.is_object() || m.value("node_type", "") != "array") fail((at / "zarr.json").string(), "not a Zarr array");
            l.array = parse_array(at, &m);
        } else {
            l.array = parse_array(at, nullptr);
        }
        l.kinds = axis_kinds(names.empty() ? l.array.names : names, l.array.shape.size(), at.string());
        l.plane_bytes = scalar_size(l.array.type);
        for (std::size_t d = 0; d < l.kinds.size(); ++d)
            if (l.kinds[d] != AxisKind::Channel && l.kinds[d] != AxisKind::Time)
                l.plane_bytes = checked_product(l.plane_bytes, std::uint64_t(l.array.shape[d]), at.string(), "the level's size");
        levels.push_back(std::move(l));
    }
    // The level: --level, else the finest whose plane fits the memory limit.
    const std::uint64_t limit = options.max_memory ? *options.max_memory : available_memory();
    const std::string limit_text = options.max_memory ? "--max-memory " + format_bytes(limit) : format_bytes(limit) + " of memory available";
    const std::string n = std::to_string(levels.size());
    std::size_t pick = 0;
    std::string why;
    if (options.level) {
        if (*options.level < 0 || std::size_t(*options.level) >= levels.size())
            fail(where, "--level " + std::to_string(*options.level) + " is not one of its " + n + " levels (0 to " +
                            std::to_string(levels.size() - 1) + ")", ErrorCode::Argument);
        pick = std::size_t(*options.level);
        why = "picked by --level";
    } else {
        while (pick < levels.size() && levels[pick].plane_bytes > limit) ++pick;
        if (pick == levels.size())
            fail(where, "no level of the " + n + "-level OME-Zarr pyramid fits " + limit_text + ": the coarsest, level " +
                            std::to_string(levels.size() - 1) + ", needs " + format_bytes(levels.back().plane_bytes),
                 ErrorCode::OutOfMemory);
        why = "the finest that fits " + limit_text;
    }
    const Level& level = levels[pick];
    const Array& a = level.array;
    // Spacing: the level's scale times the image's, each axis in one unit.
    const std::size_t rank = a.shape.size();
    std::vector<double> scale = scale_of(datasets[pick].value("coordinateTransformations", json()), rank, where);
    const std::vector<double> global = scale_of(ms.value("coordinateTransformations", json()), rank, where);
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    // The unit of x is the one unit of all three.
    const std::size_t x_axis = std::size_t(std::find(level.kinds.begin(), level.kinds.end(), AxisKind::X) - level.kinds.begin());
    std::string unit = x_axis < units.size() ? units[x_axis] : "", converted;
    for (std::size_t d = 0; d < rank; ++d) {
        const AxisKind k = level.kinds[d];
        if (k == AxisKind::Channel || k == AxisKind::Time) continue;
        const std::string u = d < units.size() ? units[d] : "";
        if (!u.empty() && !meters_per(u)) fail(where, "OME-Zarr unit " + quote(u) + " is not a space unit of OME-NGFF", ErrorCode::Unsupported);
        if (u.empty() != unit.empty())
            fail(where, "OME-Zarr axes with and without units (" + (u.empty() ? unit : u) + ")", ErrorCode::Unsupported);
        double s = scale[d] * global[d];
        if (u != unit) {
            s *= *meters_per(u) / *meters_per(unit);
            converted += std::string(converted.empty() ? "" : ", ") + std::string(axis_name(k)) + " from " + u;
        }
        spacing[k == AxisKind::X ? 0 : k == AxisKind::Y ? 1 : 2] = s;
    }
    if (const auto problem = spacing_problem(spacing)) fail(where, "OME-Zarr scale: " + *problem);
    VolumeFileInfo info = array_info(format, a, level.kinds, spacing);
    for (std::size_t i = 0; i < levels.size(); ++i) {
        VolumeFileInfo li = array_info("", levels[i].array, levels[i].kinds, {});
        info.details.push_back("level " + std::to_string(i) + " (" + quote(levels[i].path) + "): " + li.axes_text() + " (" +
                               format_bytes(levels[i].plane_bytes) + " to read)");
    }
    const std::int64_t x0 = levels[0].array.shape[std::find(levels[0].kinds.begin(), levels[0].kinds.end(), AxisKind::X) - levels[0].kinds.begin()];
    const double coarser = double(x0) / double(info.size(AxisKind::X));
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%gx coarser", std::round(coarser * 100) / 100);
    info.details.push_back("level " + std::to_string(pick) + " of " + n + (pick ? " (" + std::string(ratio) + ")" : "") + ", " + why);
    if (!unit.empty()) info.details.push_back("spacing in " + unit + (converted.empty() ? "" : " (" + converted + ")"));
    const Plane plane = pick_plane(where, info, options);
    return read_plane(a, level.kinds, plane, spacing, options, (folder / level.path).string());
}

}  // namespace kdskip::io_detail::zarr
