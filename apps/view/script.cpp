// SPDX-License-Identifier: Apache-2.0
#include "view/script.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "kdskip/error.hpp"
#include "kdskip/labels.hpp"
#include "util/format.hpp"
#include "util/text.hpp"

namespace kdskip::view {

namespace {

struct Name {
    Action::Kind kind;
    const char* text;
};
constexpr Name kNames[] = {
    {Action::Kind::Wait, "wait"},           {Action::Kind::Camera, "camera"},
    {Action::Kind::Orbit, "orbit"},         {Action::Kind::Zoom, "zoom"},
    {Action::Kind::Pan, "pan"},             {Action::Kind::ResetView, "reset_view"},
    {Action::Kind::DragPoint, "drag_point"}, {Action::Kind::AddPoint, "add_point"},
    {Action::Kind::DeletePoint, "delete_point"}, {Action::Kind::Boxes, "boxes"},
    {Action::Kind::Skip, "skip"},           {Action::Kind::ColorMap, "colormap"},
    {Action::Kind::LoadTf, "load_tf"},      {Action::Kind::SaveTf, "save_tf"},
    {Action::Kind::Screenshot, "screenshot"}, {Action::Kind::Mouse, "mouse"},
    {Action::Kind::Label, "label"},         {Action::Kind::LabelsShow, "labels_show"},
};

}  // namespace

std::string Action::name() const {
    for (const auto& n : kNames)
        if (n.kind == kind) return n.text;
    return "?";
}

Script load_script(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error("--script " + path + ": cannot open it");
    std::stringstream text;
    text << in.rdbuf();
    return parse_script(text.str(), path);
}

Script parse_script(std::string_view text, const std::string& path) {
    const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
    if (doc.is_discarded()) throw Error("--script " + path + ": malformed JSON");
    const nlohmann::json* list = &doc;
    Script script;
    if (doc.is_object() && doc.contains("actions")) {
        list = &doc["actions"];
        if (doc.contains("wait_for_images")) {
            if (!doc["wait_for_images"].is_boolean())
                throw Error("--script " + path + ": \"wait_for_images\" must be true or false");
            script.wait_for_images = doc["wait_for_images"].get<bool>();
        }
    }
    if (!list->is_array()) throw Error("--script " + path + ": expected {\"actions\": [...]} or an array of actions");
    std::vector<Action>& actions = script.actions;
    for (std::size_t i = 0; i < list->size(); ++i) {
        const nlohmann::json& a = (*list)[i];
        const std::string where = "--script " + path + ": action " + std::to_string(i);
        if (!a.is_object() || !a.contains("do") || !a["do"].is_string())
            throw Error(where + ": expected an object with \"do\": NAME");
        const std::string what = a["do"].get<std::string>();
        Action act;
        bool known = false;
        for (const auto& n : kNames)
            if (what == n.text) act.kind = n.kind, known = true;
        if (!known) {
            std::string all;
            for (const auto& n : kNames) all += (all.empty() ? "" : ", ") + std::string(n.text);
            throw Error(where + ": unknown action \"" + what + "\" (" + all + ")");
        }
        const auto number = [&](const char* key, double fallback) {
            if (!a.contains(key)) return fallback;
            if (!a[key].is_number() || !std::isfinite(a[key].get<double>()))
                throw Error(where + " (" + what + "): \"" + key + "\" must be a finite number");
            return a[key].get<double>();
        };
        // An index or button: a whole number in lo..hi, checked as a double
        // first (3e9 or 0.5 must be refused, not converted: a double out of
        // int's range is undefined behaviour, 0.5 would silently be 0).
        const auto whole = [&](const char* key, double fallback, int lo, int hi, const std::string& what_it_is) {
            const double v = number(key, fallback);
            if (!(v >= lo && v <= hi && v == std::floor(v)))
                throw Error(where + " (" + what + "): \"" + key + "\" must be " + what_it_is + ", got " + format_number(v));
            return int(v);
        };
        const auto pair = [&](const char* key) {
            if (!a.contains(key) || !a[key].is_array() || a[key].size() != 2 || !a[key][0].is_number() ||
                !a[key][1].is_number() || !std::isfinite(a[key][0].get<double>()) ||
                !std::isfinite(a[key][1].get<double>()))
                throw Error(where + " (" + what + "): \"" + key + "\" must be [number, number], both finite");
            return std::array<double, 2>{a[key][0].get<double>(), a[key][1].get<double>()};
        };
        // Window pixels and degrees (mouse, orbit, pan, wheel) become floats in
        // GLFW and ImGui: far beyond any screen is refused, not turned into inf.
        constexpr double kMaxScreen = 1e6;
        const auto screen_pair = [&](const char* key) {
            const auto xy = pair(key);
            if (std::abs(xy[0]) > kMaxScreen || std::abs(xy[1]) > kMaxScreen)
                throw Error(where + " (" + what + "): \"" + key + "\" must lie within +-1e6 (pixels or degrees)");
            return xy;
        };
        const auto string = [&](const char* key) {
            if (!a.contains(key) || !a[key].is_string() || a[key].get<std::string>().empty())
                throw Error(where + " (" + what + "): \"" + key + "\" must be a non-empty string");
            return a[key].get<std::string>();
        };
        const double frames = number("frames", 1);
        if (frames < 1 || frames > 100000 || frames != std::floor(frames))
            throw Error(where + " (" + what + "): \"frames\" must be a whole number 1..100000");
        act.frames = int(frames);
        // A label id: a whole number a volume can hold.
        const auto label_id = [&](const nlohmann::json& v) {
            if (!v.is_number_integer() || v.get<std::int64_t>() < kMinLabelId || v.get<std::int64_t>() > kMaxLabelId)
                throw Error(where + " (" + what + "): label ids must be 32-bit integers");
            return v.get<std::int64_t>();
        };
        // The TF actions edit one channel's TF; which channel the volume has
        // is known only when the action plays.
        const bool tf_action = act.kind == Action::Kind::DragPoint || act.kind == Action::Kind::AddPoint ||
                               act.kind == Action::Kind::DeletePoint || act.kind == Action::Kind::ColorMap ||
                               act.kind == Action::Kind::LoadTf || act.kind == Action::Kind::SaveTf;
        if (a.contains("channel")) {
            if (!tf_action) throw Error(where + " (" + what + "): \"channel\" is for the TF actions only");
            act.channel = whole("channel", 0, 0, kMaxChannels - 1,
                                "a channel, a whole number 0.." + std::to_string(kMaxChannels - 1));
        }
        switch (act.kind) {
            case Action::Kind::Wait:
            case Action::Kind::ResetView: break;
            case Action::Kind::Camera: act.text = string("camera"); break;
            case Action::Kind::Orbit: act.xy = screen_pair("by"); break;
            case Action::Kind::Pan: act.xy = screen_pair("by"); break;
            case Action::Kind::Zoom:
                act.factor = number("factor", 1);
                if (!(act.factor > 0)) throw Error(where + " (zoom): \"factor\" must be positive");
                break;
            case Action::Kind::DragPoint:
            case Action::Kind::DeletePoint:
                // Whether the TF has that point is known only when the action
                // plays (a message then, as for a bad file).
                if (!a.contains("point")) throw Error(where + " (" + what + "): \"point\" is missing (the point's index)");
                act.index = whole("point", 0, 0, std::numeric_limits<int>::max(),
                                  "a point's index, a whole number 0.." + std::to_string(std::numeric_limits<int>::max()));
                if (act.kind == Action::Kind::DragPoint) act.xy = pair("to");
                break;
            case Action::Kind::AddPoint: act.xy = pair("at"); break;
            case Action::Kind::Boxes:
                if (!a.contains("on") || !a["on"].is_boolean()) throw Error(where + " (boxes): \"on\" must be true or false");
                act.on = a["on"].get<bool>();
                break;
            case Action::Kind::Skip: act.text = string("mode"); break;
            case Action::Kind::ColorMap: act.text = string("name"); break;
            case Action::Kind::LoadTf:
            case Action::Kind::SaveTf: act.text = string("file"); break;
            case Action::Kind::Screenshot:
                // PNG only, as --screenshot and `kdskip render --out`; whether
                // the file can be written shows when the action plays.
                act.text = string("file");
                if (ascii_lower(std::filesystem::path(act.text).extension().string()) != ".png")
                    throw Error(where + " (screenshot): " + act.text +
                                ": kdskip writes PNG images only; give a name ending in .png");
                break;
            case Action::Kind::Mouse:
                // The pointer moved to `at` (window pixels) over the frames,
                // a button pressed or released, the wheel turned: the events
                // the window gets from GLFW.
                act.xy = screen_pair("at");
                act.index = whole("button", 0, 0, 2, "0, 1 or 2 (left, right, middle)");
                if (a.contains("down")) {
                    if (!a["down"].is_boolean()) throw Error(where + " (mouse): \"down\" must be true or false");
                    act.down = a["down"].get<bool>();
                }
                act.wheel = number("wheel", 0);
                if (std::abs(act.wheel) > kMaxScreen)
                    throw Error(where + " (mouse): \"wheel\" must lie within +-1e6");
                break;
            case Action::Kind::Label:
                // Whether the volume holds the id shows when the action plays.
                if (!a.contains("id")) throw Error(where + " (label): \"id\" is missing (the label's id)");
                act.id = label_id(a["id"]);
                if (a.contains("visible")) {
                    if (!a["visible"].is_boolean()) throw Error(where + " (label): \"visible\" must be true or false");
                    act.visible = a["visible"].get<bool>();
                }
                if (a.contains("opacity")) {
                    act.opacity = number("opacity", 1);
                    if (!(*act.opacity >= 0 && *act.opacity <= 1))
                        throw Error(where + " (label): \"opacity\" must lie in [0, 1]");
                }
                if (a.contains("color")) {
                    const auto& c = a["color"];
                    if (!c.is_array() || c.size() != 3 ||
                        !std::all_of(c.begin(), c.end(), [](const nlohmann::json& v) {
                            return v.is_number() && v.get<double>() >= 0 && v.get<double>() <= 1;
                        }))
                        throw Error(where + " (label): \"color\" must be [r, g, b], each in [0, 1]");
                    act.color = {c[0].get<double>(), c[1].get<double>(), c[2].get<double>()};
                }
                if (!act.visible && !act.opacity && !act.color)
                    throw Error(where + " (label): give \"visible\", \"opacity\" or \"color\"");
                break;
            case Action::Kind::LabelsShow:
                // "ids": [...] shows those only ([]: none); "all": every label.
                if (!a.contains("ids") || !(a["ids"].is_array() || a["ids"] == "all"))
                    throw Error(where + " (labels_show): \"ids\" must be a list of label ids or \"all\"");
                if (a["ids"].is_array()) {
                    act.ids.emplace();
                    for (const auto& v : a["ids"]) act.ids->push_back(label_id(v));
                }
                break;
        }
        actions.push_back(std::move(act));
    }
    return script;
}

}  // namespace kdskip::view
