// SPDX-License-Identifier: Apache-2.0
// kdskip from the outside: load a volume (or make a procedural one), build the
// k-d tree of its visible cells under a transfer function, and walk one ray
// through the tree, front to back, listing the leaves it meets with the
// parametric interval it spends in each: what a renderer does per ray to
// skip the empty space in between.
//
//   walk_ray                          a procedural 64^3 volume, alpha range 40:255
//   walk_ray VOLUME [LO:HI]           any volume kdskip reads, opacity 1 on [LO, HI]
#include <kdskip/builder.hpp>
#include <kdskip/io.hpp>
#include <kdskip/procedural.hpp>
#include <kdskip/transfer_function.hpp>
#include <kdskip/traversal.hpp>
#include <kdskip/tree.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

namespace {

// The leaves the ray meets, front to back, with the parameter interval the
// ray spends in each: kdskip's public traversal (allocation-free, a fixed
// stack; the same walk a GPU shader does).
std::vector<kdskip::LeafInterval> leaves_along(const kdskip::Tree& tree, const kdskip::TraversalRay& ray) {
    std::vector<kdskip::LeafInterval> out;
    kdskip::LeafIterator it(tree.nodes.data(), static_cast<std::int32_t>(tree.nodes.size()), tree.grid_dims, ray);
    kdskip::LeafInterval leaf;
    while (it.next(leaf)) out.push_back(leaf);
    return out;
}

std::string box_text(const kdskip::Box& b) {
    char s[96];
    std::snprintf(s, sizeof s, "[%d,%d,%d)-[%d,%d,%d)", b.lo[0], b.lo[1], b.lo[2], b.hi[0], b.hi[1], b.hi[2]);
    return s;
}

int run(int argc, char** argv) {
    kdskip::Volume volume;
    double lo = 40, hi = 255;
    if (argc > 3) throw kdskip::Error("usage: walk_ray [VOLUME [LO:HI]]");
    if (argc > 1) {
        volume = kdskip::load_volume(argv[1]);
        if (argc > 2 && std::sscanf(argv[2], "%lf:%lf", &lo, &hi) != 2)
            throw kdskip::Error(std::string("alpha range must be LO:HI, got \"") + argv[2] + "\"");
    } else {
        volume = kdskip::procedural::sparse_blobs({64, 64, 64});
    }

    // Once per volume: prepare. After every TF edit: build (milliseconds).
    auto builder = kdskip::make_builder(kdskip::kDefaultBuilder, 2);
    builder->prepare(volume, kdskip::Mode::Cell);  // cells between voxels, as a renderer interpolates
    const kdskip::Tree tree = builder->build(kdskip::TransferFunction::alpha_range(lo, hi));
    const auto& g = tree.grid_dims;
    std::printf("grid %lldx%lldx%lld cells, %lld visible; tree of %zu nodes, %zu leaves, built in %.2f ms\n",
                static_cast<long long>(g[0]), static_cast<long long>(g[1]), static_cast<long long>(g[2]),
                static_cast<long long>(tree.occupied), tree.nodes.size(), tree.leaves.size(),
                builder->last_times().total);

    // From outside one corner, aimed a little off the grid's centre (grid
    // coordinates: cell (x, y, z) spans [x, x + 1] x [y, y + 1] x [z, z + 1]).
    std::array<double, 3> origin{}, dir{};
    for (std::size_t a = 0; a < 3; ++a) {
        const double centre = 0.5 * static_cast<double>(g[a]);
        origin[a] = -0.25 * centre * static_cast<double>(a + 1);
        dir[a] = centre * (1.0 + 0.05 * static_cast<double>(a)) - origin[a];
    }
    const kdskip::TraversalRay ray = kdskip::make_traversal_ray(origin, dir, 0.0, std::numeric_limits<double>::infinity());
    const auto hits = leaves_along(tree, ray);
    double inside = 0;
    for (const auto& h : hits) inside += h.t_exit - h.t_enter;
    std::printf("a ray (t = 0 outside a corner, 1 near the centre) meets %zu leaves, inside them for a total t of %.3f:\n",
                hits.size(), inside);
    for (std::size_t i = 0; i < hits.size(); ++i) {
        if (i == 8) {
            std::printf("  ... %zu more\n", hits.size() - i);
            break;
        }
        std::printf("  t %.4f .. %.4f  leaf %s\n", hits[i].t_enter, hits[i].t_exit,
                    box_text(tree.nodes[static_cast<std::size_t>(hits[i].node)].box).c_str());
    }

    // The walk must give every leaf the ray meets (tested box by box), in
    // order along the ray.
    std::size_t met = 0;
    for (const kdskip::Box& leaf : tree.leaves) {
        double t_enter, t_exit;
        met += kdskip::ray_meets_box(ray, tree.grid_dims.data(), leaf, t_enter, t_exit);
    }
    for (std::size_t i = 1; i < hits.size(); ++i)
        if (hits[i].t_enter < hits[i - 1].t_exit - 1e-9) {
            std::fprintf(stderr, "walk_ray: leaves %zu and %zu are out of order along the ray\n", i - 1, i);
            return 1;
        }
    if (met != hits.size()) {
        std::fprintf(stderr, "walk_ray: the walk found %zu leaves, the ray meets %zu\n", hits.size(), met);
        return 1;
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const kdskip::Error& e) {
        std::fprintf(stderr, "walk_ray: error: %s\n", e.what());
        return 2;
    }
}
