// SPDX-License-Identifier: Apache-2.0
// The tf layer's text inputs, each given the same bytes. ParaView
// transfer-function JSON: a preset parses or is a kdskip::Error; one that
// parses has a sorted, disjoint visible set that agrees with alpha() at every
// breakpoint. Label tables (kdskip JSON, ITK-SNAP, FreeSurfer, told apart by
// content): a table parses or is a kdskip::Error; one that parses is sorted
// by unique id with values in range, and its transfer function shows
// exactly its visible ids, each at its opacity.
#include <cmath>
#include <cstdlib>
#include <string_view>

#include "kdskip/error.hpp"
#include "kdskip/labels.hpp"
#include "kdskip/transfer_function.hpp"

namespace {

void check_preset(std::string_view text) {
    kdskip::TransferFunction tf;
    try {
        tf = kdskip::TransferFunction::parse_paraview(text);
    } catch (const kdskip::Error&) {
        return;
    }
    const auto& visible = tf.visible();
    for (std::size_t i = 0; i < visible.size(); ++i) {
        if (!(visible[i].lo <= visible[i].hi)) std::abort();
        if (i > 0 && visible[i - 1].hi > visible[i].lo) std::abort();
    }
    for (double x : tf.breakpoints()) {
        if (!std::isfinite(x)) continue;
        if (tf.visible_at(x) != (tf.alpha(x) > 0)) std::abort();
    }
    (void)tf.visible_set_hash();
}

void check_label_table(std::string_view text) {
    kdskip::LabelTable table;
    try {
        table = kdskip::LabelTable::parse(text);
    } catch (const kdskip::Error&) {
        return;
    }
    const auto& labels = table.labels();
    for (std::size_t i = 0; i < labels.size(); ++i) {
        const kdskip::Label& l = labels[i];
        if (i > 0 && !(labels[i - 1].id < l.id)) std::abort();
        if (!(l.opacity >= 0 && l.opacity <= 1)) std::abort();
        for (double c : l.color)
            if (!(c >= 0 && c <= 1)) std::abort();
    }
    const kdskip::TransferFunction tf = table.transfer_function();
    if (tf.visible().size() != table.visible_ids().size()) std::abort();
    for (const kdskip::Label& l : labels) {
        const double alpha = l.visible ? l.opacity : 0;
        if (tf.alpha(double(l.id)) != alpha || tf.visible_at(double(l.id)) != (alpha > 0)) std::abort();
    }
    (void)table.to_json();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    check_preset(text);
    check_label_table(text);
    return 0;
}
