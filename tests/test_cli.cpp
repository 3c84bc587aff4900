// SPDX-License-Identifier: Apache-2.0
// The CLI contract: JSON shape, agreement with the library, and one-line
// errors with exit status 2 for bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/reference.hpp"
#include "kdskip/render.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

using testing::CliRun;
using testing::run_cli;

class Cli : public testing::TempDirTest {
protected:
    void SetUp() override {
        TempDirTest::SetUp();
        volume_ = blobs({48, 40, 36}, 6, 3);
    }
    std::string volume_;
};

TEST_F(Cli, BuildJsonFollowsTheContractAndEqualsTheReference) {
    const Volume vol = load_volume(volume_);
    for (const char* mode : {"voxel", "cell"})
        for (const auto& builder : builder_names()) {
            CliRun r = run_cli("build " + volume_ + " --alpha-range 40:255 --json --repeat 3 --threads 2 --mode " + mode +
                            " --builder " + builder + " --dl 3 --leaf-div 12 --gain-div 15");
            ASSERT_EQ(r.status, 0) << r.err;
            EXPECT_EQ(r.err, "");
            auto j = nlohmann::json::parse(r.out);
            const Mode m = *parse_mode(mode);
            const Tree t = reference::build(vol, TransferFunction::alpha_range(40, 255), m, {3, 12, 15});
            EXPECT_EQ(j["volume_dims"], nlohmann::json({48, 40, 36}));
            EXPECT_EQ(j["grid_dims"], nlohmann::json(t.grid_dims));
            EXPECT_EQ(j["type"], "uint8");
            EXPECT_EQ(j["mode"], mode);
            EXPECT_EQ(j["builder"], builder);
            EXPECT_EQ(j["threads"], 2);
            EXPECT_EQ(j["occupied"], t.occupied);
            ASSERT_EQ(j["nodes"].size(), t.nodes.size());
            ASSERT_EQ(j["leaves"].size(), t.leaves.size());
            for (std::size_t i = 0; i < t.nodes.size(); ++i) {
                const auto& n = j["nodes"][i];
                const Box& b = t.nodes[i].box;
                EXPECT_EQ(n["box"], nlohmann::json({b.lo[0], b.lo[1], b.lo[2], b.hi[0], b.hi[1], b.hi[2]}));
                EXPECT_EQ(n["axis"], t.nodes[i].axis);
                if (t.nodes[i].axis < 0) {
                    EXPECT_TRUE(n["split"].is_null());
                } else {
                    EXPECT_EQ(n["split"], t.nodes[i].split);
                }
                std::vector<int> children;
                for (int c : t.nodes[i].child)
                    if (c >= 0) children.push_back(c);
                EXPECT_EQ(n["children"], nlohmann::json(children));
            }
            EXPECT_EQ(j["root"], j["nodes"][0]["box"]);
            for (const char* phase : {"prepare", "classify", "index", "split", "total"})
                EXPECT_TRUE(j["timings_ms"][phase].is_number()) << phase;
            EXPECT_GT(j["aux_bytes"].get<double>(), 0);
            EXPECT_EQ(j["node_count"], t.nodes.size());
            EXPECT_EQ(j["leaf_count"], t.leaves.size());
            EXPECT_EQ(j["repeat"], 3);
        }
}

// --alternate: rebuilds alternate between two TFs (each one after a TF
// change), and the tree printed is still the TF's own.
TEST_F(Cli, BuildAlternateReportsTheTfsTree) {
    for (const char* repeat : {"4", "5"}) {
        CliRun plain = run_cli("build " + volume_ + " --alpha-range 40:255 --json --repeat 1");
        CliRun alt = run_cli("build " + volume_ + " --alpha-range 40:255 --alternate 90:255 --json --repeat " + repeat);
        ASSERT_EQ(plain.status, 0) << plain.err;
        ASSERT_EQ(alt.status, 0) << alt.err;
        const auto p = nlohmann::json::parse(plain.out), a = nlohmann::json::parse(alt.out);
        EXPECT_EQ(a["nodes"], p["nodes"]) << "repeat " << repeat;
        EXPECT_EQ(a["occupied"], p["occupied"]);
        EXPECT_EQ(a["alternate"], "90:255");
        const auto other = load_volume(volume_);
        EXPECT_NE(reference::build(other, TransferFunction::alpha_range(90, 255), Mode::Voxel, {}).occupied,
                  p["occupied"].get<std::int64_t>())
            << "the alternate TF must see another set for this test to mean anything";
    }
    CliRun bad = run_cli("build " + volume_ + " --alpha-range 40:255 --alternate 9:x");
    EXPECT_EQ(bad.status, 2);
    EXPECT_NE(bad.err.find("--alternate"), std::string::npos) << bad.err;
}

TEST_F(Cli, ChartDrawsASpecAndRefusesBadOnes) {
    const auto spec = write("spec.json", R"({"title": "t", "y_label": "x", "series": ["a", "b"],
        "groups": [{"label": "g", "bars": [{"label": "p", "segments": [3, 0]}, {"label": "q", "segments": [0, 5], "top": "5x"}]}]})");
    const std::string png = (dir_ / "c.png").string();
    CliRun r = run_cli("chart " + spec + " --out " + png);
    ASSERT_EQ(r.status, 0) << r.err;
    std::ifstream in(png, std::ios::binary);
    char magic[8] = {};
    in.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG");
    EXPECT_EQ(run_cli("chart " + spec + " --out " + png).status, 2) << "an existing file is not overwritten";
    EXPECT_EQ(run_cli("chart " + spec + " --out " + png + " --force").status, 0);
    for (const char* bad : {R"({"series": 1})", R"({"series": ["a"], "groups": [{"label": "g", "bars": [{"label": "p", "segments": [1, 2]}]}]})",
                            R"({"series": ["a"], "groups": [{"label": "g", "bars": [{"label": "p", "segments": [-1]}]}]})", "{not json"}) {
        const auto f = write("bad.json", bad);
        CliRun b = run_cli("chart " + f + " --out " + (dir_ / "bad.png").string());
        EXPECT_EQ(b.status, 2) << bad;
        EXPECT_EQ(std::count(b.err.begin(), b.err.end(), '\n'), 1) << b.err;
        EXPECT_EQ(b.err.rfind("kdskip: error: ", 0), 0u) << b.err;
    }
}

TEST_F(Cli, BuildWithParaViewPresetAndHumanSummary) {
    auto tf = write("ramp.json", R"([{"Name": "ramp", "Points": [30, 0, 0.5, 0, 200, 1, 0.5, 0]}])");
    CliRun r = run_cli("build " + volume_ + " --tf " + tf);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("leaves"), std::string::npos);
    EXPECT_NE(r.out.find("removed"), std::string::npos);
    CliRun empty = run_cli("build " + volume_ + " --alpha-range 300:400 --json");
    ASSERT_EQ(empty.status, 0) << empty.err;
    auto j = nlohmann::json::parse(empty.out);
    EXPECT_TRUE(j["root"].is_null());
    EXPECT_TRUE(j["nodes"].empty());
}

TEST_F(Cli, InfoPrintsDimsTypeRangeHistogram) {
    CliRun r = run_cli("info " + volume_);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("48 x 40 x 36"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("uint8"), std::string::npos);
    EXPECT_NE(r.out.find("value range"), std::string::npos);
    EXPECT_NE(r.out.find("histogram"), std::string::npos);
}

// Each bad input: exit status 2, nothing on stdout, exactly one line on
// stderr starting "kdskip: error: ".
TEST_F(Cli, BadInputGivesOneLineAndStatusTwo) {
    const std::string v = volume_;
    const std::string good_tf = write("good.json", R"([{"Points": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}])");
    const std::string truncated = write("trunc_48x40x36_uint8.raw", std::string(100, '\0'));
    const std::string longer = write("long_4x4x4_uint8.raw", std::string(65, '\0'));
    const std::string zero = write("zero_0x4x4_uint8.raw", "");
    const std::string absurd = write("absurd_99999999x99999999x99999999_uint8.raw", "abc");
    const std::string badtype = write("bad_4x4x4_uint7.raw", std::string(64, '\0'));
    const std::string noname = write("plain.dat", std::string(64, '\0'));
    const std::string badgz = write("broken_4x4x4_uint8.raw.gz", "\x1f\x8b\x08\x00garbage-garbage");
    const std::string nrrd = write("bad.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4\nencoding: raw\n\n");
    const std::string nii = write("bad.nii", std::string(100, 'x'));
    const std::string emptyjson = write("empty.json", "");
    const std::string malformed = write("malformed.json", "[{\"Points\": [0, 1,");
    const std::string odd = write("odd.json", R"([{"Points": [0, 1, 0.5]}])");
    const std::vector<std::string> cases = {
        "build " + dir_.string() + "/missing_4x4x4_uint8.raw --alpha-range 1:2",
        "build " + dir_.string() + " --alpha-range 1:2",
        "build " + truncated + " --alpha-range 1:2",
        "build " + longer + " --alpha-range 1:2",
        "build " + zero + " --alpha-range 1:2",
        "build " + absurd + " --alpha-range 1:2",
        "build " + badtype + " --alpha-range 1:2",
        "build " + noname + " --alpha-range 1:2",
        "build " + noname + " --dims 4,4 --type uint8 --alpha-range 1:2",
        "build " + noname + " --dims 4,4,4 --type uint9 --alpha-range 1:2",
        "build " + noname + " --dims 4,4,-4 --type uint8 --alpha-range 1:2",
        "build " + badgz + " --alpha-range 1:2",
        "build " + nrrd + " --alpha-range 1:2",
        "build " + nii + " --alpha-range 1:2",
        "build " + v + " --tf " + emptyjson,
        "build " + v + " --tf " + malformed,
        "build " + v + " --tf " + odd,
        "build " + v + " --tf " + dir_.string() + "/nope.json",
        "build " + v + " --tf " + good_tf + " --tf-name missing",
        "build " + v + " --alpha-range 5:1",
        "build " + v + " --alpha-range x:1",
        "build " + v + " --alpha-range 5",
        "build " + v,
        "build " + v + " --alpha-range 1:2 --tf " + good_tf,
        "build " + v + " --alpha-range 1:2 --dl 0",
        "build " + v + " --alpha-range 1:2 --leaf-div -1",
        "build " + v + " --alpha-range 1:2 --gain-div 0",
        "build " + v + " --alpha-range 1:2 --threads 0",
        "build " + v + " --alpha-range 1:2 --threads -2",
        "build " + v + " --alpha-range 1:2 --repeat 0",
        "build " + v + " --alpha-range 1:2 --dl abc",
        "build " + v + " --alpha-range 1:2 --builder fastest",
        "build " + v + " --alpha-range 1:2 --mode cells",
        "build " + v + " --alpha-range 1:2 --bogus",
        "info " + dir_.string() + "/missing.raw",
        "frobnicate",
        "",
    };
    for (const auto& args : cases) {
        CliRun r = run_cli(args);
        EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
        EXPECT_EQ(r.out, "") << args;
        EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
    }
}

// --threads above kMaxThreads (it once crashed inside the OpenMP runtime) is
// a one-line error in every command that takes it, before any output; the
// most is accepted and builds the same tree as one thread.
TEST_F(Cli, TooManyThreadsIsOneLineError) {
    const std::string out = dir_.string() + "/out";
    for (const int threads : {kMaxThreads + 1, 50000, 100000}) {
        const std::string t = " --threads " + std::to_string(threads);
        for (const std::string& args : {"build " + volume_ + " --alpha-range 40:255" + t,
                                        "render " + volume_ + " --alpha-range 40:255 --size 8x8 --out " + out + ".png" + t,
                                        "bench " + volume_ + " --alpha-range 40:255 --repeat 1" + t, "demo" + t,
                                        "resample " + volume_ + " " + out + "_8x8x8_uint8.raw --dims 8,8,8" + t}) {
            const CliRun r = run_cli(args);
            EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
            EXPECT_EQ(r.out, "") << args;
            EXPECT_EQ(r.err, "kdskip: error: --threads must be at most " + std::to_string(kMaxThreads) + ", got " +
                                 std::to_string(threads) + "\n")
                << args;
        }
    }
    EXPECT_FALSE(std::filesystem::exists(out + ".png"));
    EXPECT_FALSE(std::filesystem::exists(out + "_8x8x8_uint8.raw"));
    const CliRun most = run_cli("build " + volume_ + " --alpha-range 40:255 --json --threads " + std::to_string(kMaxThreads));
    ASSERT_EQ(most.status, 0) << most.err;
    const CliRun one = run_cli("build " + volume_ + " --alpha-range 40:255 --json --threads 1");
    ASSERT_EQ(one.status, 0) << one.err;
    EXPECT_EQ(nlohmann::json::parse(most.out)["leaves"], nlohmann::json::parse(one.out)["leaves"]);
}

// --tf-range: a ParaView-style preset normalised to [0, 1] is spread over the
// volume's values by default (auto = data for such presets), as ParaView
// applies it; `preset` takes its points as they are.
TEST_F(Cli, TfRangeSpreadsNormalisedPresetsOverTheData) {
    const Volume vol = load_volume(volume_);
    const auto values = value_range(vol);
    ASSERT_TRUE(values);
    const double lo = (*values)[0], hi = (*values)[1];
    auto at = [&](double t) { return std::to_string(lo + t * (hi - lo)); };
    const std::string unit = write("unit.json", R"([{"Name": "Unit", "ColorSpace": "RGB", "NanColor": [1, 0, 0],
        "Points": [0, 0, 0.5, 0, 0.5, 0, 0.5, 0, 1, 1, 0.5, 0], "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]}])");
    const std::string absolute = write("abs.json", "[{\"Name\": \"Abs\", \"Points\": [" + at(0) + ", 0, 0.5, 0, " +
                                                       at(0.5) + ", 0, 0.5, 0, " + at(1) + ", 1, 0.5, 0]}]");
    auto leaves = [&](const std::string& args) {
        CliRun r = run_cli("build " + volume_ + " --json " + args);
        EXPECT_EQ(r.status, 0) << args << "\n" << r.err;
        return r.status == 0 ? nlohmann::json::parse(r.out)["leaves"] : nlohmann::json();
    };
    const auto expected = leaves("--tf " + absolute);
    ASSERT_FALSE(expected.empty());
    EXPECT_EQ(leaves("--tf " + unit), expected) << "auto";
    EXPECT_EQ(leaves("--tf " + unit + " --tf-range data"), expected);
    EXPECT_EQ(leaves("--tf " + absolute + " --tf-range data"), expected) << "data keeps an already spread preset";
    EXPECT_EQ(leaves("--tf " + unit + " --tf-range " + at(0) + ":" + at(1)), expected);
    EXPECT_NE(leaves("--tf " + unit + " --tf-range preset"), expected);
    EXPECT_EQ(leaves("--tf " + absolute + " --tf-range preset"), expected);
    // Preset names are matched ignoring case.
    EXPECT_EQ(leaves("--tf " + unit + " --tf-name unit"), expected);
    for (const std::string& bad : {"--tf " + unit + " --tf-range nope", "--tf " + unit + " --tf-range 5:1",
                                   std::string("--tf-range data --alpha-range 1:2")}) {
        CliRun r = run_cli("build " + volume_ + " " + bad);
        EXPECT_EQ(r.status, 2) << bad;
        EXPECT_NE(r.err.find("--tf-range"), std::string::npos) << bad << ": " << r.err;
    }
    // render and bench take it too.
    CliRun render = run_cli("render " + volume_ + " --tf " + unit + " --tf-range data --size 16x16 --out " +
                            (dir_ / "u.png").string());
    EXPECT_EQ(render.status, 0) << render.err;
    CliRun bench = run_cli("bench " + volume_ + " --tf " + unit + " --tf-range preset --builders fast --repeat 1 --json");
    EXPECT_EQ(bench.status, 0) << bench.err;
}

TEST_F(Cli, PresetErrorsListThePresets) {
    const std::string tf = write("two.json", R"([{"Name": "Cool to Warm", "RGBPoints": [0, 0, 0, 1, 1, 1, 0, 0]},
        {"Name": "Bone", "Points": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}])");
    for (const std::string& extra : {std::string(), std::string(" --tf-name bones")}) {
        CliRun r = run_cli("build " + volume_ + " --tf " + tf + extra);
        EXPECT_EQ(r.status, 2) << extra;
        EXPECT_NE(r.err.find(R"("Cool to Warm" (colour only), "Bone" (opacity))"), std::string::npos) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    }
    EXPECT_EQ(run_cli("build " + volume_ + " --tf " + tf + " --tf-name BONE").status, 0);
}

// A TF that makes nothing (or everything) visible is allowed, with a warning.
TEST_F(Cli, WarnsWhenTheTfMakesNothingOrEverythingVisible) {
    const auto values = value_range(load_volume(volume_));
    ASSERT_TRUE(values);
    CliRun none = run_cli("build " + volume_ + " --alpha-range 300:400 --json");
    EXPECT_EQ(none.status, 0) << none.err;
    EXPECT_EQ(none.err.rfind("kdskip: warning: ", 0), 0u) << none.err;
    EXPECT_NE(none.err.find("300..400"), std::string::npos) << none.err;
    EXPECT_NE(none.err.find("volume's values 0.." + std::to_string(int((*values)[1]))), std::string::npos) << none.err;
    EXPECT_EQ(std::count(none.err.begin(), none.err.end(), '\n'), 1) << none.err;
    CliRun all = run_cli("build " + volume_ + " --alpha-range -10:1000");
    EXPECT_EQ(all.status, 0) << all.err;
    EXPECT_NE(all.err.find("every voxel"), std::string::npos) << all.err;
    CliRun render = run_cli("render " + volume_ + " --alpha-range 300:400 --size 8x8 --out " + (dir_ / "n.png").string());
    EXPECT_EQ(render.status, 0) << render.err;
    EXPECT_NE(render.err.find("nothing visible"), std::string::npos) << render.err;
    CliRun fine = run_cli("build " + volume_ + " --alpha-range 40:255");
    EXPECT_EQ(fine.err, "");
}

// --dims X,Y,Z or XxYxZ with --type wherever a volume is read.
TEST_F(Cli, DimsAndTypeEverywhereAVolumeIsRead) {
    const std::string plain = (dir_ / "plain.dat").string();
    std::filesystem::copy_file(volume_, plain);
    CliRun named = run_cli("build " + volume_ + " --alpha-range 40:255 --json");
    ASSERT_EQ(named.status, 0) << named.err;
    for (const char* dims : {"48,40,36", "48x40x36"}) {
        CliRun r = run_cli("build " + plain + " --dims " + dims + " --type uint8 --alpha-range 40:255 --json");
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(nlohmann::json::parse(r.out)["leaves"], nlohmann::json::parse(named.out)["leaves"]);
    }
    EXPECT_EQ(run_cli("info " + plain + " --dims 48x40x36 --type uint8").status, 0);
    EXPECT_EQ(run_cli("render " + plain + " --dims 48x40x36 --type uint8 --alpha-range 40:255 --size 8x8 --out " +
                      (dir_ / "p.png").string())
                  .status,
              0);
    CliRun bench = run_cli("bench " + plain + " --dims 48x40x36 --type uint8 --alpha-range 40:255 --builders fast "
                           "--repeat 1 --json");
    EXPECT_EQ(bench.status, 0) << bench.err;
    const std::string out = (dir_ / "half_24x20x18_uint8.raw").string();
    CliRun resample = run_cli("resample " + plain + " " + out + " --in-dims 48,40,36 --in-type uint8 --dims 24x20x18");
    EXPECT_EQ(resample.status, 0) << resample.err;
    // Without them, the error says how to give them.
    CliRun missing = run_cli("build " + plain + " --alpha-range 40:255");
    EXPECT_EQ(missing.status, 2);
    EXPECT_NE(missing.err.find("--dims X,Y,Z --type T"), std::string::npos) << missing.err;
    for (const char* bad : {"--dims 48x40 --type uint8", "--dims 48x40,36 --type uint8", "--dims 48x40x36"}) {
        CliRun r = run_cli("build " + plain + " --alpha-range 40:255 " + bad);
        EXPECT_EQ(r.status, 2) << bad;
        EXPECT_NE(r.err.find("--dims"), std::string::npos) << bad << ": " << r.err;
    }
}

// --out is checked before any work.
TEST_F(Cli, RenderChecksItsOutputFirst) {
    const std::string args = "render " + volume_ + " --alpha-range 40:255 --size 8x8 --out ";
    struct Case {
        std::string out, word;
    };
    std::filesystem::create_directories(dir_ / "sub");
    for (const Case& c : {Case{(dir_ / "e0.jpg").string(), ".png"}, Case{(dir_ / "no" / "e0.png").string(), "no such folder"},
                          Case{(dir_ / "sub").string(), ".png"}, Case{(dir_ / "e0").string(), ".png"}}) {
        CliRun r = run_cli(args + c.out);
        EXPECT_EQ(r.status, 2) << c.out;
        EXPECT_NE(r.err.find(c.word), std::string::npos) << c.out << ": " << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_FALSE(std::filesystem::exists(c.out) && !std::filesystem::is_directory(c.out)) << c.out;
    }
    // Checked before the volume is read: a missing volume is not what it reports.
    CliRun first = run_cli("render " + (dir_ / "missing_4x4x4_uint8.raw").string() + " --alpha-range 1:2 --out " +
                           (dir_ / "x.jpg").string());
    EXPECT_NE(first.err.find(".png"), std::string::npos) << first.err;
    EXPECT_EQ(run_cli(args + (dir_ / "UPPER.PNG").string()).status, 0);
}

TEST_F(Cli, UnknownCommandsGetTheClosestOne) {
    CliRun r = run_cli("biuld " + volume_);
    EXPECT_EQ(r.status, 2);
    EXPECT_EQ(r.err, "kdskip: error: unknown command \"biuld\"; did you mean \"build\"?\n");
    CliRun far = run_cli("frobnicate");
    EXPECT_EQ(far.status, 2);
    EXPECT_NE(far.err.find("commands: build"), std::string::npos) << far.err;
    EXPECT_NE(run_cli("rendr").err.find("did you mean \"render\"?"), std::string::npos);
}

// Every --help shows the choices (from the library's lists) and defaults.
TEST_F(Cli, HelpShowsChoicesAndDefaults) {
    CliRun render = run_cli("render --help");
    ASSERT_EQ(render.status, 0) << render.err;
    std::string builders;
    for (const auto& b : builder_names()) builders += (builders.empty() ? "" : ",") + b;
    // CLI11 shows "--builder TEXT:{ser,...}=fast": the choices, then the default.
    EXPECT_NE(render.out.find("{" + builders + "}=" + std::string(kDefaultBuilder)), std::string::npos) << render.out;
    EXPECT_NE(render.out.find("{none,kdtree,grid,hybrid}=" + std::string(skip_name(kDefaultSkip))), std::string::npos)
        << render.out;
    EXPECT_NE(render.out.find("data|preset|auto|LO:HI=auto"), std::string::npos) << render.out;
    CliRun build = run_cli("build --help");
    EXPECT_NE(build.out.find("{voxel,cell,label}=" + std::string(mode_name(kDefaultMode))), std::string::npos) << build.out;
    EXPECT_NE(build.out.find("{" + builders + "}=" + std::string(kDefaultBuilder)), std::string::npos) << build.out;
    for (const char* cmd : {"bench", "resample", "info"}) {
        CliRun h = run_cli(std::string(cmd) + " --help");
        EXPECT_NE(h.out.find("dims"), std::string::npos) << cmd;
        EXPECT_NE(h.out.find("type"), std::string::npos) << cmd;
    }
}

TEST_F(Cli, DemoRunsAndAgrees) {
    CliRun r = run_cli("demo --threads 2");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("same tree"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace kdskip
