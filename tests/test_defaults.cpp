// SPDX-License-Identifier: Apache-2.0
// One source of truth: the defaults of the library's constants
// (kDefaultMode, kDefaultBuilder, TreeParams, kRenderTreeParams,
// kDefaultSkip, Camera, RenderOptions) are what the CLI shows in --help and
// uses when an option is left out; its --version is the generated header's.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "kdskip/reference.hpp"
#include "kdskip/render.hpp"
#include "kdskip/version.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

using testing::run_cli;

class Defaults : public testing::TempDirTest {};

// "  --leaf-div INT=10 ..." holds "=10" right after the option's type (and
// "--mode TEXT:{voxel,cell,label}=voxel" ends its line there when the type is long).
bool help_shows(const std::string& help, const std::string& option, const std::string& value) {
    const auto at = help.find("  " + option + " ");
    if (at == std::string::npos) return false;
    const auto line = help.substr(at, help.find('\n', at) - at) + " ";
    return line.find("=" + value + " ") != std::string::npos;
}

TEST_F(Defaults, HelpShowsTheLibrarysConstants) {
    const auto build = run_cli("build --help");
    ASSERT_EQ(build.status, 0);
    const TreeParams paper;
    EXPECT_TRUE(help_shows(build.out, "--mode", std::string(mode_name(kDefaultMode)))) << build.out;
    EXPECT_TRUE(help_shows(build.out, "--builder", std::string(kDefaultBuilder))) << build.out;
    EXPECT_TRUE(help_shows(build.out, "--dl", std::to_string(paper.dl))) << build.out;
    EXPECT_TRUE(help_shows(build.out, "--leaf-div", std::to_string(paper.leaf_div))) << build.out;
    EXPECT_TRUE(help_shows(build.out, "--gain-div", std::to_string(paper.gain_div))) << build.out;

    const auto render = run_cli("render --help");
    ASSERT_EQ(render.status, 0);
    const RenderOptions options;
    EXPECT_TRUE(help_shows(render.out, "--skip", std::string(skip_name(kDefaultSkip)))) << render.out;
    EXPECT_TRUE(help_shows(render.out, "--leaf-div", std::to_string(kRenderTreeParams.leaf_div))) << render.out;
    EXPECT_TRUE(help_shows(render.out, "--dl", std::to_string(kRenderTreeParams.dl))) << render.out;
    EXPECT_TRUE(help_shows(render.out, "--size", std::to_string(options.width) + "x" + std::to_string(options.height)))
        << render.out;

    const auto version = run_cli("--version");
    EXPECT_EQ(version.out, std::string("kdskip ") + kVersion + "\n");
}

// Options left out: the tree of the defaults, in the default mode.
TEST_F(Defaults, BuildWithoutOptionsUsesTheDefaults) {
    const std::string path = blobs({30, 26, 22}, 5, 2);
    const auto r = run_cli("build " + path + " --alpha-range 40:255 --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["mode"], mode_name(kDefaultMode));
    EXPECT_EQ(j["builder"], kDefaultBuilder);
    const Tree want = reference::build(load_volume(path), TransferFunction::alpha_range(40, 255), kDefaultMode, {});
    EXPECT_EQ(j["node_count"], want.nodes.size());
    EXPECT_EQ(j["leaves"].size(), want.leaves.size());
}

// The renderer's tree without options: kRenderTreeParams in its mode, in the
// CLI and in the library's Renderer alike.
TEST_F(Defaults, RenderWithoutOptionsUsesTheRenderTree) {
    const std::string path = blobs({48, 40, 36}, 24, 3);
    const auto r = run_cli("render " + path + " --alpha-range 40:255 --size 16x12 --json --out " +
                           (dir_ / "a.png").string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["skip"], skip_name(kDefaultSkip));
    const Volume volume = load_volume(path);
    const TransferFunction tf = TransferFunction::alpha_range(40, 255);
    const Tree want = reference::build(volume, tf, render_mode(Sampling::Trilinear), kRenderTreeParams);
    EXPECT_EQ(j["boxes"], want.leaves.size());
    Renderer lib(volume, kDefaultSkip, 1);
    lib.set_transfer_function(tf);
    EXPECT_EQ(lib.tree(), want);
    // The render tree is not the build tree here, or this test would not tell them apart.
    EXPECT_NE(want.leaves.size(), reference::build(volume, tf, render_mode(Sampling::Trilinear), {}).leaves.size());
}

}  // namespace
}  // namespace kdskip
