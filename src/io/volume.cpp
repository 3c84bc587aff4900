// SPDX-License-Identifier: Apache-2.0
// Scalar type helpers, dims validation and the Volume container.
#include "kdskip/volume.hpp"

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>

#include "kdskip/threads.hpp"
#include "util/parallel.hpp"

namespace kdskip {

std::size_t scalar_size(ScalarType t) {
    return dispatch_scalar(t, [](auto v) { return sizeof(v); });
}

std::string_view scalar_name(ScalarType t) {
    switch (t) {
        case ScalarType::UInt8: return "uint8";
        case ScalarType::Int8: return "int8";
        case ScalarType::UInt16: return "uint16";
        case ScalarType::Int16: return "int16";
        case ScalarType::Int32: return "int32";
        case ScalarType::Float32: return "float32";
        case ScalarType::Float64: break;
    }
    return "float64";
}

// Only the seven canonical names (the Open SciVis file naming); format
// readers map their own aliases ("uchar", "short", ...) themselves.
std::optional<ScalarType> parse_scalar_type(std::string_view name) {
    for (ScalarType t : {ScalarType::UInt8, ScalarType::Int8, ScalarType::UInt16, ScalarType::Int16,
                         ScalarType::Int32, ScalarType::Float32, ScalarType::Float64})
        if (scalar_name(t) == name) return t;
    return std::nullopt;
}

namespace {
std::string dims_string(const Dims& d) {
    return std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]);
}
}  // namespace

void check_dims(const Dims& dims, std::string_view where) {
    const std::string prefix = where.empty() ? std::string() : std::string(where) + ": ";
    for (int a = 0; a < 3; ++a) {
        if (dims[a] < 1)
            throw Error(prefix + "dims " + dims_string(dims) + ": extent " + std::to_string(dims[a]) +
                        " on axis " + "xyz"[a] + " (each must be at least 1)");
        if (dims[a] > kMaxAxisExtent)
            throw Error(prefix + "dims " + dims_string(dims) + ": extent " + std::to_string(dims[a]) +
                        " on axis " + "xyz"[a] + " is too large (limit " + std::to_string(kMaxAxisExtent) + ")");
    }
    // Each extent is <= 2^30, so x*y <= 2^60 cannot overflow; the third factor
    // is checked by division so that x*y*z is never formed when too large.
    const std::int64_t xy = dims[0] * dims[1];
    if (xy > kMaxVoxels || xy > kMaxVoxels / dims[2])
        throw Error(prefix + "dims " + dims_string(dims) + " are too large (more than " +
                    std::to_string(kMaxVoxels) + " voxels)");
}

std::optional<std::string> spacing_problem(const std::array<double, 3>& spacing) {
    for (int a = 0; a < 3; ++a) {
        const double s = spacing[std::size_t(a)];
        if (s >= kMinSpacing && s <= kMaxSpacing) continue;  // false for NaN too
        char text[64];
        std::snprintf(text, sizeof text, "%g", s);
        char range[64];
        std::snprintf(range, sizeof range, "[%g, %g]", kMinSpacing, kMaxSpacing);
        return std::string("spacing ") + text + " on axis " + "xyz"[a] +
               (std::isfinite(s) && s > 0 ? std::string(" is outside the supported range ") + range
                                          : std::string(" is not a positive finite number"));
    }
    return std::nullopt;
}

void check_spacing(const std::array<double, 3>& spacing, std::string_view where) {
    if (const auto why = spacing_problem(spacing))
        throw Error(ErrorCode::Argument, (where.empty() ? std::string() : std::string(where) + ": ") + *why);
}

// The value range of a volume's voxels, scanned at most once while they stay
// as they are: the TF range, the renderers' tables and `kdskip info` all ask.
struct Volume::RangeMemo {
    std::mutex mutex;
    bool known = false;
    std::optional<std::array<double, 2>> range;
};

void Volume::forget_value_range() {
    if (!range_) return;
    const std::lock_guard lock(range_->mutex);
    range_->known = false;
}

Volume::Volume(Dims dims, ScalarType type, std::vector<std::byte> voxels, std::array<double, 3> spacing)
    : dims_(dims), type_(type), spacing_(spacing), range_(std::make_shared<RangeMemo>()) {
    check_dims(dims, "volume");
    if (voxels.size() != byte_size())
        throw Error("volume: " + std::to_string(voxels.size()) + " bytes given, expected " +
                    std::to_string(byte_size()) + " for " + dims_string(dims) + " " + std::string(scalar_name(type)));
    auto vector = std::make_shared<std::vector<std::byte>>(std::move(voxels));
    storage_ = std::shared_ptr<std::byte>(vector, vector->data());  // aliasing: owns the vector
    data_ = storage_.get();
}

Volume Volume::adopt(Dims dims, ScalarType type, std::shared_ptr<std::byte> voxels, std::array<double, 3> spacing) {
    check_dims(dims, "volume");
    if (!voxels) throw Error("volume: null voxels");
    Volume v;
    v.dims_ = dims;
    v.type_ = type;
    v.spacing_ = spacing;
    v.storage_ = std::move(voxels);
    v.data_ = v.storage_.get();
    v.range_ = std::make_shared<RangeMemo>();
    return v;
}

Volume Volume::view(const void* data, Dims dims, ScalarType type, std::array<double, 3> spacing,
                    std::shared_ptr<const void> owner) {
    check_dims(dims, "volume view");
    if (data == nullptr) throw Error("volume view: null data pointer");
    Volume v;
    v.dims_ = dims;
    v.type_ = type;
    v.spacing_ = spacing;
    v.owner_ = std::move(owner);
    v.data_ = static_cast<const std::byte*>(data);
    v.range_ = std::make_shared<RangeMemo>();
    return v;
}

Volume Volume::zeros(Dims dims, ScalarType type, std::array<double, 3> spacing) {
    check_dims(dims, "volume");
    const std::size_t bytes = static_cast<std::size_t>(dims[0] * dims[1] * dims[2]) * scalar_size(type);
    return Volume(dims, type, std::vector<std::byte>(bytes), spacing);
}

double Volume::value(std::int64_t x, std::int64_t y, std::int64_t z) const {
    if (empty()) throw Error("volume: value() on an empty volume");
    if (x < 0 || y < 0 || z < 0 || x >= dims_[0] || y >= dims_[1] || z >= dims_[2])
        throw Error("volume: voxel (" + std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(z) +
                    ") is outside dims " + dims_string(dims_));
    const std::int64_t index = x + dims_[0] * (y + dims_[1] * z);
    return dispatch_scalar(type_, [&](auto v) {
        // memcpy: a view need not be aligned for T.
        std::memcpy(&v, data_ + static_cast<std::size_t>(index) * sizeof(v), sizeof(v));
        return static_cast<double>(v);
    });
}

}  // namespace kdskip

namespace kdskip {

namespace {

std::optional<std::array<double, 2>> scan_value_range(const Volume& volume) {
    using Range = std::array<double, 2>;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    constexpr std::int64_t kChunk = std::int64_t{1} << 18;  // voxels per task
    const std::int64_t n = volume.voxel_count();
    const Range r = dispatch_scalar(volume.type(), [&](auto t) {
        using T = decltype(t);
        const T* p = volume.empty() ? nullptr : volume.as<T>();
        return par::parallel_reduce(
            std::int64_t{0}, (n + kChunk - 1) / kChunk, default_threads(), Range{kInf, -kInf},
            [&](std::int64_t c) {
                Range acc{kInf, -kInf};
                const std::int64_t end = std::min(n, (c + 1) * kChunk);
                for (std::int64_t i = c * kChunk; i < end; ++i) {
                    const double v = double(p[i]);
                    if (v < acc[0]) acc[0] = v;  // NaN compares false: ignored
                    if (v > acc[1]) acc[1] = v;
                }
                return acc;
            },
            [](const Range& a, const Range& b) { return Range{std::min(a[0], b[0]), std::max(a[1], b[1])}; });
    });
    if (!(r[0] <= r[1])) return std::nullopt;
    return r;
}

}  // namespace

std::optional<std::array<double, 2>> value_range(const Volume& volume) {
    if (!volume.range_) return scan_value_range(volume);
    Volume::RangeMemo& memo = *volume.range_;
    // Held during the scan: a second caller waits for it instead of scanning too.
    const std::lock_guard lock(memo.mutex);
    if (!memo.known) {
        memo.range = scan_value_range(volume);
        memo.known = true;
    }
    return memo.range;
}

}  // namespace kdskip
