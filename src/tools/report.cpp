// SPDX-License-Identifier: Apache-2.0
#include "tools/report.hpp"

#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <ctime>
#include <fstream>

#include "kdskip/render.hpp"
#include "kdskip/version.hpp"
#include "util/format.hpp"
#include "util/thread_pool.hpp"

namespace kdskip::report {

std::string dump(const nlohmann::json& j, int indent) {
    return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

nlohmann::json box_json(const Box& b) {
    return nlohmann::json::array({b.lo[0], b.lo[1], b.lo[2], b.hi[0], b.hi[1], b.hi[2]});
}

void add_tree(nlohmann::json& out, const Tree& tree) {
    out[field::grid_dims] = tree.grid_dims;
    out[field::root] = tree.nodes.empty() ? nlohmann::json(nullptr) : box_json(tree.nodes[0].box);
    auto nodes = nlohmann::json::array();
    for (const Node& n : tree.nodes) {
        auto children = nlohmann::json::array();
        for (int c : n.child)
            if (c >= 0) children.push_back(c);
        nodes.push_back({{field::box, box_json(n.box)},
                         {field::axis, n.axis},
                         {field::split, n.axis >= 0 ? nlohmann::json(n.split) : nlohmann::json(nullptr)},
                         {field::children, children}});
    }
    out[field::nodes] = std::move(nodes);
    auto leaves = nlohmann::json::array();
    for (const Box& b : tree.leaves) leaves.push_back(box_json(b));
    out[field::leaves] = std::move(leaves);
    add_tree_summary(out, TreeSummary::of(tree));
}

TreeSummary TreeSummary::of(const Tree& tree) {
    return {std::int64_t(tree.nodes.size()), std::int64_t(tree.leaves.size()), tree.occupied,
            empty_space_removed(tree)};
}

void add_tree_summary(nlohmann::json& out, const TreeSummary& s) {
    out[field::node_count] = s.node_count;
    out[field::leaf_count] = s.leaf_count;
    out[field::occupied] = s.occupied;
    out[field::empty_removed] = s.empty_removed;
}

TreeSummary tree_summary_from(const nlohmann::json& in) {
    return {in.at(field::node_count).get<std::int64_t>(), in.at(field::leaf_count).get<std::int64_t>(),
            in.at(field::occupied).get<std::int64_t>(), in.at(field::empty_removed).get<double>()};
}

nlohmann::json timings_json(const PhaseTimes& t) {
    const double values[] = {t.prepare, t.classify, t.index, t.split, t.total};
    nlohmann::json out = nlohmann::json::object();
    for (std::size_t i = 0; i < std::size(field::phases); ++i) out[field::phases[i]] = values[i];
    return out;
}

PhaseTimes timings_from(const nlohmann::json& in) {
    double v[std::size(field::phases)];
    for (std::size_t i = 0; i < std::size(field::phases); ++i) v[i] = in.at(field::phases[i]).get<double>();
    return {v[0], v[1], v[2], v[3], v[4]};
}

void add_memory(nlohmann::json& out, std::size_t aux_bytes) { out[field::aux_bytes] = aux_bytes; }

nlohmann::json machine_json() {
    std::string cpu = "unknown";
    std::ifstream info("/proc/cpuinfo");
    for (std::string line; std::getline(info, line);)
        if (line.starts_with("model name")) {
            cpu = line.substr(line.find(':') + 2);
            break;
        }
    utsname u{};
    ::uname(&u);
    char date[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    return {{field::cpu, cpu},
            {field::cores, par::detail::available_cores()},
            {field::memory_bytes, std::int64_t(::sysconf(_SC_PHYS_PAGES)) * ::sysconf(_SC_PAGE_SIZE)},
            {field::compiler, std::string("g++ ") + __VERSION__},
            {field::os, std::string(u.sysname) + " " + u.release},
            {field::date, date},
            {field::version, kVersion}};
}

nlohmann::json render_stats_json(const RenderStats& stats) {
    nlohmann::json out = {{field::frame_ms, stats.ms},
                          {field::rays, stats.rays},
                          {field::samples, stats.samples},
                          {field::steps, stats.steps},
                          {field::samples_occupied, stats.samples_occupied},
                          {field::msamples_per_s, stats.ms > 0 ? double(stats.samples) / (stats.ms * 1e3) : 0.0}};
    out[field::samples_per_occupied] = nullptr;
    if (stats.samples_occupied > 0)
        out[field::samples_per_occupied] = double(stats.samples) / double(stats.samples_occupied);
    else if (stats.samples_occupied == 0)
        out[field::samples_per_occupied] = 1.0;  // nothing to take, and nothing taken (skipping is lossless)
    return out;
}

nlohmann::json renderer_json(const VolumeRenderer& r) {
    const RendererConfig& c = r.config();
    nlohmann::json out = {{field::device, device_name(c.device)},
                          {field::skip, skip_name(c.skip)},
                          {field::sampling, sampling_name(c.sampling)},
                          {field::channels, r.channels()},
                          {field::threads, r.threads()},
                          {field::builder, c.builder},
                          {field::build_ms, r.build_ms()},
                          {field::prepare_ms, r.prepare_ms()},
                          {field::boxes, r.boxes()}};
    if (c.device == Device::Gl) {
        const GlDetails gl = r.gl_details();
        out[field::gl_renderer] = gl.renderer;
        out[field::gl_platform] = gl.platform;
        out[field::volume_upload_ms] = gl.volume_upload_ms;
        out[field::tf_upload_ms] = gl.tf_upload_ms;
    }
    return out;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

PhaseTimes median_times(const std::vector<PhaseTimes>& runs) {
    auto pick = [&](double PhaseTimes::*field) {
        std::vector<double> v;
        for (const auto& r : runs) v.push_back(r.*field);
        return median(v);
    };
    return {pick(&PhaseTimes::prepare), pick(&PhaseTimes::classify), pick(&PhaseTimes::index),
            pick(&PhaseTimes::split), pick(&PhaseTimes::total)};
}

namespace {

double parse_number(const std::string& s, const std::string& what) {
    const auto v = parse_finite(s);
    if (!v) throw Error(what + ": \"" + s + "\" is not a finite number");
    return *v;
}

}  // namespace

std::array<double, 2> parse_alpha_range(const std::string& text, const std::string& option) {
    auto colon = text.find(':');
    if (colon == std::string::npos) throw Error(option + ": expected LO:HI, got \"" + text + "\"");
    double lo = parse_number(text.substr(0, colon), option);
    double hi = parse_number(text.substr(colon + 1), option);
    if (lo > hi) throw Error(option + ": LO must not exceed HI in \"" + text + "\"");
    return {lo, hi};
}

Dims parse_dims(const std::string& text, const std::string& option) {
    // One separator throughout: commas, or x as in raw file names.
    const char sep = text.find(',') != std::string::npos ? ',' : 'x';
    Dims d{};
    std::size_t start = 0;
    for (int a = 0; a < 3; ++a) {
        std::size_t end = text.find(sep, start);
        if ((a < 2) != (end != std::string::npos))
            throw Error(option + ": expected X,Y,Z or XxYxZ (e.g. 256,256,128), got \"" + text + "\"");
        std::string part = text.substr(start, a < 2 ? end - start : std::string::npos);
        std::int64_t v = 0;
        auto [ptr, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
        if (part.empty() || ec != std::errc() || ptr != part.data() + part.size())
            throw Error(option + ": \"" + part + "\" in \"" + text + "\" is not a whole number");
        d[a] = v;
        start = end + 1;
    }
    check_dims(d, option);
    return d;
}

std::array<double, 3> parse_spacing(const std::string& text, const std::string& option) {
    std::array<double, 3> s{};
    std::size_t start = 0;
    for (int a = 0; a < 3; ++a) {
        const std::size_t end = text.find(',', start);
        if ((a < 2) != (end != std::string::npos))
            throw Error(option + ": expected X,Y,Z (e.g. 0.5,0.5,2.0), got \"" + text + "\"");
        s[std::size_t(a)] = parse_number(text.substr(start, a < 2 ? end - start : std::string::npos), option);
        start = end + 1;
    }
    check_spacing(s, option);
    return s;
}

double empty_space_removed(const Tree& tree) {
    const double cells = double(tree.grid_dims[0]) * double(tree.grid_dims[1]) * double(tree.grid_dims[2]);
    return cells > 0 ? 1.0 - double(tree.leaf_volume()) / cells : 1.0;
}

}  // namespace kdskip::report
