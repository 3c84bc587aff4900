// SPDX-License-Identifier: Apache-2.0
#pragma once
// Label tables for label volumes (segmentations, atlases: an integer label id
// per voxel): a name, colour, opacity and visibility per id, read from
// kdskip's JSON, ITK-SNAP's label description files or FreeSurfer's colour
// look-up tables (docs/labels.md), or made up for the ids a volume has.
//
// A table becomes an ordinary TransferFunction (transfer_function()) whose
// visible set is exactly the visible ids, as points, so that the builders,
// tree files and renderers handle label volumes with no code of their own
// for tables.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "kdskip/transfer_function.hpp"
#include "kdskip/volume.hpp"

namespace kdskip {

struct Label {
    std::int64_t id = 0;
    std::string name;
    std::array<double, 3> color{1, 1, 1};  // RGB, each in [0, 1]
    double opacity = 1;                    // in [0, 1]
    bool visible = true;
};

// Label ids are those a kdskip volume can hold: 32-bit integers.
inline constexpr std::int64_t kMinLabelId = INT32_MIN;
inline constexpr std::int64_t kMaxLabelId = INT32_MAX;

class LabelTable {
public:
    LabelTable() = default;
    // Sorted by id; Error(Argument) for a repeated id, an id outside
    // [kMinLabelId, kMaxLabelId], or a colour or opacity outside [0, 1].
    explicit LabelTable(std::vector<Label> labels);

    // The entry kdskip makes up for `id`: named "label ID", visible with
    // opacity 1 and a colour that depends on the id alone (so an id keeps its
    // colour whatever else the volume holds); id 0 is "background", hidden.
    static Label default_label(std::int64_t id);
    // default_label() for each distinct id.
    static LabelTable for_ids(const std::vector<std::int64_t>& ids);

    // The three file formats (docs/labels.md); `source` names the input in
    // error messages ("SOURCE: line 12: ..."). Each problem is one
    // Error(Format): a malformed line, a value out of range, a repeated id.
    static LabelTable parse_json(std::string_view text, std::string_view source = "label table");
    static LabelTable parse_itksnap(std::string_view text, std::string_view source = "label table");
    static LabelTable parse_freesurfer(std::string_view text, std::string_view source = "label table");
    // One of the three, told by content: JSON if it starts with '{', else
    // ITK-SNAP if its first entry has a quoted name, else FreeSurfer.
    static LabelTable parse(std::string_view text, std::string_view source = "label table");
    // parse() of a file (at most 64 MiB); a ".json" name is read as JSON
    // whatever it holds.
    static LabelTable load(const std::filesystem::path& path);

    // kdskip's JSON (docs/labels.md), one label per line; parse_json reads it
    // back to the same table, colours and opacities exactly.
    std::string to_json() const;
    // to_json() to `path` (atomically; an existing file only with
    // `overwrite`); kdskip::Error when it cannot be written.
    void save_json(const std::filesystem::path& path, bool overwrite = false) const;

    const std::vector<Label>& labels() const { return labels_; }
    std::size_t size() const { return labels_.size(); }
    bool empty() const { return labels_.empty(); }
    // The entry of `id`, or nullptr.
    const Label* find(std::int64_t id) const;

    // Edits of one entry; Error(Argument) if the table has no `id`, or the
    // value is outside [0, 1].
    void set_visible(std::int64_t id, bool visible);
    void set_opacity(std::int64_t id, double opacity);
    void set_color(std::int64_t id, const std::array<double, 3>& color);
    // Every entry visible iff its id is one of `ids` (ids without an entry
    // are ignored).
    void show_only(const std::vector<std::int64_t>& ids);

    // The ids the transfer function shows: visible, with opacity > 0. Sorted.
    std::vector<std::int64_t> visible_ids() const;

    // This table plus default_label(id) for each id of `present` (the ids a
    // volume holds) that it lacks: an id the table does not know is drawn in
    // its default colour rather than silently hidden (show_only() hides it).
    LabelTable completed(const std::vector<std::int64_t>& present) const;

    // The table as a TransferFunction over the label values: for each shown
    // id (visible_ids(), or only those of them in `present` when given: a
    // FreeSurfer table has thousands of entries, a volume a few dozen), an
    // opacity spike (id - 0.5, 0), (id, opacity), (id + 0.5, 0) and a colour
    // point at id. So at every integer alpha() is the label's opacity (0 for
    // ids hidden or not in the table), color() its colour, exactly, and the
    // visible set is the open intervals (id - 0.5, id + 0.5): it holds no
    // other integer. Between integers, which nearest-voxel sampling never
    // looks up, opacity falls linearly to 0 half-way to the next integer and
    // colour blends towards the next shown id's. Named "labels: N of M
    // visible" (M: the ids considered). Its points are label ids: keep it
    // with TfRange auto or preset, never data.
    TransferFunction transfer_function(const std::vector<std::int64_t>* present = nullptr) const;

private:
    Label& entry(std::int64_t id, const char* what);
    std::vector<Label> labels_;  // sorted by id, ids distinct
};

// A value of a label volume and how many voxels hold it.
struct LabelCount {
    std::int64_t id = 0;
    std::int64_t voxels = 0;
};

// The distinct values of an integer volume with their voxel counts, sorted
// by id, on up to `threads` threads. Error(Unsupported) "labels need an
// integer volume (this one is float32)" for a float volume.
std::vector<LabelCount> label_counts(const Volume& volume, int threads);
// The ids of `counts`, in order.
std::vector<std::int64_t> label_ids(const std::vector<LabelCount>& counts);

}  // namespace kdskip
