// SPDX-License-Identifier: Apache-2.0
#pragma once
// The viewer's label list, for a label volume (`kdskip view --labels`): per
// label id the volume holds, its visibility, colour and opacity, name, id
// and voxel count, with a search box and "all" / "none". It replaces the TF
// editor (a label volume has no value axis to edit): every edit changes the
// label table, whose TF (LabelTable::transfer_function) the renderer takes.
// The model is plain C++; draw() is the Dear ImGui widget over it, and the
// script actions call the same edit functions.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "kdskip/labels.hpp"

namespace kdskip::view {

class LabelList {
public:
    // `counts`: the ids the volume holds with their voxels; `table` has an
    // entry for each (Scene's table, completed).
    LabelList(LabelTable table, std::vector<LabelCount> counts);

    const LabelTable& table() const { return table_; }
    // The table's TF over the ids present; valid until the next edit.
    const TransferFunction& transfer_function() const;

    // Edits; each returns whether anything changed, or sets message() and
    // returns false for an id the volume does not hold.
    bool set_visible(std::int64_t id, bool visible);
    bool set_opacity(std::int64_t id, double opacity);
    bool set_color(std::int64_t id, std::array<double, 3> color);
    bool show_only(const std::vector<std::int64_t>& ids);
    bool show_all();
    // The ids present that the TF shows (visible, opacity > 0), sorted.
    std::vector<std::int64_t> visible_ids() const;

    // The ImGui widget; true when the table changed this frame.
    bool draw();
    const std::string& message() const { return message_; }

private:
    bool present(std::int64_t id);
    // The ids of counts_ that the search box keeps (by name or id).
    void filter();
    LabelTable table_;
    std::vector<LabelCount> counts_;
    std::vector<std::int64_t> ids_;      // of counts_, sorted
    std::vector<std::size_t> listed_;    // indices into counts_ the search keeps
    std::array<char, 128> search_{};
    std::string filtered_for_ = "\x01";  // the search text listed_ is of
    std::string message_;
    mutable std::optional<TransferFunction> tf_;  // of table_; reset by every edit
};

}  // namespace kdskip::view
