// SPDX-License-Identifier: Apache-2.0
#pragma once
// Procedural volumes with known structure (Open VKL style), for the demo,
// tests and benchmarks: no files needed.
#include <cstdint>

#include "kdskip/volume.hpp"

namespace kdskip::procedural {

// A sparse uint8 volume: `blobs` soft spheres of random centre, radius and
// peak value on a zero background (plus faint noise below 8), like a CT
// angiogram. Deterministic for a seed.
Volume sparse_blobs(const Dims& dims, int blobs = 24, std::uint32_t seed = 1);

// Independent random voxels of any type: each voxel is, with probability
// `density`, a random value in [lo, hi], else `background`. Float types may
// get NaNs with probability `nan_rate`.
Volume random(const Dims& dims, ScalarType type, double density, double lo, double hi, double background,
              std::uint32_t seed, double nan_rate = 0.0);

// Trilinear resampling of a volume to new dims (same type), e.g. a real 256^3
// volume to a synthetic 1024^3 one for benchmarks. Inside the CLI's interrupt
// scope (src/util/interrupt.hpp) a SIGINT/SIGTERM ends it early, with an
// unfinished volume the caller discards.
Volume resample(const Volume& volume, const Dims& dims, int threads = 1);

}  // namespace kdskip::procedural
