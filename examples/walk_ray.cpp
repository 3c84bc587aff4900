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

// A ray in grid coordinates: cell (x, y, z) of a cell-mode tree spans
// [x, x + 1] x [y, y + 1] x [z, z + 1] in voxel index space.
struct Ray {
    std::array<double, 3> origin;
    std::array<double, 3> dir;
};

// Where a leaf starts and ends along the ray, in units of ray.dir.
struct LeafInterval {
    std::int32_t node;
    double t0, t1;
};

// The parameters [t0, t1] (t >= 0) at which the ray is inside the box, or
// false if it misses it (slab test).
bool clip(const kdskip::Box& box, const Ray& ray, double& t0, double& t1) {
    t0 = 0;
    t1 = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        if (ray.dir[a] == 0) {
            if (ray.origin[a] < box.lo[a] || ray.origin[a] > box.hi[a]) return false;
            continue;
        }
        double near = (box.lo[a] - ray.origin[a]) / ray.dir[a];
        double far = (box.hi[a] - ray.origin[a]) / ray.dir[a];
        if (near > far) std::swap(near, far);
        t0 = std::max(t0, near);
        t1 = std::min(t1, far);
    }
    return t0 <= t1;
}

// The leaves the ray meets, front to back. Nodes are in pre-order with
// explicit child indices; a node's lower child lies below its split plane
// and its upper child above, so along the ray the child on the side the ray
// comes from is met first: visit it first, the other after.
std::vector<LeafInterval> leaves_along(const kdskip::Tree& tree, const Ray& ray) {
    std::vector<LeafInterval> out;
    if (tree.empty()) return out;
    std::vector<std::int32_t> stack{0};
    while (!stack.empty()) {
        const std::int32_t index = stack.back();
        stack.pop_back();
        const kdskip::Node& node = tree.nodes[static_cast<std::size_t>(index)];
        double t0, t1;
        if (!clip(node.box, ray, t0, t1)) continue;
        if (node.is_leaf()) {
            out.push_back({index, t0, t1});
            continue;
        }
        const int near = ray.dir[static_cast<std::size_t>(node.axis)] < 0 ? 1 : 0;
        if (node.child[1 - near] >= 0) stack.push_back(node.child[1 - near]);  // popped after the near one
        if (node.child[near] >= 0) stack.push_back(node.child[near]);
    }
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

    // From outside one corner, aimed a little off the grid's centre.
    Ray ray;
    for (int a = 0; a < 3; ++a) {
        const double centre = 0.5 * static_cast<double>(g[static_cast<std::size_t>(a)]);
        ray.origin[static_cast<std::size_t>(a)] = -0.25 * centre * (a + 1);
        ray.dir[static_cast<std::size_t>(a)] = centre * (1.0 + 0.05 * a) - ray.origin[static_cast<std::size_t>(a)];
    }
    const auto hits = leaves_along(tree, ray);
    double inside = 0;
    for (const auto& h : hits) inside += h.t1 - h.t0;
    std::printf("a ray (t = 0 outside a corner, 1 near the centre) meets %zu leaves, inside them for a total t of %.3f:\n",
                hits.size(), inside);
    for (std::size_t i = 0; i < hits.size(); ++i) {
        if (i == 8) {
            std::printf("  ... %zu more\n", hits.size() - i);
            break;
        }
        std::printf("  t %.4f .. %.4f  leaf %s\n", hits[i].t0, hits[i].t1,
                    box_text(tree.nodes[static_cast<std::size_t>(hits[i].node)].box).c_str());
    }

    // The walk must give every leaf the ray meets, in order along the ray.
    std::size_t met = 0;
    for (const kdskip::Box& leaf : tree.leaves) {
        double t0, t1;
        met += clip(leaf, ray, t0, t1);
    }
    for (std::size_t i = 1; i < hits.size(); ++i)
        if (hits[i].t0 < hits[i - 1].t1 - 1e-9) {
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
