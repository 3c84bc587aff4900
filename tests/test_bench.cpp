// SPDX-License-Identifier: Apache-2.0
// `kdskip bench` and `kdskip resample`: the JSON shape, every (volume, TF,
// builder) combination, leaves equal to `kdskip build`, the files of --out
// (Markdown, CSV, PNG charts) and of --merge, bad input; the chart renderer.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "test_util.hpp"
#include "tools/chart.hpp"
#include "tools/png.hpp"

namespace kdskip {
namespace {

using testing::run_cli;
namespace fs = std::filesystem;

class Bench : public testing::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        blobs_ = blobs({40, 36, 32}, 5, 7);
        noise_ = (dir_ / "noise_24x20x16_uint16.raw").string();
        save_raw(procedural::random({24, 20, 16}, ScalarType::UInt16, 0.05, 100, 4000, 0, 9), noise_);
        preset_ = write("ramp.json", R"([{"Name": "ramp", "Points": [30, 0, 0.5, 0, 200, 1, 0.5, 0]}])");
    }
    std::string args() const { return blobs_ + " " + noise_ + " --alpha-range 40:255 --tf " + preset_; }

    std::string blobs_, noise_, preset_;
};

TEST_F(Bench, JsonHasEveryCombinationAndTheLeavesOfBuild) {
    auto r = run_cli("bench " + args() + " --repeat 2 --threads 2 --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    for (const char* key : {"cpu", "cores", "memory_bytes", "compiler", "date", "version"})
        EXPECT_TRUE(j["machine"].contains(key)) << key;
    EXPECT_GE(int(j["machine"]["cores"]), 1);
    EXPECT_EQ(j["builders_agree"], true);
    const auto& results = j["results"];
    ASSERT_EQ(results.size(), 2 * 2 * builder_names().size());
    std::set<std::tuple<std::string, std::string, std::string>> seen;
    for (const auto& x : results) {
        for (const char* key : {"volume", "volume_dims", "tf", "builder", "threads", "leaf_count", "node_count", "timings_ms", "aux_bytes"})
            ASSERT_TRUE(x.contains(key)) << key;
        EXPECT_EQ(x["threads"], 2);
        EXPECT_EQ(x["repeat"], 2);
        for (const char* p : {"prepare", "classify", "index", "split", "total"}) EXPECT_GE(double(x["timings_ms"][p]), 0);
        EXPECT_GT(std::int64_t(x["aux_bytes"]), 0);
        seen.emplace(x["volume"], x["tf"], x["builder"]);
    }
    EXPECT_EQ(seen.size(), results.size());
    for (const auto& v : {"blobs_40x36x32_uint8", "noise_24x20x16_uint16"})
        for (const auto& tf : {"40:255", "ramp.json"})
            for (const auto& b : builder_names()) EXPECT_TRUE(seen.count({v, tf, b})) << v << " " << tf << " " << b;

    // The leaves and occupied cells of `kdskip build` for the same input.
    for (const auto& [path, name] : {std::pair{blobs_, "blobs_40x36x32_uint8"}, {noise_, "noise_24x20x16_uint16"}})
        for (const auto& [tf_arg, tf] : {std::pair{std::string("--alpha-range 40:255"), "40:255"},
                                          {"--tf " + preset_, "ramp.json"}}) {
            auto b = run_cli("build " + path + " " + tf_arg + " --json");
            ASSERT_EQ(b.status, 0) << b.err;
            const auto built = nlohmann::json::parse(b.out);
            for (const auto& x : results)
                if (x["volume"] == name && x["tf"] == tf) {
                    EXPECT_EQ(x["leaf_count"], built["leaves"].size()) << name << " " << tf << " " << x["builder"];
                    EXPECT_EQ(x["occupied"], built["occupied"]);
                }
        }
}

TEST_F(Bench, TextTableBuilderSubsetScalingAndProgress) {
    auto r = run_cli("bench " + blobs_ + " --alpha-range 40:255 --builders par,ser --threads 2 --scaling --repeat 1");
    ASSERT_EQ(r.status, 0) << r.err;
    // Header plus 2 builders x 2 thread counts, builders in the order given.
    std::vector<std::string> lines;
    std::istringstream in(r.out);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    ASSERT_EQ(lines.size(), 5u) << r.out;
    EXPECT_NE(lines[1].find("par"), std::string::npos);
    EXPECT_NE(lines[3].find("ser"), std::string::npos);
    // One progress line per (volume, TF, builder, threads) step, plus the load.
    EXPECT_NE(r.err.find("[4/4]"), std::string::npos) << r.err;
}

TEST_F(Bench, OutWritesTableCsvChartsAndRefusesToOverwrite) {
    const fs::path out = dir_ / "report";
    auto r = run_cli("bench " + args() + " --repeat 1 --threads 2 --scaling --out " + out.string());
    ASSERT_EQ(r.status, 0) << r.err;
    std::ifstream md(out / "table.md");
    const std::string table((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
    for (const auto& b : builder_names()) EXPECT_NE(table.find("`" + b + "`, 2 threads"), std::string::npos) << b;
    EXPECT_NE(table.find("blobs<br>40x36x32<br>TF 40:255"), std::string::npos) << table;
    EXPECT_NE(table.find("| leaves |"), std::string::npos);
    std::ifstream csv(out / "results.csv");
    std::size_t rows = 0;
    for (std::string l; std::getline(csv, l);) ++rows;
    EXPECT_EQ(rows, 1 + 2 * 2 * 2 * builder_names().size());  // header + volumes x TFs x thread counts x builders
    for (const char* v : {"blobs_40x36x32_uint8", "noise_24x20x16_uint16"})
        for (const char* kind : {"_phases.png", "_scaling.png"}) {
            const auto png = png::read_png(out / (std::string(v) + kind));
            EXPECT_GT(png.width, 100);
            EXPECT_GT(png.height, 100);
        }
    const auto doc = nlohmann::json::parse(std::ifstream(out / "bench.json"));
    EXPECT_EQ(doc["results"].size(), 2 * 2 * 2 * builder_names().size());

    // Existing files are kept unless --force.
    r = run_cli("bench " + args() + " --repeat 1 --out " + out.string());
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("exists (use --force"), std::string::npos) << r.err;
    r = run_cli("bench " + args() + " --repeat 1 --out " + out.string() + " --force");
    EXPECT_EQ(r.status, 0) << r.err;

    // --merge makes the same reports from earlier JSON.
    const fs::path merged = dir_ / "merged";
    r = run_cli("bench --merge " + (out / "bench.json").string() + " --out " + merged.string() + " --json");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["results"].size(), 2 * 2 * builder_names().size());
    EXPECT_TRUE(fs::exists(merged / "table.md"));
    EXPECT_TRUE(fs::exists(merged / "blobs_40x36x32_uint8_phases.png"));
    EXPECT_FALSE(fs::exists(merged / "blobs_40x36x32_uint8_scaling.png"));  // that run had one thread count
}

TEST_F(Bench, BadInputGivesOneLineAndStatusTwo) {
    std::ofstream(dir_ / "file") << "x";
    std::ofstream(dir_ / "partial.json") << R"({"machine": {}, "results": [{"volume": "v", "tf": 3}]})";
    const std::string v = blobs_ + " ";
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"bench --alpha-range 0:1", "no volume"},
        {"bench " + blobs_, "transfer function is required"},
        {"bench " + v + "--alpha-range 0:1 --builders ser,nope", "unknown builder \"nope\""},
        {"bench " + v + "--alpha-range 0:1 --builders ser,ser", "listed twice"},
        {"bench " + v + "--alpha-range 0:1 --builders ser,", "comma-separated"},
        {"bench " + v + "--alpha-range 0:1 --repeat 0", "--repeat must be at least 1"},
        {"bench " + v + "--alpha-range 0:1 --threads 0", "--threads must be at least 1"},
        {"bench " + v + "--alpha-range 0:1 --mode edge", "unknown mode"},
        {"bench " + v + "--alpha-range 2:1", "LO must not exceed HI"},
        {"bench " + v + "--alpha-range 0:1 --alpha-range 0:1", "given twice"},
        {"bench " + v + "--tf " + (dir_ / "missing.json").string(), "missing.json"},
        {"bench " + v + v + "--alpha-range 0:1", "two volumes are named"},
        {"bench " + (dir_ / "nope_8x8x8_uint8.raw").string() + " --alpha-range 0:1", "nope_8x8x8_uint8.raw"},
        {"bench " + v + "--alpha-range 0:1 --out " + (dir_ / "file" / "sub").string(), "cannot create directory"},
        {"bench --merge " + (dir_ / "file").string(), "not the output of kdskip bench"},
        {"bench " + v + "--merge " + blobs_ + ".json", "takes no volumes"},
        {"bench --merge " + (dir_ / "partial.json").string(), "lacks a field or has the wrong type"},
        {"resample " + blobs_ + " " + (dir_ / "big_80x72x64_uint8.raw").string() + " --dims 80,72", "--dims"},
        {"resample " + blobs_ + " " + (dir_ / "big_80x72x60_uint8.raw").string() + " --dims 80,72,64", "other dims"},
        {"resample " + blobs_ + " " + noise_ + " --dims 24,20,16", "type uint16"},
        {"resample " + blobs_ + " " + blobs_ + " --dims 40,36,32", "already exists, not overwritten"},
    };
    for (const auto& [args, message] : cases) {
        auto r = run_cli(args);
        EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
        EXPECT_EQ(r.out, "") << args;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
        EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << args << "\n" << r.err;
        EXPECT_NE(r.err.find(message), std::string::npos) << args << "\n" << r.err;
    }
}

TEST_F(Bench, ResampleWritesALoadableVolume) {
    const std::string out = (dir_ / "big_80x72x64_uint8.raw").string();
    auto r = run_cli("resample " + blobs_ + " " + out + " --dims 80,72,64 --threads 2");
    ASSERT_EQ(r.status, 0) << r.err;
    const Volume big = load_volume(out), small = load_volume(blobs_);
    EXPECT_EQ(big.dims(), (Dims{80, 72, 64}));
    // Corners coincide under the resampling's alignment.
    EXPECT_EQ(big.as<std::uint8_t>()[0], small.as<std::uint8_t>()[0]);
    EXPECT_EQ(big.as<std::uint8_t>()[big.voxel_count() - 1], small.as<std::uint8_t>()[small.voxel_count() - 1]);
}

TEST(Chart, StackedBarsAreDrawnToScale) {
    chart::StackedBars c;
    c.title = "t \xc2\xb3";  // non-ASCII text is drawn as '?', not looked up out of bounds
    c.series = {"a", "b"};
    c.groups = {{"g1", {{"x", {10, 30}, ""}, {"y", {5, 0}, ""}}}, {"g2", {{"x", {0, 0}, ""}}}};
    const auto img = chart::render(c);
    ASSERT_GT(img.width, 0);
    ASSERT_EQ(img.rgba.size(), std::size_t(img.width) * std::size_t(img.height) * 4);
    // Coloured (not grey, white or black) pixels per column below the
    // legend; runs of such columns are the bars: 40 and 5 units tall.
    std::vector<int> heights;
    int run = 0;
    for (int x = 0; x < img.width; ++x) {
        int h = 0;
        for (int y = 50; y < img.height; ++y) {
            const std::uint8_t* p = &img.rgba[(std::size_t(y) * std::size_t(img.width) + std::size_t(x)) * 4];
            h += p[0] != p[1] || p[1] != p[2];
        }
        if (h > 0 && run == 0) heights.push_back(h);
        run = h;
    }
    ASSERT_EQ(heights.size(), 2u);
    EXPECT_NEAR(double(heights[0]) / heights[1], 8.0, 0.5);
}

}  // namespace
}  // namespace kdskip
