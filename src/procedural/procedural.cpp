// SPDX-License-Identifier: Apache-2.0
#include "kdskip/procedural.hpp"

#include <cmath>
#include <random>

#include "kdskip/threads.hpp"
#include "util/interrupt.hpp"
#include "util/parallel.hpp"

namespace kdskip::procedural {

Volume sparse_blobs(const Dims& dims, int blobs, std::uint32_t seed) {
    check_dims(dims, "procedural volume");
    Volume vol = Volume::zeros(dims, ScalarType::UInt8);
    std::uint8_t* v = vol.mutable_as<std::uint8_t>();
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double size = double(std::min({dims[0], dims[1], dims[2]}));
    struct Blob {
        double c[3], r, peak;
    };
    std::vector<Blob> list;
    for (int i = 0; i < blobs; ++i) {
        Blob b;
        for (int a = 0; a < 3; ++a) b.c[a] = (0.1 + 0.8 * unit(rng)) * double(dims[a]);
        b.r = size * (0.02 + 0.08 * unit(rng));
        b.peak = 64 + 191 * unit(rng);
        list.push_back(b);
    }
    for (std::int64_t z = 0; z < dims[2]; ++z)
        for (std::int64_t y = 0; y < dims[1]; ++y)
            for (std::int64_t x = 0; x < dims[0]; ++x) {
                double value = 0;
                for (const Blob& b : list) {
                    double dx = double(x) - b.c[0], dy = double(y) - b.c[1], dz = double(z) - b.c[2];
                    double d2 = (dx * dx + dy * dy + dz * dz) / (b.r * b.r);
                    if (d2 < 1) value = std::max(value, b.peak * (1 - d2));
                }
                // Faint noise on the background, invisible under usual TFs.
                std::uint32_t h = std::uint32_t(x * 73856093u) ^ std::uint32_t(y * 19349663u) ^ std::uint32_t(z * 83492791u);
                if (value < 1) value = double(h % 8);
                v[(z * dims[1] + y) * dims[0] + x] = static_cast<std::uint8_t>(std::lround(std::min(value, 255.0)));
            }
    return vol;
}

Volume random(const Dims& dims, ScalarType type, double density, double lo, double hi, double background,
              std::uint32_t seed, double nan_rate) {
    check_dims(dims, "procedural volume");
    Volume vol = Volume::zeros(dims, type);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    dispatch_scalar(type, [&](auto t) {
        using T = decltype(t);
        T* v = vol.mutable_as<T>();
        for (std::int64_t i = 0; i < vol.voxel_count(); ++i) {
            double value = background;
            if (unit(rng) < density) value = lo + (hi - lo) * unit(rng);
            if constexpr (std::is_floating_point_v<T>) {
                if (nan_rate > 0 && unit(rng) < nan_rate) value = std::nan("");
                v[i] = static_cast<T>(value);
            } else {
                v[i] = static_cast<T>(std::llround(value));
            }
        }
    });
    return vol;
}

Volume resample(const Volume& src, const Dims& dims, int threads) {
    check_threads(threads);
    check_dims(dims, "resampled volume");
    Volume out = Volume::zeros(dims, src.type(), src.spacing());
    const Dims& s = src.dims();
    std::array<double, 3> scale;
    for (int a = 0; a < 3; ++a) scale[a] = dims[a] > 1 ? double(s[a] - 1) / double(dims[a] - 1) : 0.0;
    dispatch_scalar(src.type(), [&](auto t) {
        using T = decltype(t);
        const T* in = src.as<T>();
        T* o = out.mutable_as<T>();
        auto at = [&](std::int64_t x, std::int64_t y, std::int64_t z) { return double(in[(z * s[1] + y) * s[0] + x]); };
        par::parallel_for(0, dims[2], threads, [&](std::int64_t z) {
            if (interrupt::pending()) return;  // the caller's interrupt::Scope: it checks and discards the volume
            double fz = double(z) * scale[2];
            std::int64_t z0 = std::min<std::int64_t>(std::int64_t(fz), s[2] - 1), z1 = std::min<std::int64_t>(z0 + 1, s[2] - 1);
            double wz = fz - double(z0);
            for (std::int64_t y = 0; y < dims[1]; ++y) {
                double fy = double(y) * scale[1];
                std::int64_t y0 = std::min<std::int64_t>(std::int64_t(fy), s[1] - 1), y1 = std::min<std::int64_t>(y0 + 1, s[1] - 1);
                double wy = fy - double(y0);
                for (std::int64_t x = 0; x < dims[0]; ++x) {
                    double fx = double(x) * scale[0];
                    std::int64_t x0 = std::min<std::int64_t>(std::int64_t(fx), s[0] - 1), x1 = std::min<std::int64_t>(x0 + 1, s[0] - 1);
                    double wx = fx - double(x0);
                    double c00 = at(x0, y0, z0) * (1 - wx) + at(x1, y0, z0) * wx;
                    double c10 = at(x0, y1, z0) * (1 - wx) + at(x1, y1, z0) * wx;
                    double c01 = at(x0, y0, z1) * (1 - wx) + at(x1, y0, z1) * wx;
                    double c11 = at(x0, y1, z1) * (1 - wx) + at(x1, y1, z1) * wx;
                    double c = (c00 * (1 - wy) + c10 * wy) * (1 - wz) + (c01 * (1 - wy) + c11 * wy) * wz;
                    if constexpr (std::is_integral_v<T>)
                        o[(z * dims[1] + y) * dims[0] + x] = static_cast<T>(std::llround(c));
                    else
                        o[(z * dims[1] + y) * dims[0] + x] = static_cast<T>(c);
                }
            }
        });
    });
    return out;
}

}  // namespace kdskip::procedural
