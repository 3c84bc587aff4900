// SPDX-License-Identifier: Apache-2.0
#include "view/tf_editor.hpp"

#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <type_traits>

#include "kdskip/error.hpp"
#include "view/curve.hpp"

namespace kdskip::view {

Histogram Histogram::of(const Volume& volume, double lo, double hi, int bins) {
    Histogram h;
    h.lo = lo;
    h.hi = hi;
    h.counts.assign(std::size_t(std::max(1, bins)), 0.0);
    const double scale = hi > lo ? double(h.counts.size()) / (hi - lo) : 0.0;
    const auto last = std::int64_t(h.counts.size()) - 1;
    dispatch_scalar(volume.type(), [&](auto t) {
        using T = decltype(t);
        const T* p = volume.as<T>();
        for (std::int64_t i = 0; i < volume.voxel_count(); ++i) {
            const double x = double(p[i]);
            if (!std::isfinite(x)) continue;
            const auto b = std::int64_t((x - lo) * scale);
            h.counts[std::size_t(std::clamp<std::int64_t>(b, 0, last))] += 1;
        }
    });
    return h;
}

const std::vector<ColorMap>& builtin_color_maps() {
    static const std::vector<ColorMap> maps = {
        {"white", {{0, 1, 1, 1}, {1, 1, 1, 1}}},  // a TF without colours (as kdskip renders it)
        {"grey", {{0, 0, 0, 0}, {1, 1, 1, 1}}},
        // matplotlib's viridis at tenths
        {"viridis",
         {{0.0, 0.267, 0.005, 0.329}, {0.1, 0.283, 0.141, 0.458}, {0.2, 0.254, 0.265, 0.530},
          {0.3, 0.207, 0.372, 0.553}, {0.4, 0.164, 0.471, 0.558}, {0.5, 0.128, 0.567, 0.551},
          {0.6, 0.135, 0.659, 0.518}, {0.7, 0.267, 0.749, 0.441}, {0.8, 0.478, 0.821, 0.318},
          {0.9, 0.741, 0.873, 0.150}, {1.0, 0.993, 0.906, 0.144}}},
        // Moreland's cool-warm (ParaView's "Cool to Warm") at quarters
        {"cool-warm",
         {{0.0, 0.230, 0.299, 0.754}, {0.25, 0.552, 0.690, 0.996}, {0.5, 0.865, 0.865, 0.865},
          {0.75, 0.956, 0.604, 0.486}, {1.0, 0.706, 0.016, 0.150}}},
    };
    return maps;
}

ColorMap load_color_map(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path + ": cannot open the colour map file");
    std::stringstream text;
    text << in.rdbuf();
    nlohmann::json doc = nlohmann::json::parse(text.str(), nullptr, false);
    if (doc.is_discarded()) throw Error(path + ": not JSON");
    const nlohmann::json* preset = doc.is_array() && !doc.empty() ? &doc[0] : &doc;
    if (!preset->is_object() || !preset->contains("RGBPoints") || !(*preset)["RGBPoints"].is_array())
        throw Error(path + ": no \"RGBPoints\" in the first preset");
    const auto& rgb = (*preset)["RGBPoints"];
    if (rgb.empty() || rgb.size() % 4 != 0) throw Error(path + ": \"RGBPoints\" is not a list of x,r,g,b");
    ColorMap map;
    map.name = preset->contains("Name") && (*preset)["Name"].is_string() ? (*preset)["Name"].get<std::string>() : path;
    for (std::size_t i = 0; i < rgb.size(); i += 4) {
        ColorPoint c;
        double* f[4] = {&c.x, &c.r, &c.g, &c.b};
        for (int k = 0; k < 4; ++k) {
            if (!rgb[i + std::size_t(k)].is_number()) throw Error(path + ": \"RGBPoints\" holds a non-number");
            *f[k] = rgb[i + std::size_t(k)].get<double>();
            if (!std::isfinite(*f[k])) throw Error(path + ": \"RGBPoints\" holds a non-finite number");
        }
        map.points.push_back(c);
    }
    std::stable_sort(map.points.begin(), map.points.end(), [](const ColorPoint& a, const ColorPoint& b) { return a.x < b.x; });
    const double first = map.points.front().x, last = map.points.back().x;
    for (auto& c : map.points) c.x = last > first ? (c.x - first) / (last - first) : 0.0;
    return map;
}

TfEditor::TfEditor(double lo, double hi, bool integer, Histogram histogram)
    : lo_(lo), hi_(hi > lo ? hi : lo + 1), integer_(integer), histogram_(std::move(histogram)) {
    for (double c : histogram_.counts) peak_log_ = std::max(peak_log_, std::log1p(c));
    map_ = builtin_color_maps()[0];
}

const TransferFunction& TfEditor::transfer_function() const {
    // Made once per edit, not per call: the panel, a job and the log each
    // ask every frame, and a TF of 10^6 points takes a while to make.
    if (tf_) return *tf_;
    std::vector<ColorPoint> colors;
    for (ColorPoint c : map_.points) {
        c.x = lo_ + c.x * (hi_ - lo_);
        colors.push_back(c);
    }
    TransferFunction tf = TransferFunction::from_points(points_, std::move(colors));
    tf.set_name("kdskip view");
    tf_ = std::move(tf);
    return *tf_;
}

void TfEditor::set(const TransferFunction& tf) {
    tf_.reset();
    points_ = tf.opacity_points();
    if (points_.empty() && !tf.visible().empty())  // an alpha range: its step points
        points_ = TransferFunction::parse_paraview(tf.to_paraview()).opacity_points();
    if (tf.color_points().empty()) {
        map_ = builtin_color_maps()[0];
        map_choice_ = 0;
    } else {
        ColorMap map{"from file", {}};
        for (ColorPoint c : tf.color_points()) {
            c.x = (c.x - lo_) / (hi_ - lo_);
            map.points.push_back(c);
        }
        map_ = std::move(map);
        map_choice_ = -1;
    }
    drag_ = -1;
}

double TfEditor::snap(double x) const {
    x = std::clamp(x, lo_, hi_);
    return integer_ ? std::round(x) : x;
}

int TfEditor::add(double x, double alpha) {
    const OpacityPoint p{snap(x), std::clamp(alpha, 0.0, 1.0)};
    const auto at = std::upper_bound(points_.begin(), points_.end(), p.x,
                                     [](double v, const OpacityPoint& q) { return v < q.x; });
    const auto index = at - points_.begin();  // (before the insert, which may reallocate)
    points_.insert(at, p);
    tf_.reset();
    return int(index);
}

bool TfEditor::move(int index, double x, double alpha) {
    if (index < 0 || index >= int(points_.size())) return false;
    const auto i = std::size_t(index);
    double v = snap(x);
    if (i > 0) v = std::max(v, points_[i - 1].x);
    if (i + 1 < points_.size()) v = std::min(v, points_[i + 1].x);
    const OpacityPoint p{v, std::clamp(alpha, 0.0, 1.0)};
    if (p.x == points_[i].x && p.alpha == points_[i].alpha) return false;
    points_[i] = p;
    tf_.reset();
    return true;
}

bool TfEditor::remove(int index) {
    if (index < 0 || index >= int(points_.size()) || points_.size() <= 1) return false;
    points_.erase(points_.begin() + index);
    tf_.reset();
    drag_ = -1;
    return true;
}

void TfEditor::set_color_map(const ColorMap& map) {
    map_ = map;
    tf_.reset();
}

bool TfEditor::load(const std::string& path) {
    try {
        TransferFunction tf = TransferFunction::load_paraview(path);
        set(tf.mapped(TfRange{}, std::array<double, 2>{lo_, hi_}));
        message_.clear();
        return true;
    } catch (const std::exception& e) {
        message_ = e.what();
        return false;
    }
}

bool TfEditor::save(const std::string& path, bool overwrite) {
    try {
        transfer_function().save_paraview(path, overwrite);
        message_ = "saved " + path;
        return true;
    } catch (const std::exception& e) {
        message_ = e.what();
        return false;
    }
}

bool TfEditor::draw() {
    bool changed = false;
    const float width = ImGui::GetContentRegionAvail().x;
    const float height = 150;
    const ImVec2 p0 = ImGui::GetCursorScreenPos();
    const ImVec2 p1(p0.x + width, p0.y + height);
    ImGui::InvisibleButton("tf-canvas", ImVec2(width, height),
                           ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonRight);
    const bool hovered = ImGui::IsItemHovered();
    ImDrawList* dl = ImGui::GetWindowDrawList();
    dl->AddRectFilled(p0, p1, IM_COL32(24, 24, 28, 255));
    // The histogram, log counts.
    const auto bins = histogram_.counts.size();
    for (std::size_t b = 0; b < bins; ++b) {
        const float h = float(std::log1p(histogram_.counts[b]) / peak_log_) * height;
        const float x0 = p0.x + width * float(b) / float(bins), x1 = p0.x + width * float(b + 1) / float(bins);
        if (h > 0) dl->AddRectFilled(ImVec2(x0, p1.y - h), ImVec2(std::max(x1, x0 + 1), p1.y), IM_COL32(90, 90, 100, 255));
    }
    const auto to_screen = [&](const OpacityPoint& p) {
        const double u = (std::clamp(p.x, lo_, hi_) - lo_) / (hi_ - lo_);
        return ImVec2(p0.x + float(u) * width, p1.y - float(p.alpha) * height);
    };
    const ImVec2 mouse = ImGui::GetIO().MousePos;
    const auto from_screen = [&](ImVec2 m) {
        return OpacityPoint{lo_ + double((m.x - p0.x) / width) * (hi_ - lo_), double((p1.y - m.y) / height)};
    };
    // The opacity curve, clamped outside the points: at most 4 points per
    // pixel column drawn (thin_polyline), whatever the TF holds.
    const std::vector<std::size_t> drawn = thin_polyline(points_.size(), [&](std::size_t i) {
        const ImVec2 s = to_screen(points_[i]);
        return std::array<float, 2>{s.x, s.y};
    });
    if (!points_.empty()) {
        std::vector<ImVec2> line;
        line.reserve(drawn.size() + 2);
        line.push_back(ImVec2(p0.x, to_screen(points_.front()).y));
        for (std::size_t i : drawn) line.push_back(to_screen(points_[i]));
        line.push_back(ImVec2(p1.x, to_screen(points_.back()).y));
        dl->AddPolyline(line.data(), int(line.size()), IM_COL32(255, 200, 60, 255), 0, 2.0f);
    }
    // The point under the mouse: only those within 8 pixels of it across
    // (the points are sorted by value, so by x on screen).
    constexpr float kGrab = 8;
    int near = -1;
    float best = kGrab * kGrab;
    const auto from = std::lower_bound(points_.begin(), points_.end(), mouse.x - kGrab,
                                       [&](const OpacityPoint& p, float x) { return to_screen(p).x < x; });
    for (auto it = from; it != points_.end() && to_screen(*it).x <= mouse.x + kGrab; ++it) {
        const ImVec2 s = to_screen(*it);
        const float d = (s.x - mouse.x) * (s.x - mouse.x) + (s.y - mouse.y) * (s.y - mouse.y);
        if (d <= best) best = d, near = int(it - points_.begin());
    }
    const auto marker = [&](std::size_t i) {
        const bool hot = int(i) == near || int(i) == drag_;
        dl->AddCircleFilled(to_screen(points_[i]), hot ? 6.0f : 4.5f, hot ? IM_COL32(255, 255, 255, 255) : IM_COL32(255, 200, 60, 255));
    };
    for (std::size_t i : drawn) marker(i);
    // The grabbed and the hovered point on top, even where thinning left them out.
    for (int i : {near, drag_})
        if (i >= 0 && std::size_t(i) < points_.size()) marker(std::size_t(i));
    // Mouse: left adds or grabs a point, drags it; right deletes one.
    if (hovered && ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
        if (near >= 0) {
            drag_ = near;
        } else {
            const OpacityPoint p = from_screen(mouse);
            drag_ = add(p.x, p.alpha);
            changed = true;
        }
    }
    if (drag_ >= 0) {
        if (ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
            const OpacityPoint p = from_screen(mouse);
            changed |= move(drag_, p.x, p.alpha);
        } else {
            drag_ = -1;
        }
    }
    if (hovered && ImGui::IsMouseClicked(ImGuiMouseButton_Right) && near >= 0) changed |= remove(near);
    if (hovered && near >= 0)
        ImGui::SetTooltip("value %.6g, opacity %.3f", points_[std::size_t(near)].x, points_[std::size_t(near)].alpha);
    // The colour bar.
    const ImVec2 c0(p0.x, p1.y + 3);
    const TransferFunction& tf = transfer_function();
    constexpr int kSegments = 96;
    for (int s = 0; s < kSegments; ++s) {
        const double v = lo_ + (hi_ - lo_) * (s + 0.5) / kSegments;
        const auto rgb = tf.color(v);
        dl->AddRectFilled(ImVec2(c0.x + width * float(s) / kSegments, c0.y),
                          ImVec2(c0.x + width * float(s + 1) / kSegments + 1, c0.y + 12),
                          IM_COL32(int(rgb[0] * 255), int(rgb[1] * 255), int(rgb[2] * 255), 255));
    }
    ImGui::Dummy(ImVec2(width, 16));
    ImGui::Text("%.6g", lo_);
    ImGui::SameLine(width - 60);
    ImGui::Text("%.6g", hi_);
    ImGui::TextDisabled("left: add / drag a point, right: delete");

    // Colour maps.
    const auto& maps = builtin_color_maps();
    const char* current = map_choice_ >= 0 ? maps[std::size_t(map_choice_)].name.c_str() : map_.name.c_str();
    if (ImGui::BeginCombo("colour map", current)) {
        for (std::size_t i = 0; i < maps.size(); ++i)
            if (ImGui::Selectable(maps[i].name.c_str(), int(i) == map_choice_)) {
                map_choice_ = int(i);
                set_color_map(maps[i]);
                changed = true;
            }
        ImGui::EndCombo();
    }
    ImGui::InputText("file", path_.data(), path_.size());
    if (ImGui::Button("load TF")) changed |= load(path_.data());
    ImGui::SameLine();
    if (ImGui::Button("save TF")) save(path_.data(), overwrite_);
    ImGui::SameLine();
    if (ImGui::Button("load colour map")) {
        try {
            set_color_map(load_color_map(path_.data()));
            map_choice_ = -1;
            message_.clear();
            changed = true;
        } catch (const std::exception& e) {
            message_ = e.what();
        }
    }
    ImGui::SameLine();
    ImGui::Checkbox("overwrite", &overwrite_);
    if (!message_.empty())
        ImGui::TextColored(message_.rfind("saved ", 0) == 0 ? ImVec4(0.5f, 0.9f, 0.5f, 1) : ImVec4(1, 0.45f, 0.4f, 1),
                           "%s", message_.c_str());
    return changed;
}

}  // namespace kdskip::view
