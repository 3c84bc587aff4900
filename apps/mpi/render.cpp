// SPDX-License-Identifier: Apache-2.0
// kdskip-mpi render: every rank renders its brick's samples of the whole
// volume's rays (the frames of --repeat / --alternate: cli::Rebuilds); the
// partial images are composited sort-last in visibility order (binary swap
// for P a power of two, direct send otherwise) and rank 0 writes the PNG.
#include <algorithm>
#include <cstdio>
#include <memory>

#include "comm.hpp"
#include "composite.hpp"
#include "piece.hpp"
#include "kdskip/front.hpp"
#include "tools/png.hpp"
#include "tools/report.hpp"
#include "util/timer.hpp"

namespace kdskip::mpi {

namespace {

// The renderer of a rank's brick (the front's, on the CPU: bricks render
// their owned samples into premultiplied floats there).
std::unique_ptr<VolumeRenderer> make_brick_renderer(const Volume& voxels, Skip skip, int threads,
                                                    const std::string& builder, const TreeParams& tree) {
    RendererConfig config;
    config.skip = skip;
    config.threads = threads;
    config.builder = builder;
    config.tree = tree;
    return make_renderer(voxels, config);
}

// MPI_Exscan's operator on opacities (inout = in over inout, in in front).
void alpha_over(void* in, void* inout, int* len, MPI_Datatype*) {
    const float* a = static_cast<const float*>(in);
    float* b = static_cast<float*>(inout);
    for (int i = 0; i < *len; ++i) b[i] = mpi::alpha_over(a[i], b[i]);
}

struct Composited {
    double exscan_ms = 0, rerender_ms = 0, swap_ms = 0, gather_ms = 0;
    std::int64_t rerendered = 0;  // pixels rendered again from their front opacity
    const char* method = "";
};

// The pixels [lo, hi) a rank composites of every rank's partial image,
// front to back (vis: the ranks in visibility order, `position` this one's):
// binary swap for a power of two of ranks, direct send otherwise. `rgba`,
// this rank's partial image, is used up.
struct Strip {
    int lo = 0, hi = 0;
    std::vector<float> rgba;
};
Strip composite(std::vector<float>& rgba, std::size_t pixels, int position, bool power_of_two, MPI_Comm vis) {
    Strip mine;
    int lo = 0, hi = int(pixels);
    if (g_size == 1) {
        mine.rgba = std::move(rgba);
    } else if (power_of_two) {  // binary swap: halve the pixels each round
        std::vector<float> recv;
        for (int bit = 1; bit < g_size; bit <<= 1) {
            const int partner = position ^ bit, mid = lo + (hi - lo) / 2;
            const bool keep_low = (position & bit) == 0;
            const int keep_lo = keep_low ? lo : mid, keep_hi = keep_low ? mid : hi;
            const int send_lo = keep_low ? mid : lo, send_hi = keep_low ? hi : mid;
            recv.resize(std::size_t(keep_hi - keep_lo) * 4);
            MPI_Sendrecv(rgba.data() + std::size_t(send_lo) * 4, (send_hi - send_lo) * 4, MPI_FLOAT, partner, 3,
                         recv.data(), (keep_hi - keep_lo) * 4, MPI_FLOAT, partner, 3, vis, MPI_STATUS_IGNORE);
            float* own = rgba.data() + std::size_t(keep_lo) * 4;
            if (partner < position) under(own, recv.data(), std::size_t(keep_hi - keep_lo));
            else over(own, recv.data(), std::size_t(keep_hi - keep_lo));
            lo = keep_lo;
            hi = keep_hi;
        }
        mine.rgba.assign(rgba.begin() + std::ptrdiff_t(lo) * 4, rgba.begin() + std::ptrdiff_t(hi) * 4);
    } else {  // direct send: rank i composites the i-th strip of pixels
        const std::size_t ranks = static_cast<std::size_t>(g_size);
        std::vector<int> counts(ranks), displs(ranks), rcounts(ranks),
            rdispls(ranks);
        auto strip = [&](int i) { return int(std::int64_t(pixels) * i / g_size); };
        lo = strip(position);
        hi = strip(position + 1);
        for (int i = 0; i < g_size; ++i) {
            counts[std::size_t(i)] = (strip(i + 1) - strip(i)) * 4;
            displs[std::size_t(i)] = strip(i) * 4;
            rcounts[std::size_t(i)] = (hi - lo) * 4;
            rdispls[std::size_t(i)] = i * (hi - lo) * 4;
        }
        std::vector<float> recv(std::size_t(g_size) * std::size_t(hi - lo) * 4);
        MPI_Alltoallv(rgba.data(), counts.data(), displs.data(), MPI_FLOAT, recv.data(), rcounts.data(),
                      rdispls.data(), MPI_FLOAT, vis);
        mine.rgba.assign(recv.begin(), recv.begin() + std::ptrdiff_t(hi - lo) * 4);
        for (int i = 1; i < g_size; ++i)
            over(mine.rgba.data(), recv.data() + std::size_t(i) * std::size_t(hi - lo) * 4, std::size_t(hi - lo));
    }
    mine.lo = lo;
    mine.hi = hi;
    return mine;
}

}  // namespace

int run_render(const cli::RenderOptions& o) {
    kdskip::RenderOptions ro;
    Camera camera;
    Skip skip = kDefaultSkip;
    Setup setup;
    const int ranks_here = ranks_on_node();
    agree([&] {
        const cli::RenderSetup render = cli::render_setup(o);
        camera = render.camera;
        ro = render.options;
        skip = render.skip;
        if (o.draw_boxes) throw Error("kdskip-mpi render does not take --draw-boxes");
        if (g_rank == 0) cli::check_png_out(o.out, o.force);
        setup = check_setup(o.input, o.threads, ranks_here, o.repeat, o.alternate);
    });
    const int threads = setup.threads;
    Piece piece;
    Source source = open_source(o.input, piece);
    // Bricks of cells between voxel centres; a rank reads its cells' corners
    // and the ghosts around them: one voxel below, two above (Brick).
    const Dims grid{piece.dims[0] - 1, piece.dims[1] - 1, piece.dims[2] - 1};
    Bricks bricks;
    agree([&] {
        if (grid[0] < 1 || grid[1] < 1 || grid[2] < 1) throw Error("rendering needs at least 2 voxels on every axis");
        bricks = bisect(grid, g_size);
    });
    std::vector<std::array<Dims, 2>> boxes;
    for (const Box& b : bricks.boxes) {
        std::array<Dims, 2> v;
        for (std::size_t a = 0; a < 3; ++a) {
            v[0][a] = std::max<std::int64_t>(b.lo[a] - 1, 0);
            v[1][a] = std::min<std::int64_t>(b.hi[a] + 2, piece.dims[a]);
        }
        boxes.push_back(v);
    }
    read_piece(source, piece, boxes);
    Brick brick;
    brick.global_dims = piece.dims;
    brick.origin = piece.lo;
    for (std::size_t a = 0; a < 3; ++a) {
        brick.own_lo[a] = bricks.boxes[std::size_t(g_rank)].lo[a];
        brick.own_hi[a] = bricks.boxes[std::size_t(g_rank)].hi[a];
    }

    std::unique_ptr<VolumeRenderer> renderer;
    agree([&] { renderer = make_brick_renderer(piece.voxels, skip, threads, o.builder, o.tree); });
    const std::array<double, 2> values = global_range(renderer->value_range());
    const TransferFunction tf = global_tf(setup.tf, values);
    renderer->set_value_range(values[0], values[1]);  // the TF tables span the whole volume's values

    // Visibility order from the eye's side of every bisection plane.
    const CameraFrame frame = camera_frame(camera, piece.dims, piece.spacing, ro.width, ro.height);
    std::array<double, 3> eye, dir;
    for (std::size_t a = 0; a < 3; ++a) {
        eye[a] = frame.eye[a] / piece.spacing[a];
        dir[a] = frame.forward[a];
    }
    const std::vector<int> order = visibility_order(bricks, eye, dir, camera.ortho);
    int position = 0;
    for (int i = 0; i < g_size; ++i)
        if (order[std::size_t(i)] == g_rank) position = i;
    MPI_Comm vis;  // ranks front to back
    MPI_Comm_split(MPI_COMM_WORLD, 0, position, &vis);
    MPI_Op alpha_op;
    MPI_Op_create(&alpha_over, 0, &alpha_op);

    const std::size_t pixels = std::size_t(ro.width) * std::size_t(ro.height);
    const bool power_of_two = (g_size & (g_size - 1)) == 0;
    std::vector<double> render_ms, composite_ms, build_ms, wait_ms, render_cpu_ms, composite_cpu_ms;
    std::vector<float> image(g_rank == 0 ? pixels * 4 : 0);
    RenderStats stats, stats2;
    Composited comp;
    comp.method = g_size == 1 ? "none" : power_of_two ? "binary-swap" : "direct-send";

    auto one_frame = [&](const TransferFunction& frame_tf, bool timed) {
        agree([&] {
            renderer->set_transfer_function(frame_tf);
        });
        if (timed) build_ms.push_back(renderer->build_ms());
        MPI_Barrier(MPI_COMM_WORLD);
        // 1. Every brick from opacity 0.
        Stopwatch clock;
        const double cpu_start = cpu_ms();
        PartialImage part;
        agree([&] { part = renderer->render_brick(camera, ro, brick, nullptr, &stats); });
        double rendered = clock.ms();
        double rendered_cpu = cpu_ms() - cpu_start;
        // (waiting for the slowest rank is timed apart from compositing)
        Stopwatch wait_clock;
        MPI_Barrier(MPI_COMM_WORLD);
        double waited = wait_clock.ms();
        // 2. The opacity in front of every pixel (an exclusive scan in
        // visibility order); where the ray turns opaque inside this brick
        // behind others, its samples again from that opacity, so that it
        // stops where the single-process ray stops; behind an opaque front,
        // nothing.
        double composite_cpu = cpu_ms();
        Stopwatch scan_clock;
        std::vector<float> alpha(pixels), front(pixels, 0.0f);
        for (std::size_t i = 0; i < pixels; ++i) alpha[i] = part.rgba[i * 4 + 3];
        MPI_Exscan(alpha.data(), front.data(), int(pixels), MPI_FLOAT, alpha_op, vis);
        if (position == 0) std::fill(front.begin(), front.end(), 0.0f);
        comp.exscan_ms = scan_clock.ms();
        composite_cpu = cpu_ms() - composite_cpu;
        const double again_cpu = cpu_ms();
        Stopwatch again;
        std::int64_t redo = 0;
        const std::vector<float> start = plan_rerender(part.rgba, front, redo);
        // (every rank agrees, whether or not it renders again: one may fail)
        PartialImage fix;
        stats2 = RenderStats{};
        agree([&] {
            if (redo > 0) fix = renderer->render_brick(camera, ro, brick, start.data(), &stats2);
        });
        if (redo > 0) apply_rerender(part.rgba, fix.rgba, start);
        comp.rerender_ms = again.ms();
        rendered_cpu += cpu_ms() - again_cpu;
        wait_clock = Stopwatch();
        MPI_Barrier(MPI_COMM_WORLD);
        waited += wait_clock.ms();
        comp.rerendered = redo;
        rendered += comp.rerender_ms;
        // 3. Sort-last compositing of the partial images, front to back.
        const double swap_cpu = cpu_ms();
        Stopwatch swap_clock;
        Strip mine = composite(part.rgba, pixels, position, power_of_two, vis);
        const int lo = mine.lo, hi = mine.hi;
        comp.swap_ms = swap_clock.ms();
        // 4. Rank 0 gathers the composited pixels.
        Stopwatch gather_clock;
        int range[2] = {lo, hi};
        std::vector<int> ranges(std::size_t(g_size) * 2);
        MPI_Gather(range, 2, MPI_INT, ranges.data(), 2, MPI_INT, 0, vis);
        std::vector<int> counts(static_cast<std::size_t>(g_size)), displs(counts.size());
        for (int i = 0; i < g_size; ++i) {
            counts[std::size_t(i)] = (ranges[std::size_t(i) * 2 + 1] - ranges[std::size_t(i) * 2]) * 4;
            displs[std::size_t(i)] = ranges[std::size_t(i) * 2] * 4;
        }
        // (vis's rank 0 is the front brick; the image goes to world rank 0)
        std::vector<float> full(position == 0 ? pixels * 4 : 0);
        MPI_Gatherv(mine.rgba.data(), (hi - lo) * 4, MPI_FLOAT, full.data(), counts.data(), displs.data(), MPI_FLOAT,
                    0, vis);
        const int front_rank = order[0];
        if (front_rank == 0) {
            if (g_rank == 0) image = std::move(full);
        } else if (g_rank == front_rank) {
            MPI_Send(full.data(), int(pixels * 4), MPI_FLOAT, 0, 5, MPI_COMM_WORLD);
        } else if (g_rank == 0) {
            MPI_Recv(image.data(), int(pixels * 4), MPI_FLOAT, front_rank, 5, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        }
        comp.gather_ms = gather_clock.ms();
        composite_cpu += cpu_ms() - swap_cpu;
        if (timed) {
            render_ms.push_back(rendered);
            composite_ms.push_back(comp.exscan_ms + comp.swap_ms + comp.gather_ms);
            wait_ms.push_back(waited);
            render_cpu_ms.push_back(rendered_cpu);
            composite_cpu_ms.push_back(composite_cpu);
        }
    };
    setup.rebuilds.run(tf, one_frame);  // (with --alternate, the image written is the TF's)

    const double render_median = report::median(render_ms), composite_median = report::median(composite_ms);
    const std::vector<double> rank_render = gather(render_median, MPI_DOUBLE),
                              rank_composite = gather(composite_median, MPI_DOUBLE),
                              rank_build = gather(report::median(build_ms), MPI_DOUBLE),
                              rank_prepare = gather(renderer->prepare_ms(), MPI_DOUBLE),
                              rank_exscan = gather(comp.exscan_ms, MPI_DOUBLE),
                              rank_rerender = gather(comp.rerender_ms, MPI_DOUBLE),
                              rank_wait = gather(report::median(wait_ms), MPI_DOUBLE),
                              rank_swap = gather(comp.swap_ms, MPI_DOUBLE),
                              rank_gather = gather(comp.gather_ms, MPI_DOUBLE),
                              rank_render_cpu = gather(report::median(render_cpu_ms), MPI_DOUBLE),
                              rank_composite_cpu = gather(report::median(composite_cpu_ms), MPI_DOUBLE);
    const std::vector<std::int64_t> rank_samples = gather(stats.samples + stats2.samples, MPI_INT64_T),
                                    rank_rerendered = gather(comp.rerendered, MPI_INT64_T);
    const RankCosts costs = gather_costs(piece);
    MPI_Op_free(&alpha_op);
    MPI_Comm_free(&vis);
    if (g_rank != 0) return 0;

    PartialImage result;
    result.width = ro.width;
    result.height = ro.height;
    result.rgba = std::move(image);
    const Image png_image = to_image(result, ro.transparent);
    png::write_png(o.out, png_image.width, png_image.height, png_image.rgba.data(), o.force);
    const double slowest_render = *std::max_element(rank_render.begin(), rank_render.end());
    const double slowest_composite = *std::max_element(rank_composite.begin(), rank_composite.end());
    if (!o.json) {
        std::printf("%s: %dx%d, %d ranks, skip %s, %s compositing\n", o.out.c_str(), ro.width, ro.height, g_size,
                    std::string(skip_name(skip)).c_str(), comp.method);
        std::printf("render %.2f ms (slowest rank), compositing %.2f ms (slowest rank), %s%d\n", slowest_render,
                    slowest_composite, o.repeat > 1 ? "median of " : "frames: ", o.repeat);
        return 0;
    }
    namespace field = report::field;
    nlohmann::json out = json_head(piece, threads, o.repeat);
    out[field::compositing] = comp.method;
    out[field::skip] = skip_name(skip);
    out[field::width] = ro.width;
    out[field::height] = ro.height;
    out[field::out] = o.out;
    out[field::render_ms] = slowest_render;
    out[field::composite_ms] = slowest_composite;
    out[field::rank_render_ms] = rank_render;
    out[field::rank_composite_ms] = rank_composite;
    out[field::rank_exscan_ms] = rank_exscan;
    out[field::rank_rerender_ms] = rank_rerender;
    out[field::rank_wait_ms] = rank_wait;
    out[field::rank_render_cpu_ms] = rank_render_cpu;
    out[field::rank_composite_cpu_ms] = rank_composite_cpu;
    out[field::rank_swap_ms] = rank_swap;
    out[field::rank_gather_ms] = rank_gather;
    out[field::rank_rerendered_pixels] = rank_rerendered;
    out[field::rank_build_ms] = rank_build;
    out[field::rank_prepare_ms] = rank_prepare;
    out[field::rank_samples] = rank_samples;
    out[field::visibility_order] = order;
    print_json(out, bricks, boxes, piece, costs, o.alternate);
    return 0;
}

}  // namespace kdskip::mpi
