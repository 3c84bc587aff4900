#include "kdskip/tree.hpp"

#include <algorithm>

namespace kdskip {

Box box_intersection(const Box& a, const Box& b) {
    Box r;
    for (int i = 0; i < 3; ++i) {
        r.lo[i] = std::max(a.lo[i], b.lo[i]);
        r.hi[i] = std::min(a.hi[i], b.hi[i]);
    }
    return r.empty() ? kEmptyBox : r;
}

std::string_view mode_name(Mode m) { return m == Mode::Voxel ? "voxel" : "cell"; }

std::optional<Mode> parse_mode(std::string_view name) {
    if (name == "voxel") return Mode::Voxel;
    if (name == "cell") return Mode::Cell;
    return std::nullopt;
}

int split_axis(const Box& b) {
    std::int64_t x = b.extent(0), y = b.extent(1), z = b.extent(2);
    if (y > x && y > z) return 1;
    if (z > x && z > y) return 2;
    return 0;
}

std::int64_t Tree::leaf_volume() const {
    std::int64_t v = 0;
    for (const auto& b : leaves) v += b.volume();
    return v;
}

}  // namespace kdskip
