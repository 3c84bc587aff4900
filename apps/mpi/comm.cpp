// SPDX-License-Identifier: Apache-2.0
#include "comm.hpp"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "commands.hpp"

namespace kdskip::mpi {

void agree(const std::function<void()>& step) {
    std::string message;
    try {
        step();
    } catch (const std::exception& e) {
        message = e.what();
        if (message.empty()) message = "unknown error";
    }
    int mine = message.empty() ? g_size : g_rank, first = g_size;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (first == g_size) return;
    int failed = message.empty() ? 0 : 1, failures = 0;
    MPI_Allreduce(&failed, &failures, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    int length = int(message.size());
    MPI_Bcast(&length, 1, MPI_INT, first, MPI_COMM_WORLD);
    message.resize(std::size_t(length));
    MPI_Bcast(message.data(), length, MPI_CHAR, first, MPI_COMM_WORLD);
    if (g_rank == 0) {
        // (the rank only where some ranks failed and others did not)
        const std::string where = failures < g_size ? "rank " + std::to_string(first) + ": " : "";
        std::fprintf(stderr, "kdskip-mpi: error: %s\n", cli::one_line(where + message).c_str());
    }
    throw Failed{};
}

int ranks_on_node() {
    MPI_Comm node;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, g_rank, MPI_INFO_NULL, &node);
    int here = 1;
    MPI_Comm_size(node, &here);
    MPI_Comm_free(&node);
    return here;
}

namespace {
constexpr std::size_t kPiece = std::size_t(1) << 30;
}

void send_bytes(const std::byte* data, std::size_t n, int to) {
    for (std::size_t at = 0; at < n; at += kPiece)
        MPI_Send(data + at, int(std::min(kPiece, n - at)), MPI_BYTE, to, 7, MPI_COMM_WORLD);
}

void recv_bytes(std::byte* data, std::size_t n, int from) {
    for (std::size_t at = 0; at < n; at += kPiece)
        MPI_Recv(data + at, int(std::min(kPiece, n - at)), MPI_BYTE, from, 7, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
}

std::array<double, 2> global_range(std::array<double, 2> local) {
    double lo = local[0], hi = -local[1];  // (one MPI_MIN for both ends)
    MPI_Allreduce(MPI_IN_PLACE, &lo, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &hi, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
    return {lo, -hi};
}

}  // namespace kdskip::mpi
