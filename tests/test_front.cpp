// SPDX-License-Identifier: Apache-2.0
// The renderer front (include/kdskip/front.hpp): make_renderer gives the
// renderer the config names, byte for byte the image of kdskip::Renderer,
// with the threads asked for; bad configs are refused before any work. And
// what the renderers share: the TF tables cached per step, the value range
// scanned once per volume.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "kdskip/front.hpp"
#include "kdskip/procedural.hpp"
#include "render/skip_structures.hpp"
#include "test_util.hpp"
#include "tools/report.hpp"

namespace kdskip {
namespace {

TEST(Front, CpuRendererIsTheRendererByteForByte) {
    const Volume v = procedural::sparse_blobs({40, 36, 30}, 6, 3);
    const TransferFunction tf = TransferFunction::alpha_range(90, 255);
    Camera camera;
    camera.azimuth = 40;
    RenderOptions options;
    options.width = 48;
    options.height = 40;
    options.shading = true;
    for (Skip skip : {Skip::None, Skip::KdTree, Skip::Grid, Skip::Hybrid}) {
        RendererConfig config;
        config.skip = skip;
        config.threads = 2;
        const auto front = make_renderer(v, config);
        front->set_transfer_function(tf);
        Renderer direct(v, skip, 2);
        direct.set_transfer_function(tf, kRenderTreeParams);
        FrameStats stats;
        const Image a = front->render(camera, options, &stats);
        const Image b = direct.render(camera, options);
        EXPECT_EQ(a.rgba, b.rgba) << skip_name(skip);
        EXPECT_GT(stats.samples, 0);
        EXPECT_EQ(front->boxes(), direct.boxes());
        EXPECT_EQ(front->tree().nodes.size(), direct.tree().nodes.size());
        EXPECT_EQ(front->config().skip, skip);
        EXPECT_EQ(front->threads(), 2);
        EXPECT_TRUE(front->gl_details().renderer.empty());
    }
}

TEST(Front, ReportsWhatRan) {
    const Volume v = procedural::sparse_blobs({24, 20, 18}, 4, 5);
    RendererConfig config;
    config.skip = Skip::KdTree;
    config.threads = 1;
    config.builder = "ser";
    const auto r = make_renderer(v, config);
    r->set_transfer_function(TransferFunction::alpha_range(100, 255));
    const nlohmann::json j = report::renderer_json(*r);
    EXPECT_EQ(j["device"], "cpu");
    EXPECT_EQ(j["skip"], "kdtree");
    EXPECT_EQ(j["threads"], 1);
    EXPECT_EQ(j["builder"], "ser");
    EXPECT_EQ(j["boxes"], r->boxes());
    EXPECT_FALSE(j.contains("gl_renderer"));
}

TEST(Front, RefusesBadConfigsByName) {
    const Volume v = procedural::sparse_blobs({16, 16, 16}, 3, 1);
    auto refused = [&](const RendererConfig& c, const std::string& part) {
        try {
            make_renderer(v, c);
            ADD_FAILURE() << "accepted: " << part;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
        }
    };
    RendererConfig gl_builder;
    gl_builder.device = Device::Gl;
    gl_builder.builder = "ser";
    refused(gl_builder, "device cpu");  // before any GL context is asked for
    RendererConfig unknown;
    unknown.builder = "nope";
    refused(unknown, "nope");
    RendererConfig threads;
    threads.threads = 0;
    refused(threads, "threads");
    RendererConfig params;
    params.tree.dl = 0;
    refused(params, "dl");
    RendererConfig hybrid_svt;
    hybrid_svt.builder = "ser";
    refused(hybrid_svt, "needs the fast builder");
    EXPECT_EQ(parse_device("gl", "--device"), Device::Gl);
    EXPECT_EQ(parse_skip_mode("grid", "--skip"), Skip::Grid);
    try {
        parse_device("vulkan", "--device");
        ADD_FAILURE();
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(), "--device: expected cpu or gl, got \"vulkan\"");
    }
    try {
        parse_skip_mode("octree", "skip");
        ADD_FAILURE();
    } catch (const Error& e) {
        EXPECT_STREQ(e.what(), "skip: unknown mode \"octree\" (none, kdtree, grid or hybrid)");
    }
}

TEST(Front, BrickRenderingGoesThroughTheFront) {
    const Volume v = procedural::sparse_blobs({20, 20, 20}, 4, 2);
    RendererConfig config;
    config.threads = 1;
    const auto r = make_renderer(v, config);
    r->set_transfer_function(TransferFunction::alpha_range(80, 255));
    Brick whole;
    whole.global_dims = v.dims();
    whole.own_hi = {19, 19, 19};
    RenderOptions options;
    options.width = options.height = 24;
    const PartialImage p = r->render_brick(Camera{}, options, whole);
    const Image direct = r->render(Camera{}, options);
    EXPECT_EQ(to_image(p, false).rgba, direct.rgba);
}

TEST(SkipStructures, TablesAreCachedPerStepAndRemadePerTf) {
    const Volume v = procedural::sparse_blobs({20, 18, 16}, 4, 7);
    detail::SkipStructures s(v, Skip::Hybrid, 1, kDefaultBuilder);
    EXPECT_THROW(s.table(0.5), Error);  // no TF yet
    s.set_transfer_function(TransferFunction::alpha_range(100, 255), kRenderTreeParams);
    const auto base = s.table(RenderOptions{}.step);
    const auto other = s.table(0.3);
    EXPECT_EQ(s.table(0.3), other);  // the same table, not made again
    EXPECT_EQ(s.table(RenderOptions{}.step), base);
    EXPECT_EQ(other->step, 0.3);
    // More steps than are kept: the default step's table stays.
    for (double step : {0.6, 0.7, 0.8, 0.9, 1.0}) s.table(step);
    EXPECT_EQ(s.table(RenderOptions{}.step), base);
    EXPECT_NE(s.table(0.3), other);  // dropped, made again
    // A new TF: new tables.
    s.set_transfer_function(TransferFunction::alpha_range(50, 255), kRenderTreeParams);
    EXPECT_NE(s.table(RenderOptions{}.step), base);
}

TEST(Volume, ValueRangeIsScannedOnceAndForgottenOnWrite) {
    Volume v = Volume::zeros({8, 8, 8}, ScalarType::UInt8);
    v.mutable_as<std::uint8_t>()[5] = 7;
    const auto first = value_range(v);
    ASSERT_TRUE(first);
    EXPECT_EQ((*first)[1], 7);
    // A copy shares the voxels and what is known of them.
    const Volume copy = v;
    EXPECT_EQ(value_range(copy), first);
    // Writing forgets it, for the copies too.
    v.mutable_as<std::uint8_t>()[9] = 200;
    EXPECT_EQ((*value_range(v))[1], 200);
    EXPECT_EQ((*value_range(copy))[1], 200);
    // A view of memory sees it as it was first scanned (the renderers' own
    // assumption: voxels do not change under a renderer).
    std::vector<float> data(8, 1.0f);
    const Volume view = Volume::view(data.data(), {2, 2, 2}, ScalarType::Float32);
    EXPECT_EQ((*value_range(view))[1], 1.0);
    data[3] = std::nanf("");
    EXPECT_EQ((*value_range(view))[1], 1.0);
}

}  // namespace
}  // namespace kdskip
