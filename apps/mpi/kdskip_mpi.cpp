// SPDX-License-Identifier: Apache-2.0
// kdskip-mpi: `kdskip build` and `kdskip render` over MPI, data-parallel
// (docs/distributed.md). Every process (rank) reads its own brick of the
// volume, builds its tree and renders its brick's samples of the whole
// volume's rays; rank 0 gathers the trees and composites the partial images
// sort-last in visibility order (binary swap for P a power of two, direct
// send otherwise), then prints and writes what `kdskip` would.
//
//   mpirun -n 4 kdskip-mpi render VOLUME --tf TF.json --out image.png
//   mpirun -n 4 kdskip-mpi build VOLUME --alpha-range 40:255 --json
//
// This file: the command line. comm.*: agree(), transfers and gathers;
// piece.*: the checks the commands share and a rank's brick of the volume;
// build.cpp and render.cpp: the two commands.
#include <mpi.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <string_view>

#include "comm.hpp"
#include "commands.hpp"
#include "piece.hpp"
#include "kdskip/version.hpp"

int main(int argc, char** argv) {
    MPI_Init(&argc, &argv);
    using namespace kdskip;
    MPI_Comm_rank(MPI_COMM_WORLD, &mpi::g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &mpi::g_size);
    CLI::App app{"kdskip-mpi: kdskip build and render over MPI, one brick of the volume per process "
                 "(mpirun -n P kdskip-mpi ...; docs/distributed.md)"};
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string("kdskip-mpi ") + kdskip::kVersion);
    cli::BuildOptions build;
    auto* b = app.add_subcommand("build", "local k-d trees per brick, gathered into one tree on rank 0");
    cli::add_input_options(b, build.input, true);
    cli::add_build_options(b, build);
    cli::RenderOptions render;
    auto* r = app.add_subcommand("render", "each rank renders its brick; sort-last compositing; rank 0 writes the PNG");
    cli::add_input_options(r, render.input, true);
    cli::add_render_options(r, render);
    cli::add_alternate_option(r, render.alternate,
                              "with --repeat: rebuild and render alternately under this alpha range and the TF (a TF "
                              "being dragged); the image written is the TF's");
    cli::refuse_empty_values(app);
    int status = 0;
    // Label volumes are not distributed: their table's TF needs the ids of
    // every brick (a collective before any renderer is made).
    for (int i = 1; i < argc; ++i)
        if (std::string_view(argv[i]).starts_with("--labels")) {
            if (mpi::g_rank == 0)
                std::fprintf(stderr, "kdskip-mpi: error: --labels: label volumes are not distributed yet; use kdskip "
                                     "build or kdskip render\n");
            MPI_Finalize();
            return 2;
        }
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) {  // --help, --version
            if (mpi::g_rank == 0) app.exit(e);
        } else {
            if (mpi::g_rank == 0) std::fprintf(stderr, "kdskip-mpi: error: %s\n", cli::one_line(e.what()).c_str());
            status = 2;
        }
        MPI_Finalize();
        return status;
    }
    try {
        status = b->parsed() ? mpi::run_build(build) : mpi::run_render(render);
    } catch (const mpi::Failed&) {
        status = 2;  // (rank 0 printed the error)
    } catch (const std::exception& e) {
        // On one rank only (the others may wait in a collective): nothing but
        // an abort ends them.
        std::fprintf(stderr, "kdskip-mpi: error: rank %d: %s\n", mpi::g_rank, cli::one_line(e.what()).c_str());
        MPI_Abort(MPI_COMM_WORLD, 2);
    }
    MPI_Finalize();
    return status;
}
