// SPDX-License-Identifier: Apache-2.0
#pragma once
// A 3-D scalar volume: dims (nx, ny, nz), x varying fastest, one of seven
// scalar types. A Volume either owns its voxels or views memory owned by
// someone else (a numpy array, a memory-mapped file), kept alive by `owner`.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "kdskip/error.hpp"

namespace kdskip {

enum class ScalarType : std::uint8_t { UInt8, Int8, UInt16, Int16, Int32, Float32, Float64 };

using Dims = std::array<std::int64_t, 3>;

std::size_t scalar_size(ScalarType t);
std::string_view scalar_name(ScalarType t);  // "uint8", "int16", "float32", ...
std::optional<ScalarType> parse_scalar_type(std::string_view name);

template <class T> constexpr ScalarType scalar_type_of();
template <> constexpr ScalarType scalar_type_of<std::uint8_t>() { return ScalarType::UInt8; }
template <> constexpr ScalarType scalar_type_of<std::int8_t>() { return ScalarType::Int8; }
template <> constexpr ScalarType scalar_type_of<std::uint16_t>() { return ScalarType::UInt16; }
template <> constexpr ScalarType scalar_type_of<std::int16_t>() { return ScalarType::Int16; }
template <> constexpr ScalarType scalar_type_of<std::int32_t>() { return ScalarType::Int32; }
template <> constexpr ScalarType scalar_type_of<float>() { return ScalarType::Float32; }
template <> constexpr ScalarType scalar_type_of<double>() { return ScalarType::Float64; }

// Calls f(T{}) with T the C++ type of `t`; the way to write code once for all
// scalar types.
template <class F>
decltype(auto) dispatch_scalar(ScalarType t, F&& f) {
    switch (t) {
        case ScalarType::UInt8: return f(std::uint8_t{});
        case ScalarType::Int8: return f(std::int8_t{});
        case ScalarType::UInt16: return f(std::uint16_t{});
        case ScalarType::Int16: return f(std::int16_t{});
        case ScalarType::Int32: return f(std::int32_t{});
        case ScalarType::Float32: return f(float{});
        case ScalarType::Float64: break;
    }
    return f(double{});
}

// Largest accepted extent per axis and voxel count: boxes use 32-bit
// coordinates, and anything beyond 2^36 voxels (64 G) is not a real volume
// on the machines we target but a corrupt header.
inline constexpr std::int64_t kMaxAxisExtent = (std::int64_t{1} << 30);
inline constexpr std::int64_t kMaxVoxels = (std::int64_t{1} << 36);

// Throws kdskip::Error if any extent is < 1 or the volume is absurdly large.
void check_dims(const Dims& dims, std::string_view where);

// The most channels of a multi-channel volume (fluorescence microscopy: 2 to
// 4), each a Volume of the same dims, type and spacing with its own TF
// (load_channels and check_channels, kdskip/io.hpp).
inline constexpr int kMaxChannels = 4;

// Voxel spacings accepted by the readers and the renderer: each finite and in
// [kMinSpacing, kMaxSpacing]. Far beyond any physical scale, yet narrow
// enough that extents (up to 2^30 spacings), their squares and the
// renderer's arithmetic stay finite and normal (1e308 overflowed to an empty
// image).
inline constexpr double kMinSpacing = 1e-100;
inline constexpr double kMaxSpacing = 1e100;
// What is wrong with `spacing` ("spacing 1e+308 on axis x is outside ..."),
// or nullopt if it is usable.
std::optional<std::string> spacing_problem(const std::array<double, 3>& spacing);
// Throws kdskip::Error ("where: " + spacing_problem) if it is not usable.
void check_spacing(const std::array<double, 3>& spacing, std::string_view where);

class Volume {
public:
    Volume() = default;
    // Takes ownership of `voxels` (size must be dims product * scalar size).
    Volume(Dims dims, ScalarType type, std::vector<std::byte> voxels,
           std::array<double, 3> spacing = {1.0, 1.0, 1.0});
    // Takes shared ownership of writable voxels that are not a vector (a
    // private memory map of a file, an anonymous mapping): `voxels` points at
    // byte_size() bytes and its deleter releases them.
    static Volume adopt(Dims dims, ScalarType type, std::shared_ptr<std::byte> voxels,
                        std::array<double, 3> spacing = {1.0, 1.0, 1.0});
    // Views `data` without copying; `owner` keeps that memory alive.
    static Volume view(const void* data, Dims dims, ScalarType type,
                       std::array<double, 3> spacing = {1.0, 1.0, 1.0},
                       std::shared_ptr<const void> owner = nullptr);
    // A zero-filled volume of the given dims and type.
    static Volume zeros(Dims dims, ScalarType type, std::array<double, 3> spacing = {1.0, 1.0, 1.0});

    const Dims& dims() const { return dims_; }
    ScalarType type() const { return type_; }
    const std::array<double, 3>& spacing() const { return spacing_; }
    void set_spacing(const std::array<double, 3>& s) { spacing_ = s; }
    std::int64_t voxel_count() const { return dims_[0] * dims_[1] * dims_[2]; }
    std::size_t byte_size() const { return static_cast<std::size_t>(voxel_count()) * scalar_size(type_); }
    const std::byte* data() const { return data_; }
    bool empty() const { return data_ == nullptr; }

    template <class T>
    const T* as() const {
        if (scalar_type_of<T>() != type_) throw Error("volume accessed with the wrong scalar type");
        return reinterpret_cast<const T*>(data_);
    }
    // Writable access, only for volumes that own their voxels. It forgets
    // the value range value_range() remembers: write through the pointer
    // before the range is asked for again.
    template <class T>
    T* mutable_as() {
        if (scalar_type_of<T>() != type_ || !storage_) throw Error("volume is not writable as this type");
        forget_value_range();
        return reinterpret_cast<T*>(storage_.get());
    }

    // Value of voxel (x, y, z) converted to double, for tests and tools.
    double value(std::int64_t x, std::int64_t y, std::int64_t z) const;

private:
    friend std::optional<std::array<double, 2>> value_range(const Volume& volume);
    struct RangeMemo;  // the value range, once scanned (volume.cpp)
    void forget_value_range();

    Dims dims_{0, 0, 0};
    ScalarType type_ = ScalarType::UInt8;
    std::array<double, 3> spacing_{1.0, 1.0, 1.0};
    std::shared_ptr<std::byte> storage_;  // owned voxels (a vector's or a mapping's); null for a view
    std::shared_ptr<const void> owner_;
    const std::byte* data_ = nullptr;
    // Shared by the copies of a volume, which share its voxels.
    std::shared_ptr<RangeMemo> range_;  // null for an empty volume
};

// The smallest and largest voxel value, NaN ignored; nullopt when every
// voxel is NaN. One parallel pass over the voxels the first time it is asked
// of a volume (or its copies); remembered until mutable_as().
std::optional<std::array<double, 2>> value_range(const Volume& volume);

}  // namespace kdskip
