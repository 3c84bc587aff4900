// SPDX-License-Identifier: Apache-2.0
#include "piece.hpp"

#include <sys/resource.h>
#include <time.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iostream>

#include "comm.hpp"
#include "tools/report.hpp"
#include "util/timer.hpp"

namespace kdskip::mpi {

Setup check_setup(const cli::InputOptions& in, std::optional<int> threads, int ranks_here, int repeat,
                  const std::string& alternate) {
    Setup s;
    s.threads = cli::resolve_threads(threads, ranks_here);
    s.tf = in.tf_input();
    s.rebuilds = cli::Rebuilds::parse(repeat, alternate);
    return s;
}

namespace {

// The voxels lo <= v < hi of `volume` as a volume of their own.
Volume crop(const Volume& volume, const Dims& lo, const Dims& hi) {
    const Dims n{hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
    const std::size_t w = scalar_size(volume.type());
    std::vector<std::byte> out(std::size_t(n[0] * n[1] * n[2]) * w);
    const Dims& d = volume.dims();
    std::byte* o = out.data();
    for (std::int64_t z = lo[2]; z < hi[2]; ++z)
        for (std::int64_t y = lo[1]; y < hi[1]; ++y) {
            const std::byte* row = volume.data() + std::size_t((z * d[1] + y) * d[0] + lo[0]) * w;
            std::memcpy(o, row, std::size_t(n[0]) * w);
            o += std::size_t(n[0]) * w;
        }
    return Volume(n, volume.type(), std::move(out), volume.spacing());
}

nlohmann::json bricks_json(const std::vector<Box>& owned, const std::vector<std::array<Dims, 2>>& voxels,
                           ScalarType type) {
    nlohmann::json out = nlohmann::json::array();
    for (std::size_t r = 0; r < owned.size(); ++r) {
        const auto& v = voxels[r];
        const std::int64_t count = (v[1][0] - v[0][0]) * (v[1][1] - v[0][1]) * (v[1][2] - v[0][2]);
        out.push_back({{report::field::rank, r},
                       {report::field::box, report::box_json(owned[r])},
                       {report::field::voxels_lo, v[0]},
                       {report::field::voxels_hi, v[1]},
                       {report::field::bytes, count * std::int64_t(scalar_size(type))}});
    }
    return out;
}

}  // namespace

Source open_source(const cli::InputOptions& in, Piece& piece) {
    Source s;
    agree([&] {
        s.file = locate_voxels(in.volume, in.source.options());
        if (s.file) {
            piece.dims = s.file->dims;
            piece.type = s.file->type;
            piece.spacing = s.file->spacing;
        } else if (g_rank == 0) {
            s.whole = in.load();
            piece.dims = s.whole.dims();
            piece.type = s.whole.type();
            piece.spacing = s.whole.spacing();
        }
    });
    if (!s.file) {  // rank 0 says what it loaded
        std::int64_t d[4] = {piece.dims[0], piece.dims[1], piece.dims[2], std::int64_t(piece.type)};
        MPI_Bcast(d, 4, MPI_INT64_T, 0, MPI_COMM_WORLD);
        MPI_Bcast(piece.spacing.data(), 3, MPI_DOUBLE, 0, MPI_COMM_WORLD);
        piece.dims = {d[0], d[1], d[2]};
        piece.type = ScalarType(d[3]);
        piece.scattered = true;
    }
    return s;
}

// Reads voxels [lo, hi) of every rank: each its own (positioned reads), or
// rank 0 sends each rank its box of the whole volume.
void read_piece(Source& s, Piece& piece, const std::vector<std::array<Dims, 2>>& boxes) {
    Stopwatch clock;
    piece.lo = boxes[std::size_t(g_rank)][0];
    piece.hi = boxes[std::size_t(g_rank)][1];
    if (s.file) {
        agree([&] {
            if (const char* fail = std::getenv("KDSKIP_MPI_TEST_FAIL_READ"); fail && std::atoi(fail) == g_rank)
                throw Error(s.file->data_file.string() + ": cannot read the brick (KDSKIP_MPI_TEST_FAIL_READ)");
            piece.voxels = read_voxel_box(*s.file, piece.lo, piece.hi);
        });
    } else {
        const std::size_t w = scalar_size(piece.type);
        auto bytes_of = [&](const std::array<Dims, 2>& b) {
            return std::size_t((b[1][0] - b[0][0]) * (b[1][1] - b[0][1]) * (b[1][2] - b[0][2])) * w;
        };
        if (g_rank == 0) {
            for (int r = 1; r < g_size; ++r) {
                const Volume part = crop(s.whole, boxes[std::size_t(r)][0], boxes[std::size_t(r)][1]);
                send_bytes(part.data(), part.byte_size(), r);
            }
            piece.voxels = crop(s.whole, piece.lo, piece.hi);
            s.whole = Volume();
        } else {
            const Dims n{piece.hi[0] - piece.lo[0], piece.hi[1] - piece.lo[1], piece.hi[2] - piece.lo[2]};
            std::vector<std::byte> data(bytes_of(boxes[std::size_t(g_rank)]));
            recv_bytes(data.data(), data.size(), 0);
            piece.voxels = Volume(n, piece.type, std::move(data), piece.spacing);
        }
    }
    piece.voxels.set_spacing(piece.spacing);
    piece.read_ms = clock.ms();
}

TransferFunction global_tf(const cli::TfInput& in, std::array<double, 2> all) {
    std::optional<std::array<double, 2>> values;
    if (all[0] <= all[1]) values = all;
    TransferFunction tf;
    agree([&] { tf = in.on(values, g_rank == 0); });
    return tf;
}

std::array<double, 2> local_range(const Volume& v) {
    const auto r = value_range(v);
    return r ? *r : std::array<double, 2>{INFINITY, -INFINITY};
}

double cpu_ms() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) * 1e3 + double(t.tv_nsec) * 1e-6;
}

RankCosts gather_costs(const Piece& piece) {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return {gather(piece.read_ms, MPI_DOUBLE), gather(std::int64_t(u.ru_maxrss) * 1024, MPI_INT64_T)};
}

nlohmann::json json_head(const Piece& piece, int threads, int repeat) {
    namespace field = report::field;
    nlohmann::json out;
    out[field::volume_dims] = piece.dims;
    out[field::type] = scalar_name(piece.type);
    out[field::ranks] = g_size;
    out[field::threads] = threads;
    out[field::repeat] = repeat;
    return out;
}

void print_json(nlohmann::json& out, const Bricks& bricks, const std::vector<std::array<Dims, 2>>& boxes,
                const Piece& piece, const RankCosts& costs, const std::string& alternate) {
    out[report::field::rank_read_ms] = costs.read_ms;
    out[report::field::rank_max_rss_bytes] = costs.max_rss_bytes;
    out[report::field::bricks] = bricks_json(bricks.boxes, boxes, piece.type);
    out[report::field::scattered] = piece.scattered;
    if (!alternate.empty()) out[report::field::alternate] = alternate;
    std::cout << report::dump(out) << '\n';
}

}  // namespace kdskip::mpi
