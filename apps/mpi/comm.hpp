// SPDX-License-Identifier: Apache-2.0
#pragma once
// kdskip-mpi's communication: the ranks, agree() (every rank fails together
// or none does), byte transfers in pieces MPI's int counts can hold, gathers
// on rank 0 and the reductions the ranks share.
#include <mpi.h>

#include <array>
#include <cstddef>
#include <functional>
#include <vector>

namespace kdskip::mpi {

// This process's rank in MPI_COMM_WORLD and their number (set by main()).
inline int g_rank = 0, g_size = 1;

// Thrown when some rank failed: its message was printed by rank 0 already.
struct Failed {};

// Every rank runs `step`; then all agree whether one failed. If one did, the
// lowest such rank's message is printed once (by rank 0) and every rank
// throws Failed, so that all exit with status 2 together (no rank is left
// waiting in a collective for one that stopped).
void agree(const std::function<void()>& step);

// The ranks on this rank's node (they share its cores; collective).
int ranks_on_node();

// Sends / receives n bytes in pieces MPI's int counts can hold.
void send_bytes(const std::byte* data, std::size_t n, int to);
void recv_bytes(std::byte* data, std::size_t n, int from);

// Every rank's `value`, on rank 0 (empty-valued elsewhere).
template <class T>
std::vector<T> gather(T value, MPI_Datatype type) {
    std::vector<T> all(static_cast<std::size_t>(g_size));
    MPI_Gather(&value, 1, type, all.data(), 1, type, 0, MPI_COMM_WORLD);
    return all;
}

// The ranks' value ranges {lo, hi} reduced on every rank: the least lo, the
// greatest hi (lo > hi where every rank's is empty).
std::array<double, 2> global_range(std::array<double, 2> local);

}  // namespace kdskip::mpi
