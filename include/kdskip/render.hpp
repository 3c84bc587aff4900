#pragma once
// A multi-threaded CPU direct volume renderer (ray caster) with lossless
// empty-space skipping.
//
//   kdskip::Renderer r(volume, kdskip::Skip::KdTree, threads);  // once per volume
//   r.set_transfer_function(tf);                               // after every TF edit
//   kdskip::Image img = r.render(camera, options, &stats);      // every frame
//
// Model: emission-absorption, front to back, trilinear interpolation of the
// scalar, then classification through the TF (post-classification), opacity
// corrected for the step size, early ray termination at opacity 0.99,
// optional Blinn-Phong shading with a headlight and central-difference
// gradients. World coordinates are voxel index * spacing.
//
// Lossless skipping: every ray samples the same lattice t_k = t0 + k * step
// (t0: where the ray enters the volume), whatever skipping is used, and one
// compiled routine evaluates every sample. `KdTree` visits the leaves of a
// `cell`-mode tree front to back and `Grid` the visible macrocells of a 3-D
// DDA; both skip only samples whose opacity is exactly 0, so the three modes
// give identical images, byte for byte.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/transfer_function.hpp"
#include "kdskip/tree.hpp"
#include "kdskip/volume.hpp"

namespace kdskip {

namespace detail {
class Macrocells;  // src/render/macrocells.hpp
}

// A camera orbiting the volume centre, looking at it. Up is +z; azimuth 0
// looks along +y (x to the right), azimuth 90 along -x; elevation 90 looks
// down along -z. Multiples of 90 degrees give exactly axis-aligned views.
struct Camera {
    double azimuth = 30;    // degrees
    double elevation = 20;  // degrees, -90 .. 90
    // Distance from the centre in multiples of the volume's bounding-sphere
    // radius; unset: the distance at which the sphere just fills the view.
    std::optional<double> distance;
    double fov = 30;     // degrees, across the smaller image side (perspective)
    bool ortho = false;  // orthographic: the view spans the sphere's diameter
};

enum class Skip : std::uint8_t { None, KdTree, Grid };
std::string_view skip_name(Skip s);  // "none", "kdtree", "grid"
std::optional<Skip> parse_skip(std::string_view name);

// The defaults of `kdskip render`, kdskip.render and Renderer (with
// Camera's and RenderOptions' member initialisers): k-d tree skipping, over a
// tree with the spec's parameters but a finer leaf divisor, which skips more
// (docs/rendering.md measures it).
inline constexpr Skip kDefaultSkip = Skip::KdTree;
// The mode of the renderer's trees, always: conservative for trilinear sampling.
inline constexpr Mode kRenderMode = Mode::Cell;
inline constexpr TreeParams kRenderTreeParams{.dl = 4, .leaf_div = 1000, .gain_div = 20};

struct RenderOptions {
    int width = 512, height = 512;
    double step = 0.5;          // sample spacing in voxels (of the smallest spacing)
    bool shading = false;       // Blinn-Phong with gradients
    bool transparent = false;   // background transparent (else black, opaque)
};

// 8-bit RGBA, rows top to bottom, not premultiplied.
struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;
};

struct RenderStats {
    std::int64_t rays = 0;     // rays that hit the volume's bounding box
    std::int64_t samples = 0;  // samples evaluated (interpolated and classified)
    double ms = 0;             // wall-clock time of the frame
};

// Throws kdskip::Error unless the camera and options make sense (positive
// finite step >= 0.01, 0 < fov < 180, sizes 1..16384, ...).
void check_render_input(const Camera& camera, const RenderOptions& options);

class Renderer {
public:
    // Once per volume: the tree builder's prepare (KdTree) or the macrocell
    // value ranges (Grid). The volume must outlive the renderer and have at
    // least 2 voxels on every axis.
    Renderer(const Volume& volume, Skip skip, int threads = 1, std::string_view builder = kDefaultBuilder);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Per TF: the cell-mode tree (KdTree) or the macrocells' visibility
    // (Grid). Required before render().
    void set_transfer_function(const TransferFunction& tf, const TreeParams& params = kRenderTreeParams);

    Image render(const Camera& camera, const RenderOptions& options, RenderStats* stats = nullptr) const;

    // Draws the edges of the boxes the rays visit (tree leaves, or visible
    // macrocells) over an image rendered with the same camera.
    void draw_boxes(Image& image, const Camera& camera, std::array<std::uint8_t, 4> rgba = {90, 220, 255, 150}) const;

    Skip skip() const { return skip_; }
    int threads() const { return threads_; }
    double prepare_ms() const { return prepare_ms_; }
    double build_ms() const { return build_ms_; }   // of the last set_transfer_function
    // The tree of the current TF (KdTree only; empty otherwise).
    const Tree& tree() const { return tree_; }
    // Leaves of the tree, visible macrocells of the grid, 0 without skipping.
    std::int64_t boxes() const;

private:
    // Boxes in continuous voxel coordinates, lo then hi per axis.
    std::vector<std::array<double, 6>> box_list() const;

    const Volume* volume_;
    Skip skip_;
    int threads_;
    std::unique_ptr<Builder> builder_;
    std::unique_ptr<detail::Macrocells> grid_;
    std::unique_ptr<TransferFunction> tf_;
    Tree tree_;
    std::int64_t visible_macrocells_ = 0;
    double prepare_ms_ = 0, build_ms_ = 0;
};

}  // namespace kdskip
