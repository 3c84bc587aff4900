// SPDX-License-Identifier: Apache-2.0
#pragma once
// A multi-threaded CPU direct volume renderer (ray caster) with lossless
// empty-space skipping.
//
//   kdskip::Renderer r(volume, kdskip::Skip::KdTree, threads);  // once per volume
//   r.set_transfer_function(tf);                               // after every TF edit
//   kdskip::Image img = r.render(camera, options, &stats);      // every frame
//
// (kdskip::make_renderer, front.hpp, makes this renderer or the GL one from a
// config that names the device.)
//
// Model: emission-absorption, front to back, trilinear interpolation of the
// scalar, then classification through the TF (post-classification), opacity
// corrected for the step size, early ray termination at opacity 0.99,
// optional Blinn-Phong shading with a headlight and central-difference
// gradients. World coordinates are voxel index * spacing.
//
// Lossless skipping: every ray samples the same lattice t_k = t0 + k * step
// (t0: where the ray enters the volume), whatever skipping is used, and one
// kernel evaluates every sample. `KdTree` visits the leaves of a `cell`-mode
// tree front to back (include/kdskip/traversal.hpp), `Grid` the visible
// macrocells of a 3-D DDA, and `Hybrid` (the default), within the stretch of
// each ray that the occupied blocks' projection onto the image leaves
// (screen-space bounds; rays meeting no occupied block are not marched), only
// samples whose cell's occupancy bit is set, leaping over empty cubes of
// blocks with Chebyshev distance maps (4^3- and 16^3-cell blocks). All skip only samples
// whose opacity is exactly 0, so the modes give identical images, byte for
// byte (docs/rendering.md).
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

enum class Skip : std::uint8_t { None, KdTree, Grid, Hybrid };

// How a sample reads the volume. Trilinear interpolation suits scalars
// (intensities, densities). A label volume (an integer id per voxel: a
// segmentation, an atlas) needs the nearest voxel: between labels 1 and 3 an
// interpolated 2 would show a label that is not there. Nearest sampling
// looks up the TF at the exact id (kdskip::LabelTable::transfer_function
// gives a label table's TF) and skips in Mode::Label; it needs an integer
// volume whose ids span at most kMaxLabelSpan values.
enum class Sampling : std::uint8_t { Trilinear, Nearest };
std::string_view sampling_name(Sampling s);  // "trilinear", "nearest"
inline constexpr std::int64_t kMaxLabelSpan = std::int64_t{1} << 24;
std::string_view skip_name(Skip s);  // "none", "kdtree", "grid", "hybrid"
std::optional<Skip> parse_skip(std::string_view name);

// The defaults of `kdskip render`, kdskip.render and Renderer (with
// Camera's and RenderOptions' member initialisers): hybrid skipping (the
// fast builder's per-cell occupancy, screen-space ray bounds and empty-block
// leaps; its tree is built on demand, for `boxes` and --draw-boxes), over a
// tree with the spec's parameters but a finer leaf divisor
// (docs/rendering.md measures it).
inline constexpr Skip kDefaultSkip = Skip::Hybrid;
// The mode of the renderer's trees: conservative for trilinear sampling
// (cell), exact for nearest sampling (label).
constexpr Mode render_mode(Sampling s) { return s == Sampling::Nearest ? Mode::Label : Mode::Cell; }
inline constexpr TreeParams kRenderTreeParams{.dl = 4, .leaf_div = 1000, .gain_div = 20};
// The most voxels per axis a Renderer takes: sample positions are floats,
// which hold every integer up to 2^23 with room for the fraction.
inline constexpr std::int64_t kMaxRenderExtent = std::int64_t{1} << 23;

struct RenderOptions {
    int width = 512, height = 512;
    double step = 0.5;          // sample spacing in voxels (of the smallest spacing)
    bool shading = false;       // Blinn-Phong with gradients
    bool transparent = false;   // background transparent (else black, opaque)
    // Also count RenderStats::samples_occupied (an extra pass over every
    // ray's lattice; for reports, not for timing).
    bool count_occupied = false;
};

// 8-bit RGBA, rows top to bottom, not premultiplied.
struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;
};

struct RenderStats {
    std::int64_t rays = 0;     // rays that hit the volume's bounding box
    std::int64_t samples = 0;  // samples interpolated and classified
    // Lattice positions the marcher visited (computed a cell for): samples,
    // positions tested and left out, leap probes; SIMD vectors count all
    // their lanes inside the range they march.
    std::int64_t steps = 0;
    // Samples of the same lattice (up to where each ray turned opaque) whose
    // cell is occupied: the fewest any lossless skipping can take. -1 unless
    // RenderOptions::count_occupied.
    std::int64_t samples_occupied = -1;
    double ms = 0;  // wall-clock time of the frame (without the counting pass)
};

// Distributed (sort-last) rendering, docs/distributed.md: a Renderer made
// over one brick of a larger volume renders only the samples the brick owns,
// on the whole volume's rays and sample lattice, into premultiplied floats.
// The renderer's volume holds the voxels [origin, origin + its dims) of the
// whole volume (global_dims), ghost voxels included: one below and two above
// the owned range on every axis (clamped to the volume), which trilinear
// sampling and shading gradients read. The brick owns the samples whose
// global voxel position p has own_lo <= p < own_hi on each axis; own_lo = 0
// and own_hi = global_dims - 1 at the volume's faces mean unbounded there.
struct Brick {
    Dims global_dims{0, 0, 0};
    Dims origin{0, 0, 0};
    Dims own_lo{0, 0, 0}, own_hi{0, 0, 0};
};
// Premultiplied RGBA floats (r, g, b weighted by opacity, then opacity), rows
// top to bottom.
struct PartialImage {
    int width = 0, height = 0;
    std::vector<float> rgba;
};
// The 8-bit image of a composited partial image, as render() writes it
// (over black, or un-premultiplied with --transparent).
Image to_image(const PartialImage& partial, bool transparent);

// The eye (perspective; orthographic: the image plane's centre) and the
// view direction of `camera` for a volume of these dims and spacing, in
// world coordinates (voxel index * spacing), as the renderer places them.
struct CameraFrame {
    std::array<double, 3> eye, forward;
};
CameraFrame camera_frame(const Camera& camera, const Dims& dims, const std::array<double, 3>& spacing, int width,
                         int height);

// Throws kdskip::Error unless the camera and options make sense (positive
// finite step >= 0.01, 0 < fov < 180, sizes 1..16384, ...).
void check_render_input(const Camera& camera, const RenderOptions& options);

class Renderer {
public:
    // Once per volume: the tree builder's prepare (KdTree, Hybrid) or the
    // macrocell value ranges (Grid). The volume must outlive the renderer and
    // have at least 2 voxels on every axis (and at most 2^30 voxels). Hybrid
    // needs the fast builder (its per-cell bits).
    Renderer(const Volume& volume, Skip skip = kDefaultSkip, int threads = 1,
             std::string_view builder = kDefaultBuilder, Sampling sampling = Sampling::Trilinear);
    // A multi-channel volume: 1 to kMaxChannels channels of the same dims,
    // type and spacing (io.hpp: check_channels; copies of Volume share their
    // voxels, which must outlive the renderer), each with its own TF. One
    // ray per pixel samples every channel: at each sample the channels'
    // extinctions add and the colour is their colours weighted by
    // extinction (docs/rendering.md). A cell is skipped only where every
    // channel's TF leaves it empty. The fast builder classifies (trilinear
    // sampling).
    Renderer(std::vector<Volume> channels, Skip skip = kDefaultSkip, int threads = 1,
             std::string_view builder = kDefaultBuilder);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Per TF: the TF tables, and the cell-mode tree (KdTree), the occupancy
    // bits and block distances (Hybrid; its tree is built on first use of
    // tree(), boxes() or draw_boxes()) or the macrocells' visibility (Grid).
    // Required before render().
    void set_transfer_function(const TransferFunction& tf, const TreeParams& params = kRenderTreeParams);
    // One channel's TF (the others keep theirs): only that channel is
    // classified again. Every channel needs one before render() (the form
    // above sets them all).
    void set_transfer_function(int channel, const TransferFunction& tf,
                               const TreeParams& params = kRenderTreeParams);
    int channels() const;

    Image render(const Camera& camera, const RenderOptions& options, RenderStats* stats = nullptr) const;

    // The samples of `brick` (this renderer's volume is its voxels, see
    // Brick) of every ray of the whole volume's view. `alpha_in`, if given,
    // is per pixel the opacity in front of the brick: the ray starts with it
    // (so that early ray termination stops where the whole ray would) and
    // the output opacity includes it; a pixel whose entry is negative is not
    // rendered (zeros). options.transparent is ignored.
    PartialImage render_brick(const Camera& camera, const RenderOptions& options, const Brick& brick,
                              const float* alpha_in = nullptr, RenderStats* stats = nullptr) const;
    // The value range the TF tables span: the volume's (NaN ignored; lo > hi
    // when every voxel is NaN) unless set, as a brick sets the whole volume's
    // before set_transfer_function so that its tables are the whole one's.
    // (Multi-channel volumes: each channel's.)
    std::array<double, 2> value_range(int channel = 0) const;
    void set_value_range(double lo, double hi, int channel = 0);

    // Draws the edges of the boxes the rays visit (tree leaves, or visible
    // macrocells) over an image rendered with the same camera.
    void draw_boxes(Image& image, const Camera& camera, std::array<std::uint8_t, 4> rgba = {90, 220, 255, 150}) const;

    Skip skip() const;
    Sampling sampling() const;
    int threads() const;
    double prepare_ms() const;
    double build_ms() const;  // of the last set_transfer_function
    // The tree of the current TF (KdTree, Hybrid; empty otherwise). Hybrid
    // builds it here on first use after a TF change (not counted in
    // build_ms()).
    const Tree& tree() const;
    // Leaves of the tree, visible macrocells of the grid, 0 without skipping.
    std::int64_t boxes() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace kdskip
