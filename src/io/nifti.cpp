// SPDX-License-Identifier: Apache-2.0
// NIfTI-1 reader (https://nifti.nimh.nih.gov/nifti-1): single-file .nii and
// .nii.gz, either byte order, with scl_slope/scl_inter applied; of a 4-D or
// 5-D image (dim[4] time steps, dim[5] components) the one volume picked
// with --time / --channel, read alone.
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "io/detail.hpp"
#include "util/format.hpp"

namespace kdskip::io_detail {

namespace {

constexpr std::size_t kHeaderSize = 348;

// The 348-byte header, read field by field at its fixed offsets in the
// file's byte order (never by casting to a struct, which would depend on the
// host's order and padding).
struct HeaderView {
    const std::vector<std::byte>& bytes;
    bool little;

    std::uint32_t u32(std::size_t off) const {
        std::uint32_t v = 0;
        for (int i = 0; i < 4; ++i)
            v |= std::uint32_t(std::to_integer<unsigned>(bytes[off + (little ? i : 3 - i)])) << (8 * i);
        return v;
    }
    std::int16_t i16(std::size_t off) const {
        const unsigned lo = std::to_integer<unsigned>(bytes[off + (little ? 0 : 1)]);
        const unsigned hi = std::to_integer<unsigned>(bytes[off + (little ? 1 : 0)]);
        return static_cast<std::int16_t>(static_cast<std::uint16_t>(lo | (hi << 8)));
    }
    float f32(std::size_t off) const { return std::bit_cast<float>(u32(off)); }
};

std::optional<ScalarType> nifti_type(int code) {
    switch (code) {
        case 2: return ScalarType::UInt8;
        case 256: return ScalarType::Int8;
        case 4: return ScalarType::Int16;
        case 512: return ScalarType::UInt16;
        case 8: return ScalarType::Int32;
        case 16: return ScalarType::Float32;
        case 64: return ScalarType::Float64;
        default: return std::nullopt;
    }
}

const char* unsupported_type_name(int code) {
    switch (code) {
        case 1: return "binary";
        case 32: return "complex64";
        case 128: return "rgb24";
        case 768: return "uint32";
        case 1024: return "int64";
        case 1280: return "uint64";
        case 1536: return "float128";
        case 1792: return "complex128";
        case 2048: return "complex256";
        case 2304: return "rgba32";
        default: return "unknown";
    }
}

// The values the header means, raw * scl_slope + scl_inter, computed as
// nibabel computes them (img.dataobj, get_fdata: in double, the product and
// the sum each rounded), stored as float32 where that holds every raw value
// exactly and the scaled range fits (8- and 16-bit integers, float32 data):
// then the float32 nearest nibabel's value. int32 and float64 data, or a
// scaled range beyond float32, give float64: nibabel's values exactly.
template <class F, class T>
Volume scaled_volume(const Dims& dims, const std::byte* raw, std::size_t raw_bytes, double slope, double inter,
                     const std::array<double, 3>& spacing) {
    const std::size_t n = raw_bytes / sizeof(T);
    std::vector<std::byte> out(n * sizeof(F));
    for (std::size_t i = 0; i < n; ++i) {
        T v;
        std::memcpy(&v, raw + i * sizeof(T), sizeof(T));
        const double product = static_cast<double>(v) * slope;
        const F value = static_cast<F>(product + inter);
        std::memcpy(out.data() + i * sizeof(F), &value, sizeof(F));
    }
    return Volume(dims, scalar_type_of<F>(), std::move(out), spacing);
}

// Whether the scaled values of type T are stored as float32 (see above).
template <class T>
bool scales_to_float32(double slope, double inter) {
    bool narrow = std::is_same_v<T, float> || (std::is_integral_v<T> && sizeof(T) <= 2);
    if constexpr (std::is_integral_v<T>) {
        constexpr double kFloatMax = std::numeric_limits<float>::max();
        const double lo = static_cast<double>(std::numeric_limits<T>::min()) * slope + inter;
        const double hi = static_cast<double>(std::numeric_limits<T>::max()) * slope + inter;
        narrow = narrow && std::abs(lo) <= kFloatMax && std::abs(hi) <= kFloatMax;
    }
    return narrow;
}

std::size_t scaled_value_size(ScalarType type, double slope, double inter) {
    return dispatch_scalar(type, [&](auto t) { return scales_to_float32<decltype(t)>(slope, inter) ? 4u : 8u; });
}

Volume apply_scaling(const Dims& dims, ScalarType type, const std::byte* raw, std::size_t raw_bytes, double slope,
                     double inter, const std::array<double, 3>& spacing) {
    return dispatch_scalar(type, [&](auto t) {
        using T = decltype(t);
        return scales_to_float32<T>(slope, inter) ? scaled_volume<float, T>(dims, raw, raw_bytes, slope, inter, spacing)
                                                  : scaled_volume<double, T>(dims, raw, raw_bytes, slope, inter, spacing);
    });
}

}  // namespace

Volume load_nifti(const fs::path& path, const LoadOptions& options) {
    const std::string where = path.string();
    // .nii.gz holds the header inside the gzip stream too; tell by the magic
    // bytes, not the name (sizeof_hdr = 348 never starts with 1f 8b).
    const bool gzip = has_gzip_magic(path);
    const std::vector<std::byte> bytes =
        read_payload(path, where, Payload{.gzip = gzip, .exact = false, .check_end = false}, kHeaderSize, "the NIfTI-1 header");

    // sizeof_hdr is 348 in the file's byte order: that tells the order.
    HeaderView h{bytes, true};
    if (h.u32(0) != kHeaderSize) h.little = false;
    if (h.u32(0) != kHeaderSize) {
        const std::uint32_t le = HeaderView{bytes, true}.u32(0), be = HeaderView{bytes, false}.u32(0);
        if (le == 540 || be == 540) fail(where, "NIfTI-2 files are not supported (only NIfTI-1)", ErrorCode::Unsupported);
        fail(where, "bad NIfTI header: sizeof_hdr is " + std::to_string(le) + ", expected 348 (not a NIfTI-1 file?)");
    }
    const std::string_view magic(reinterpret_cast<const char*>(bytes.data()) + 344, 4);
    if (magic == std::string_view("ni1\0", 4))
        fail(where, "NIfTI-1 header/image pairs (.hdr/.img) are not supported; expected a single .nii file", ErrorCode::Unsupported);
    if (magic != std::string_view("n+1\0", 4))
        fail(where, "bad NIfTI magic " + quote(magic) + " (expected \"n+1\")");

    const int ndim = h.i16(40);
    if (ndim < 3 || ndim > 7)
        fail(where, "NIfTI dim[0] is " + std::to_string(ndim) + ": only 3-D to 5-D images are supported", ErrorCode::Unsupported);
    const Dims dims{h.i16(42), h.i16(44), h.i16(46)};
    // dim[4] is time, dim[5] the components of a vector (or other intent)
    // per voxel; x varies fastest, then y, z, t, c. dim[6] and dim[7] have
    // no meaning kdskip can pick from.
    std::int64_t extra[4] = {1, 1, 1, 1};  // dim[4..7]
    for (int i = 4; i <= ndim; ++i) {
        extra[i - 4] = h.i16(40 + 2 * i);
        if (extra[i - 4] < 1)
            fail(where, "bad NIfTI header: dim[" + std::to_string(i) + "] is " + std::to_string(extra[i - 4]) +
                            " for a " + std::to_string(ndim) + "-D image");
        if (i >= 6 && extra[i - 4] > 1)
            fail(where, "NIfTI dim[" + std::to_string(i) + "] is " + std::to_string(extra[i - 4]) +
                            ": only the dims x, y, z, t (dim[4]) and components (dim[5]) are supported",
                 ErrorCode::Unsupported);
    }
    const std::int64_t times = extra[0], components = extra[1];

    const int code = h.i16(70);
    const auto type = nifti_type(code);
    if (!type)
        fail(where, "unsupported NIfTI datatype " + std::to_string(code) + " (" + unsupported_type_name(code) +
                        "); supported: uint8, int8, int16, uint16, int32, float32, float64", ErrorCode::Unsupported);
    const int bitpix = h.i16(72);
    if (bitpix != static_cast<int>(8 * scalar_size(*type)))
        fail(where, "bad NIfTI header: bitpix " + std::to_string(bitpix) + " does not match datatype " +
                        std::string(scalar_name(*type)));

    const float vox_offset = h.f32(108);
    // Extensions may sit between the header and the data, but not a gigabyte.
    if (!(vox_offset >= kHeaderSize && vox_offset <= float(1 << 30)) || vox_offset != std::floor(vox_offset))
        fail(where, "bad NIfTI header: vox_offset " + format_number(vox_offset) + " (need a whole number >= 348)");

    std::array<double, 3> spacing{};
    for (int a = 0; a < 3; ++a) {
        const double v = std::abs(h.f32(80 + 4 * a));  // pixdim[1..3]
        spacing[a] = std::isfinite(v) && v > 0 ? v : 1.0;  // (a float: always within kMinSpacing..kMaxSpacing)
    }
    // One unit for all three axes (xyzt_units, bits 0-2): told, not converted.
    VolumeFileInfo info = space_info("NIfTI-1", dims, *type, spacing);
    switch (std::to_integer<int>(bytes[123]) & 7) {
        case 1: info.details.push_back("spacing in m"); break;
        case 2: info.details.push_back("spacing in mm"); break;
        case 3: info.details.push_back("spacing in \u00b5m"); break;
        default: break;  // unknown: the file does not say
    }
    if (times > 1) info.axes.insert(info.axes.begin(), FileAxis{AxisKind::Time, times});
    if (components > 1) info.axes.insert(info.axes.begin(), FileAxis{AxisKind::Channel, components});

    const float slope = h.f32(112), inter = h.f32(116);  // scl_slope, scl_inter
    // As NIfTI-1 and nibabel: a slope of 0 (or NaN, inf) means unscaled.
    const bool scaled = std::isfinite(slope) && slope != 0 && !(slope == 1 && inter == 0);
    if (scaled && !std::isfinite(inter))
        fail(where, "bad NIfTI header: scl_slope " + format_number(slope) + " with a non-finite scl_inter");
    if (scaled) {  // the stored voxels and their scaled values at once
        const std::uint64_t voxels = voxel_bytes(dims, *type, where) / scalar_size(*type);
        check_memory(static_cast<std::size_t>(voxels * (scalar_size(*type) + scaled_value_size(*type, slope, inter))),
                     options, where, describe(dims, *type) + " and its values scaled to float");
    }

    const Plane plane = pick_plane(where, info, options);
    // The picked volume alone, after the ones before it; the file must hold
    // all of them (and may hold more: extensions of old writers).
    const std::uint64_t volume = voxel_bytes(dims, *type, where);
    const auto volumes = static_cast<std::uint64_t>(times * components);
    const std::uint64_t before = static_cast<std::uint64_t>(plane.channel * times + plane.time) * volume;
    const Payload payload{.skip = static_cast<std::uint64_t>(vox_offset) + before, .gzip = gzip, .exact = false,
                          .whole = checked_sum(static_cast<std::uint64_t>(vox_offset),
                                               checked_product(volumes, volume, where, "the NIfTI data's size"), where,
                                               "the NIfTI data's size")};
    Volume stored = read_volume(path, where, payload, VoxelLayout{dims, *type, h.little, spacing}, options);
    if (!scaled) return stored;
    if (VoxelProbe* probe = voxel_probe()) {  // locate_voxels: the values are not the file's
        probe->scaled = true;
        return stored;
    }
    return apply_scaling(dims, *type, stored.data(), stored.byte_size(), slope, inter, spacing);
}

}  // namespace kdskip::io_detail
