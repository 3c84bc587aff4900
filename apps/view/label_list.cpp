// SPDX-License-Identifier: Apache-2.0
#include "view/label_list.hpp"

#include <imgui.h>

#include <algorithm>

#include "util/text.hpp"

namespace kdskip::view {

LabelList::LabelList(LabelTable table, std::vector<LabelCount> counts)
    : table_(std::move(table)), counts_(std::move(counts)), ids_(label_ids(counts_)) {
    filter();
}

const TransferFunction& LabelList::transfer_function() const {
    if (!tf_) tf_ = table_.transfer_function(&ids_);
    return *tf_;
}

// (Each edit starts here: it clears the last edit's message and the TF.)
bool LabelList::present(std::int64_t id) {
    message_.clear();
    tf_.reset();
    if (std::binary_search(ids_.begin(), ids_.end(), id)) return true;
    message_ = "the volume holds no label " + std::to_string(id);
    return false;
}

bool LabelList::set_visible(std::int64_t id, bool visible) {
    if (!present(id) || table_.find(id)->visible == visible) return false;
    table_.set_visible(id, visible);
    return true;
}

bool LabelList::set_opacity(std::int64_t id, double opacity) {
    opacity = std::clamp(opacity, 0.0, 1.0);
    if (!present(id) || table_.find(id)->opacity == opacity) return false;
    table_.set_opacity(id, opacity);
    return true;
}

bool LabelList::set_color(std::int64_t id, std::array<double, 3> color) {
    for (double& c : color) c = std::clamp(c, 0.0, 1.0);
    if (!present(id) || table_.find(id)->color == color) return false;
    table_.set_color(id, color);
    return true;
}

bool LabelList::show_only(const std::vector<std::int64_t>& ids) {
    for (const std::int64_t id : ids)
        if (!present(id)) return false;
    const auto before = visible_ids();
    table_.show_only(ids);
    return visible_ids() != before;
}

std::vector<std::int64_t> LabelList::visible_ids() const {
    std::vector<std::int64_t> shown;
    for (const std::int64_t id : ids_)
        if (const Label* l = table_.find(id); l->visible && l->opacity > 0) shown.push_back(id);
    return shown;
}

bool LabelList::show_all() { return show_only(ids_); }

void LabelList::filter() {
    const std::string text = ascii_lower(search_.data());
    if (text == filtered_for_) return;
    filtered_for_ = text;
    listed_.clear();
    for (std::size_t i = 0; i < counts_.size(); ++i) {
        const std::int64_t id = counts_[i].id;
        if (text.empty() || std::to_string(id).find(text) != std::string::npos ||
            ascii_lower(table_.find(id)->name).find(text) != std::string::npos)
            listed_.push_back(i);
    }
}

bool LabelList::draw() {
    bool changed = false;
    ImGui::SetNextItemWidth(220);
    ImGui::InputTextWithHint("##search", "search by name or id", search_.data(), search_.size());
    filter();
    // "all" / "none": of the labels listed (all of them without a search).
    for (const bool visible : {true, false}) {
        ImGui::SameLine();
        if (ImGui::Button(visible ? "all" : "none"))
            for (const std::size_t i : listed_) changed |= set_visible(counts_[i].id, visible);
    }
    ImGui::SameLine();
    ImGui::TextDisabled("%zu of %zu shown", visible_ids().size(), ids_.size());
    constexpr ImGuiTableFlags flags = ImGuiTableFlags_ScrollY | ImGuiTableFlags_RowBg | ImGuiTableFlags_BordersInnerV;
    if (!ImGui::BeginTable("labels", 5, flags, ImVec2(0, 300))) return changed;
    ImGui::TableSetupScrollFreeze(0, 1);
    ImGui::TableSetupColumn("show", ImGuiTableColumnFlags_WidthFixed);
    ImGui::TableSetupColumn("opacity", ImGuiTableColumnFlags_WidthFixed, 70);
    ImGui::TableSetupColumn("name", ImGuiTableColumnFlags_WidthStretch);
    ImGui::TableSetupColumn("id", ImGuiTableColumnFlags_WidthFixed);
    ImGui::TableSetupColumn("voxels", ImGuiTableColumnFlags_WidthFixed);
    ImGui::TableHeadersRow();
    // Only the rows on screen are drawn: a FreeSurfer table lists thousands.
    ImGuiListClipper clipper;
    clipper.Begin(int(listed_.size()));
    while (clipper.Step())
        for (int row = clipper.DisplayStart; row < clipper.DisplayEnd; ++row) {
            const LabelCount& count = counts_[listed_[std::size_t(row)]];
            const Label& label = *table_.find(count.id);
            ImGui::PushID(row);
            ImGui::TableNextRow();
            ImGui::TableNextColumn();
            bool visible = label.visible;
            if (ImGui::Checkbox("##visible", &visible)) changed |= set_visible(count.id, visible);
            ImGui::SameLine();
            float rgb[3] = {float(label.color[0]), float(label.color[1]), float(label.color[2])};
            if (ImGui::ColorEdit3("##color", rgb, ImGuiColorEditFlags_NoInputs | ImGuiColorEditFlags_NoLabel))
                changed |= set_color(count.id, {double(rgb[0]), double(rgb[1]), double(rgb[2])});
            ImGui::TableNextColumn();
            float opacity = float(label.opacity);
            ImGui::SetNextItemWidth(-1);
            if (ImGui::SliderFloat("##opacity", &opacity, 0, 1, "%.2f")) changed |= set_opacity(count.id, opacity);
            ImGui::TableNextColumn();
            ImGui::TextUnformatted(label.name.c_str());
            ImGui::TableNextColumn();
            ImGui::Text("%lld", (long long)count.id);
            ImGui::TableNextColumn();
            ImGui::Text("%lld", (long long)count.voxels);
            ImGui::PopID();
        }
    ImGui::EndTable();
    return changed;
}

}  // namespace kdskip::view
