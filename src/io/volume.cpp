// SPDX-License-Identifier: Apache-2.0
// Scalar type helpers, dims validation and the Volume container.
#include "kdskip/volume.hpp"

#include <cstring>
#include <string>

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

Volume::Volume(Dims dims, ScalarType type, std::vector<std::byte> voxels, std::array<double, 3> spacing)
    : dims_(dims), type_(type), spacing_(spacing) {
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
