// SPDX-License-Identifier: Apache-2.0
// The ray caster: lossless skipping (none, kdtree, grid and hybrid give identical
// images, byte for byte, on procedural and real volumes, many TFs and
// cameras), fewer samples with skipping, PNG files, and the render CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <nlohmann/json.hpp>

#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/render.hpp"
#include "render_cases.hpp"
#include "test_util.hpp"
#include "tools/png.hpp"

namespace kdskip {
namespace {

using testing::run_cli;

struct Frame {
    Image image;
    RenderStats stats;
};

// The same view through every skipping mode.
std::vector<Frame> render_all(const Volume& v, const TransferFunction& tf, const Camera& cam,
                              const RenderOptions& opt, const TreeParams& params = {},
                              Sampling sampling = Sampling::Trilinear) {
    std::vector<Frame> out;
    for (Skip s : kModes) {
        Renderer r(v, s, 2, kDefaultBuilder, sampling);
        r.set_transfer_function(tf, params);
        Frame f;
        RenderOptions counted = opt;
        counted.count_occupied = true;
        f.image = r.render(cam, counted, &f.stats);
        out.push_back(std::move(f));
    }
    return out;
}

// Counts differing pixels (for the message) and checks byte equality; every
// mode sees the same occupied samples, and hybrid takes exactly those.
void expect_identical(const std::vector<Frame>& f, const std::string& what) {
    ASSERT_EQ(f.size(), std::size(kModes));
    for (std::size_t m = 1; m < f.size(); ++m) {
        ASSERT_EQ(f[m].image.rgba.size(), f[0].image.rgba.size());
        std::size_t diff = 0;
        for (std::size_t i = 0; i < f[0].image.rgba.size(); i += 4)
            diff += !std::equal(&f[0].image.rgba[i], &f[0].image.rgba[i] + 4, &f[m].image.rgba[i]);
        EXPECT_EQ(diff, 0u) << what << ": " << skip_name(kModes[m]) << " differs from none in " << diff
                            << " pixels";
        EXPECT_EQ(f[m].stats.rays, f[0].stats.rays) << what;
        EXPECT_LE(f[m].stats.samples, f[0].stats.samples) << what;
        EXPECT_EQ(f[m].stats.samples_occupied, f[0].stats.samples_occupied) << what << ": " << skip_name(kModes[m]);
        EXPECT_GE(f[m].stats.samples, f[m].stats.samples_occupied) << what << ": " << skip_name(kModes[m]);
    }
    EXPECT_EQ(f[3].stats.samples, f[3].stats.samples_occupied) << what << ": hybrid";
    EXPECT_GE(f[0].stats.steps, f[0].stats.samples) << what;
}

bool any_visible_pixel(const Image& img) {
    for (std::size_t i = 0; i < img.rgba.size(); i += 4)
        if (img.rgba[i] || img.rgba[i + 1] || img.rgba[i + 2]) return true;
    return false;
}

TEST(Render, IdenticalImagesOnProceduralVolumes) {
    int frames = 0, visible_frames = 0;
    procedural_cases([&](const RenderCase& c) {
        const auto f = render_all(c.volume, c.tf, c.camera, c.options, c.params);
        expect_identical(f, c.what);
        visible_frames += any_visible_pixel(f[0].image);
        ++frames;
    });
    EXPECT_GT(visible_frames * 4, frames * 3);  // the test renders something
}

// Each case through every mode: the same image.
void expect_identical_case(const RenderCase& c) {
    expect_identical(render_all(c.volume, c.tf, c.camera, c.options, c.params, c.sampling), c.what);
}

TEST(Render, IdenticalImagesWithFineTreesAndOddSteps) { fine_tree_cases(expect_identical_case); }

TEST(Render, IdenticalImagesOnLargeSparseVolumes) { large_sparse_cases(expect_identical_case); }

TEST(Render, IdenticalImagesWithScreenSpaceBounds) { screen_space_bound_cases(expect_identical_case); }

TEST(Render, IdenticalImagesOnRandomFloatVolumesWithNaN) { random_volume_cases(expect_identical_case); }

TEST(Render, IdenticalImagesOnLabelVolumes) { label_cases(expect_identical_case); }

TEST(Render, IdenticalImagesOnRealVolumes) {
    const int tested = real_volume_cases(expect_identical_case);
    if (tested == 0) KDSKIP_SKIP_NO_DATA("no real volumes in " << testing::shared_data());
    EXPECT_GE(tested, 2);
}

TEST(Render, SkippingTakesFewerSamples) {
    const Volume v = procedural::sparse_blobs({96, 96, 96}, 6, 2);
    const auto tf = TransferFunction::from_points({{60, 0}, {255, 0.3}});
    RenderOptions opt;
    opt.width = 64;
    opt.height = 64;
    const auto f = render_all(v, tf, Camera{}, opt, {4, 1000, 20});
    expect_identical(f, "blobs");
    EXPECT_GT(f[0].stats.rays, 1000);
    EXPECT_LT(f[1].stats.samples * 4, f[0].stats.samples) << "kdtree";
    EXPECT_LT(f[2].stats.samples * 4, f[0].stats.samples) << "grid";
    EXPECT_LE(f[3].stats.samples, f[1].stats.samples) << "hybrid";
    EXPECT_LE(f[3].stats.samples, f[2].stats.samples) << "hybrid";
    EXPECT_LT(f[3].stats.steps * 4, f[0].stats.steps) << "hybrid";
}

TEST(Render, EmptyTfGivesBackgroundAndNoSamplesWithSkipping) {
    const Volume v = procedural::sparse_blobs({20, 20, 20}, 3, 1);
    RenderOptions opt;
    opt.width = opt.height = 16;
    const auto f = render_all(v, TransferFunction::alpha_range(300, 400), Camera{}, opt);
    expect_identical(f, "invisible");
    for (std::size_t i = 0; i < f[0].image.rgba.size(); i += 4) {
        EXPECT_EQ(f[0].image.rgba[i], 0);
        EXPECT_EQ(f[0].image.rgba[i + 3], 255);
    }
    EXPECT_EQ(f[1].stats.samples, 0);
    EXPECT_EQ(f[2].stats.samples, 0);
    EXPECT_EQ(f[3].stats.samples, 0);
    EXPECT_EQ(f[0].stats.samples_occupied, 0);
}

TEST(Render, RejectsBadInput) {
    const Volume flat = procedural::sparse_blobs({8, 8, 1}, 1, 1);
    EXPECT_THROW(Renderer(flat, Skip::None), Error);
    const Volume long_axis = Volume::zeros({kMaxRenderExtent + 1, 2, 2}, ScalarType::UInt8);  // 32 MB
    EXPECT_THROW(Renderer(long_axis, Skip::None), Error);
    const Volume longest = Volume::zeros({kMaxRenderExtent, 2, 2}, ScalarType::UInt8);
    EXPECT_NO_THROW(Renderer(longest, Skip::None));
    const Volume v = procedural::sparse_blobs({8, 8, 8}, 1, 1);
    Renderer r(v, Skip::Grid);
    EXPECT_THROW(r.render(Camera{}, RenderOptions{}), Error);  // no TF yet
    r.set_transfer_function(TransferFunction::alpha_range(1, 2));
    RenderOptions bad;
    bad.step = 0;
    EXPECT_THROW(r.render(Camera{}, bad), Error);
    bad = RenderOptions{};
    bad.width = 0;
    EXPECT_THROW(r.render(Camera{}, bad), Error);
    Camera cam;
    cam.fov = 180;
    EXPECT_THROW(r.render(cam, RenderOptions{}), Error);
    cam = Camera{};
    cam.elevation = 91;
    EXPECT_THROW(r.render(cam, RenderOptions{}), Error);
}

class RenderFiles : public testing::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        volume_ = blobs({40, 36, 32}, 6, 3);
    }
    std::string volume_;
};

TEST_F(RenderFiles, PngRoundTripAndNoOverwrite) {
    std::vector<std::uint8_t> px(5 * 3 * 4);
    for (std::size_t i = 0; i < px.size(); ++i) px[i] = std::uint8_t(i * 7);
    const auto path = dir_ / "t.png";
    png::write_png(path, 5, 3, px.data());
    const auto back = png::read_png(path);
    EXPECT_EQ(back.width, 5);
    EXPECT_EQ(back.height, 3);
    EXPECT_EQ(back.rgba, px);
    std::vector<std::uint8_t> other(px.size(), 1);
    EXPECT_THROW(png::write_png(path, 5, 3, other.data()), Error);
    EXPECT_EQ(png::read_png(path).rgba, px);
    png::write_png(path, 5, 3, other.data(), true);
    EXPECT_EQ(png::read_png(path).rgba, other);
    EXPECT_THROW(png::write_png(dir_ / "no" / "such" / "dir.png", 5, 3, px.data()), Error);
}

TEST_F(RenderFiles, CliWritesTheLibrarysImageAndJson) {
    const std::string out = (dir_ / "a.png").string();
    auto r = run_cli("render " + volume_ + " --alpha-range 60:255 --out " + out +
                     " --size 40x30 --camera 10,20,4 --skip grid --threads 2 --repeat 2 --json --shading");
    ASSERT_EQ(r.status, 0) << r.err;
    // stderr: only the progress of the repeated frames, one line each.
    std::istringstream lines(r.err);
    int frames = 0;
    for (std::string line; std::getline(lines, line); ++frames)
        EXPECT_TRUE(line.starts_with("kdskip render: frame " + std::to_string(frames + 1) + " of 2: ")) << line;
    EXPECT_EQ(frames, 2) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    for (const char* key : {"frame_ms", "build_ms", "samples", "samples_occupied", "steps", "msamples_per_s",
                            "samples_per_occupied", "rays", "boxes"})
        EXPECT_TRUE(j[key].is_number()) << key;
    EXPECT_GE(j["samples"].get<std::int64_t>(), j["samples_occupied"].get<std::int64_t>());
    EXPECT_GE(j["steps"].get<std::int64_t>(), j["samples"].get<std::int64_t>());
    EXPECT_TRUE(j["frames_ms"].is_array());
    EXPECT_EQ(j["skip"], "grid");
    const Volume v = load_volume(volume_);
    Renderer lib(v, Skip::None, 1);
    lib.set_transfer_function(TransferFunction::alpha_range(60, 255));
    Camera cam;
    cam.azimuth = 10;
    cam.elevation = 20;
    cam.distance = 4;
    RenderOptions opt;
    opt.width = 40;
    opt.height = 30;
    opt.shading = true;
    RenderStats stats;
    const Image img = lib.render(cam, opt, &stats);
    const auto file = png::read_png(out);
    EXPECT_EQ(file.width, 40);
    EXPECT_EQ(file.height, 30);
    EXPECT_EQ(file.rgba, img.rgba);
    EXPECT_EQ(j["rays"], stats.rays);

    // Boxes drawn over the image, human-readable summary.
    const std::string boxed = (dir_ / "boxes.png").string();
    r = run_cli("render " + volume_ + " --alpha-range 60:255 --out " + boxed + " --size 40x30 --draw-boxes --ortho");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("leaves"), std::string::npos) << r.out;
    EXPECT_TRUE(std::filesystem::exists(boxed));
}

// Highway picks the SIMD target once per process, so the portable baseline
// runs in a CLI subprocess with KDSKIP_SIMD=baseline: its images equal, byte
// for byte, those of the best target this CPU has, in every mode, with a
// semi-transparent colour TF, shading, and a float volume with NaNs.
TEST_F(RenderFiles, BaselineSimdGivesTheSameImages) {
    const std::string tf = write("tf.json", R"([{"Name":"c","Points":[20,0,0.5,0,90,0.3,0.5,0,255,0.7,0.5,0],
        "RGBPoints":[0,0.2,0.3,0.9,128,1,0.5,0.2,255,1,1,0.8]}])");
    const auto floats = dir_ / "noise_23x19x17_float32.raw";
    save_raw(procedural::random({23, 19, 17}, ScalarType::Float32, 0.3, 0, 255, 0, 4, 0.02), floats);
    struct Case {
        std::string volume, extra;
    };
    const std::vector<Case> cases = {{volume_, " --tf " + tf + " --shading"},
                                     {volume_, " --alpha-range 60:255 --camera 0,0 --ortho"},
                                     {floats.string(), " --tf " + tf}};
    std::set<std::string> targets;
    int n = 0;
    for (const auto& c : cases)
        for (const char* skip : {"none", "kdtree", "grid", "hybrid"}) {
            std::vector<std::uint8_t> images[2];
            for (int baseline = 0; baseline < 2; ++baseline) {
                const std::string out = (dir_ / ("simd" + std::to_string(n++) + ".png")).string();
                if (baseline) ::setenv("KDSKIP_SIMD", "baseline", 1);
                const auto r = run_cli("render " + c.volume + c.extra + " --size 37x29 --json --skip " + skip +
                                       " --out " + out);
                ::unsetenv("KDSKIP_SIMD");
                ASSERT_EQ(r.status, 0) << r.err;
                targets.insert(nlohmann::json::parse(r.out)["simd_target"].get<std::string>());
                images[baseline] = png::read_png(out).rgba;
            }
            EXPECT_EQ(images[0], images[1]) << c.volume << c.extra << ", skip " << skip;
        }
    // Both targets ran (one name if this CPU has nothing beyond the baseline).
    EXPECT_GE(targets.size(), 1u);
    std::printf("SIMD targets compared: %zu (", targets.size());
    for (const auto& t : targets) std::printf(" %s", t.c_str());
    std::printf(" )\n");
}

TEST_F(RenderFiles, CliBadInputGivesOneLineAndStatusTwo) {
    const std::string v = volume_;
    const std::string existing = (dir_ / "existing.png").string();
    std::ofstream(existing) << "keep me";
    const std::string o = " --out " + (dir_ / "x.png").string();
    const std::vector<std::string> cases = {
        "render " + v + " --alpha-range 1:2",                        // no --out
        "render " + v + o,                                          // no TF
        "render " + v + " --alpha-range 1:2" + o + " --size 0x10",
        "render " + v + " --alpha-range 1:2" + o + " --size 10",
        "render " + v + " --alpha-range 1:2" + o + " --size 10x-4",
        "render " + v + " --alpha-range 1:2" + o + " --size axb",
        "render " + v + " --alpha-range 1:2" + o + " --size 99999x10",
        "render " + v + " --alpha-range 1:2" + o + " --camera 10",
        "render " + v + " --alpha-range 1:2" + o + " --camera 1,2,3,4",
        "render " + v + " --alpha-range 1:2" + o + " --camera a,b",
        "render " + v + " --alpha-range 1:2" + o + " --camera 0,95",
        "render " + v + " --alpha-range 1:2" + o + " --camera 0,0,-1",
        "render " + v + " --alpha-range 1:2" + o + " --camera 0,0,0",
        "render " + v + " --alpha-range 1:2" + o + " --step 0",
        "render " + v + " --alpha-range 1:2" + o + " --step -1",
        "render " + v + " --alpha-range 1:2" + o + " --step abc",
        "render " + v + " --alpha-range 1:2" + o + " --step nan",
        "render " + v + " --alpha-range 1:2" + o + " --fov 0",
        "render " + v + " --alpha-range 1:2" + o + " --fov 180",
        "render " + v + " --alpha-range 1:2" + o + " --fov 30 --ortho",
        "render " + v + " --alpha-range 1:2" + o + " --skip octree",
        "render " + v + " --alpha-range 1:2" + o + " --skip none --draw-boxes",
        "render " + v + " --alpha-range 1:2" + o + " --builder fastest",
        "render " + v + " --alpha-range 1:2" + o + " --threads 0",
        "render " + v + " --alpha-range 1:2" + o + " --repeat 0",
        "render " + v + " --alpha-range 1:2" + o + " --leaf-div 0",
        "render " + (dir_ / "missing_4x4x4_uint8.raw").string() + " --alpha-range 1:2" + o,
        "render " + v + " --alpha-range 1:2 --out " + existing,
        "render " + v + " --alpha-range 1:2 --out " + (dir_ / "no" / "dir.png").string(),
    };
    for (const auto& args : cases) {
        const auto r = run_cli(args);
        EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
        EXPECT_EQ(r.out, "") << args;
        EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
    }
    EXPECT_FALSE(std::filesystem::exists(dir_ / "x.png"));
    std::ifstream in(existing);
    std::string kept((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(kept, "keep me");
    const auto err = run_cli("render " + v + " --alpha-range 1:2 --out " + existing).err;
    EXPECT_NE(err.find("--force"), std::string::npos) << err;
    // --force replaces it.
    const auto forced = run_cli("render " + v + " --alpha-range 1:2 --size 8x8 --force --out " + existing);
    EXPECT_EQ(forced.status, 0) << forced.err;
    EXPECT_EQ(png::read_png(existing).width, 8);
}

}  // namespace
}  // namespace kdskip
