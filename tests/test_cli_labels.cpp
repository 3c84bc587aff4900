// SPDX-License-Identifier: Apache-2.0
// The CLI on label volumes (--labels, --show, --hide, build's --toggle) and
// multi-channel volumes (--channel numbers, all, files): render, build,
// bench edit and info, their --json fields and their one-line errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "kdskip/labels.hpp"
#include "kdskip/reference.hpp"
#include "test_util.hpp"
#include "tiff_writer.hpp"

namespace kdskip {
namespace {

using testing::CliRun;
using testing::run_cli;

class CliLabels : public testing::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        // Labels 1..16 in a 4 x 4 pattern of blocks over the middle slices, 0 around them.
        std::string voxels(std::size_t(24 * 20 * 16), '\0');
        for (int z = 4; z < 12; ++z)
            for (int y = 0; y < 20; ++y)
                for (int x = 0; x < 24; ++x) voxels[std::size_t((z * 20 + y) * 24 + x)] = char(1 + x / 6 + 4 * (y / 5));
        labels_ = write("labels_24x20x16_uint8.raw", voxels);
        blobs_ = blobs({24, 20, 16}, 4, 7);
    }
    // The JSON of a command that must succeed.
    nlohmann::json json_of(const std::string& args) const {
        const CliRun r = run_cli(args + " --json");
        EXPECT_EQ(r.status, 0) << args << "\n" << r.err;
        return r.status == 0 ? nlohmann::json::parse(r.out) : nlohmann::json();
    }
    // The one error line of a command that must fail.
    static void expect_error(const std::string& args, const std::string& message) {
        const CliRun r = run_cli(args);
        EXPECT_EQ(r.status, 2) << args;
        EXPECT_NE(r.err.find("kdskip: error: " + message), std::string::npos) << args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    }
    std::string out(const std::string& name) const { return (dir_ / name).string(); }
    std::string labels_, blobs_;
};

TEST_F(CliLabels, BuildUsesTheTablesTfInLabelModeAndMatchesTheReference) {
    const Volume v = load_volume(labels_);
    LabelTable table = LabelTable::for_ids(label_ids(label_counts(v, 1)));
    table.show_only({2, 7});
    const Tree expected = reference::build(v, table.transfer_function(), Mode::Label, TreeParams{});
    const auto j = json_of("build " + labels_ + " --labels --show 2,7");
    EXPECT_EQ(j["mode"], "label");
    EXPECT_EQ(j["occupied"], expected.occupied);
    EXPECT_EQ(j["nodes"].size(), expected.nodes.size());
    EXPECT_EQ(j["labels"], 17);  // 0 (background) and 1..16
    EXPECT_EQ(j["visible_labels"], 2);
    // An explicit --mode is kept: cell is conservative for trilinear sampling, never below label.
    const auto cell = json_of("build " + labels_ + " --labels --show 2,7 --mode cell");
    EXPECT_EQ(cell["mode"], "cell");
    EXPECT_GE(cell["occupied"].get<std::int64_t>(), expected.occupied);
    // --hide after --show: label 7 alone.
    const auto hidden = json_of("build " + labels_ + " --labels --show 2,7 --hide 2");
    EXPECT_EQ(hidden["visible_labels"], 1);
    EXPECT_LT(hidden["occupied"].get<std::int64_t>(), expected.occupied);
}

TEST_F(CliLabels, BuildToggleRebuildsAlternatelyAndReportsTheTablesTree) {
    const auto plain = json_of("build " + labels_ + " --labels --show 2");
    for (const char* repeat : {"3", "4"}) {
        const auto toggled = json_of("build " + labels_ + " --labels --show 2 --toggle 9 --repeat " + std::string(repeat));
        EXPECT_EQ(toggled["toggle"], 9);
        EXPECT_EQ(toggled["occupied"], plain["occupied"]) << "the last tree is the table's, whatever the parity";
        EXPECT_EQ(toggled["nodes"], plain["nodes"]);
    }
}

TEST_F(CliLabels, LabelOptionErrorsAreOneLine) {
    expect_error("build " + labels_ + " --labels --show 99", "--show: the volume holds no label 99");
    expect_error("build " + labels_ + " --labels --hide 3-40", "--hide: the volume holds no label 17");
    expect_error("build " + labels_ + " --labels --toggle 40", "--toggle: the volume holds no label 40");
    expect_error("build " + blobs_ + " --show 2", "--show needs --labels");
    expect_error("build " + blobs_ + " --hide 2", "--hide needs --labels");
    expect_error("build " + blobs_ + " --toggle 2", "--toggle needs --labels");
    expect_error("build " + labels_ + " --labels --alpha-range 1:2", "--alpha-range and --labels");
    expect_error("build " + labels_ + " --labels --tf x.json", "--tf and --labels");
    expect_error("build " + labels_ + " --labels --alternate 1:2", "--alternate and --labels");
    expect_error("render " + labels_ + " --labels --show 0x --out " + out("a.png"), "--show:");
    expect_error("render " + blobs_ + " --show 2 --out " + out("a.png"), "--show needs --labels");
    expect_error("bench edit " + blobs_ + " --toggle 2", "--toggle needs --labels");
    expect_error("bench edit " + blobs_, "bench edit needs --labels");
}

TEST_F(CliLabels, RenderJsonSaysNearestSamplingAndOneChannel) {
    const auto j = json_of("render " + labels_ + " --labels --show 1-4 --size 32x32 --out " + out("l.png"));
    EXPECT_EQ(j["sampling"], "nearest");
    EXPECT_EQ(j["channels"], 1);
    const auto plain = json_of("render " + blobs_ + " --alpha-range 40:255 --size 32x32 --out " + out("p.png"));
    EXPECT_EQ(plain["sampling"], "trilinear");
}

TEST_F(CliLabels, BenchEditTimesALabelToggleBesideNone) {
    const auto j = json_of("bench edit " + labels_ + " --labels --show 3 --size 32x32 --repeat 4 --threads 1");
    EXPECT_EQ(j["edit"], "label-toggle");
    EXPECT_EQ(j["sampling"], "nearest");
    EXPECT_EQ(j["labels"], 17);
    EXPECT_EQ(j["visible_labels"], 1);
    EXPECT_EQ(j["builds_ms"].size(), 4u);
    EXPECT_EQ(j["frames_ms"].size(), 4u);
    EXPECT_GT(j["none_frame_ms"].get<double>(), 0);
    EXPECT_TRUE(j.contains("machine"));
    const CliRun text = run_cli("bench edit " + labels_ + " --labels --show 3 --size 32x32 --repeat 2 --toggle 5");
    ASSERT_EQ(text.status, 0) << text.err;
    EXPECT_NE(text.out.find("17 labels, 1 visible"), std::string::npos) << text.out;
    EXPECT_NE(text.out.find("frame (--skip none)"), std::string::npos) << text.out;
}

class CliChannels : public testing::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        // Channel c of voxel i: (i + 40 c) % 200, as files and as a 3-channel ImageJ hyperstack.
        const Dims d{16, 12, 10};
        for (int c = 0; c < 3; ++c) {
            Volume v = Volume::zeros(d, ScalarType::UInt8);
            for (std::int64_t i = 0; i < v.voxel_count(); ++i) v.mutable_as<std::uint8_t>()[i] = std::uint8_t((i + 40 * c) % 200);
            files_.push_back((dir_ / ("c" + std::to_string(c) + "_16x12x10_uint8.raw")).string());
            save_raw(v, files_.back());
            channels_.push_back(v);
        }
        Volume pages = Volume::zeros({16, 12, 30}, ScalarType::UInt8);  // z-major, the channel varying fastest
        for (std::int64_t z = 0; z < 10; ++z)
            for (int c = 0; c < 3; ++c)
                std::memcpy(pages.mutable_as<std::uint8_t>() + (z * 3 + c) * 192, channels_[std::size_t(c)].as<std::uint8_t>() + z * 192, 192);
        hyper_ = (dir_ / "hyper.tif").string();
        testing::write_tiff(hyper_, pages, 0, 30, {}, "ImageJ=1.53t\nimages=30\nchannels=3\nslices=10\nhyperstack=true\n");
        odd_ = blobs({16, 12, 9}, 3, 1);
    }
    std::string out(const std::string& name) const { return (dir_ / name).string(); }
    std::vector<std::string> files_;
    std::vector<Volume> channels_;
    std::string hyper_, odd_;
};

TEST_F(CliChannels, RenderTakesChannelNumbersAllOrFilesAlike) {
    const std::string common = " --alpha-range 20:255 --size 24x24 --json --out ";
    const std::vector<std::string> variants = {hyper_ + " --channel 0 --channel 1 --channel 2", hyper_ + " --channel all",
                                               files_[0] + " --channel " + files_[1] + " --channel " + files_[2]};
    std::vector<std::string> images;
    for (std::size_t i = 0; i < variants.size(); ++i) {
        const std::string png = out("v" + std::to_string(i) + ".png");
        const CliRun r = run_cli("render " + variants[i] + common + png);
        ASSERT_EQ(r.status, 0) << variants[i] << "\n" << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_EQ(j["channels"], 3);
        EXPECT_EQ(j["sampling"], "trilinear");
        std::ifstream f(png, std::ios::binary);
        images.emplace_back(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    }
    EXPECT_EQ(images[0], images[1]);
    EXPECT_EQ(images[0], images[2]);
    // Two of the three channels.
    const CliRun two = run_cli("render " + hyper_ + " --channel 0 --channel 2 --alpha-range 20:255 --alpha-range 30:255"
                               " --size 24x24 --json --out " + out("two.png"));
    ASSERT_EQ(two.status, 0) << two.err;
    EXPECT_EQ(nlohmann::json::parse(two.out)["channels"], 2);
}

TEST_F(CliChannels, ChannelErrorsAreOneLine) {
    const auto expect_error = [](const std::string& args, const std::string& message) {
        const CliRun r = run_cli(args);
        EXPECT_EQ(r.status, 2) << args;
        EXPECT_NE(r.err.find("kdskip: error: " + message), std::string::npos) << args << "\n" << r.err;
    };
    const std::string png = " --size 16x16 --out " + out("e.png");
    const std::string tf = " --alpha-range 1:255";
    expect_error("render " + hyper_ + " --channel all --alpha-range 1:2 --alpha-range 3:4" + png,
                 "3 channels need 1 or 3 --alpha-range, got 2");
    expect_error("render " + files_[0] + " --channel " + odd_ + tf + png, "channels: channel 1 is ");  // mismatched dims
    expect_error("render " + files_[0] + " --channel 1 --channel " + files_[1] + tf + png, "--channel: give channel numbers");
    expect_error("render " + hyper_ + " --channel all --labels" + png, "--labels and several --channel");
    expect_error("build " + hyper_ + " --channel all", "--channel: build takes one channel");
    expect_error("bench edit " + hyper_ + " --channel all --drag-channel 3" + tf, "--drag-channel: 3 is not a channel");
}

TEST_F(CliChannels, InfoPrintsEveryChannelsValues) {
    const CliRun picked = run_cli("info " + hyper_);
    ASSERT_EQ(picked.status, 0) << picked.err;
    EXPECT_NE(picked.out.find("pick one with --channel C (or --channel all)"), std::string::npos) << picked.out;
    const CliRun all = run_cli("info " + hyper_ + " --channel all");
    ASSERT_EQ(all.status, 0) << all.err;
    for (int c = 0; c < 3; ++c) {
        const std::string head = "channel " + std::to_string(c) + " of 3:\n";
        const auto at = all.out.find(head);
        ASSERT_NE(at, std::string::npos) << all.out;
        const auto [lo, hi] = *value_range(channels_[std::size_t(c)]);
        char range[64];
        std::snprintf(range, sizeof range, "value range %g .. %g", lo, hi);
        EXPECT_NE(all.out.find(range, at), std::string::npos) << range << "\n" << all.out;
    }
    EXPECT_EQ(std::count(all.out.begin(), all.out.end(), '['), 3 * 16) << "a histogram per channel";
    const CliRun files = run_cli("info " + files_[0] + " --channel " + files_[1]);
    ASSERT_EQ(files.status, 0) << files.err;
    EXPECT_NE(files.out.find("channel 1 of 2:"), std::string::npos) << files.out;
}

TEST_F(CliChannels, BenchEditTimesAChannelDragBesideEachChannelAlone) {
    const CliRun r = run_cli("bench edit " + hyper_ + " --channel all --alpha-range 20:255 --size 24x24 --repeat 3"
                             " --threads 1 --drag-channel 1 --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["edit"], "channel-drag");
    EXPECT_EQ(j["channels"], 3);
    EXPECT_EQ(j["drag_channel"], 1);
    EXPECT_EQ(j["alone_frame_ms"].size(), 3u);
    EXPECT_EQ(j["builds_ms"].size(), 3u);
    EXPECT_GT(j["ratio_to_slowest_alone"].get<double>(), 0);
}

}  // namespace
}  // namespace kdskip
