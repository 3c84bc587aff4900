// SPDX-License-Identifier: Apache-2.0
// kdskip-mpi under mpirun (label "mpi"; skipped where CMake found no MPI,
// and in sanitizer builds, where OpenMPI's own leaks fail every run):
//  - render: the PNG equals `kdskip render`'s within 1/255 per channel, for
//    1, 2, 3, 4 and 8 processes, several volumes, TFs and cameras (inside
//    the volume, axis-aligned with samples on the brick planes), files read
//    in bricks (raw, NRRD) and scattered by rank 0 (gzip);
//  - build: the tree as docs/distributed.md defines it (per brick the spec's
//    tree of the brick's cells; together, exactly the occupied cells of the
//    single-process tree);
//  - a rank that cannot read its brick: every rank exits, one error line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "mpi/bricks.hpp"
#include "test_util.hpp"
#include "tools/png.hpp"

namespace kdskip {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;

#if defined(KDSKIP_MPI_PATH) && defined(KDSKIP_MPIEXEC)
constexpr bool kHaveMpi = true;
#else
constexpr bool kHaveMpi = false;
#define KDSKIP_MPI_PATH ""
#define KDSKIP_MPIEXEC ""
#endif

#define REQUIRE_MPI()                                                                      \
    if (!kHaveMpi) GTEST_SKIP() << "kdskip-mpi not built (no MPI, or a sanitizer build)"

CliRun run(const std::string& cmd) {
    static int counter = 0;
    const fs::path err = fs::temp_directory_path() / ("kdskip_mpi_err_" + std::to_string(::getpid()) + "_" +
                                                      std::to_string(counter++));
    CliRun r;
    FILE* pipe = ::popen((cmd + " 2>" + err.string() + " </dev/null").c_str(), "r");
    std::array<char, 4096> buf;
    std::size_t n;
    while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
    const int raw = ::pclose(pipe);
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
    std::ifstream e(err);
    r.err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
    fs::remove(err);
    return r;
}

// kdskip-mpi on `ranks` processes (a hang ends after 120 s, as a failure).
CliRun mpirun(int ranks, const std::string& args, const std::string& env = "") {
    return run(env + " timeout 120 " + std::string(KDSKIP_MPIEXEC) +
               // (as root in CI containers; more ranks than cores; no
               // cross-memory attach, which containers often forbid)
               " --allow-run-as-root --oversubscribe --bind-to none --mca btl_vader_single_copy_mechanism none -n " +
               std::to_string(ranks) + " " +
               KDSKIP_MPI_PATH + " " + args);
}

class Mpi : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("kdskip_mpi_" + std::to_string(::getpid()));
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string save(const Volume& v, const std::string& name) {
        const fs::path p = dir_ / name;
        save_volume(v, p, true);
        return p.string();
    }
    std::string tf_file(const std::string& json) {
        const fs::path p = dir_ / ("tf" + std::to_string(tfs_++) + ".json");
        std::ofstream(p) << json;
        return p.string();
    }
    // kdskip render's PNG and kdskip-mpi render's for each rank count:
    // within 1/255 per channel, and the image not black.
    // `mpi_args`: kdskip-mpi's alone (--repeat, --alternate).
    void compare(const std::string& volume, const std::string& args, std::vector<int> ranks,
                 const std::string& mpi_args = "") {
        if (testing::quick()) ranks = {ranks.back()};  // (the baseline-SIMD rerun: the largest count only)
        const std::string want = (dir_ / "want.png").string();
        const CliRun single = testing::run_cli("render " + volume + " " + args + " --threads 1 --force --out " + want);
        ASSERT_EQ(single.status, 0) << single.err;
        const png::Pixels a = png::read_png(want);
        int lit = 0;
        for (std::size_t i = 0; i < a.rgba.size(); i += 4) lit += a.rgba[i] + a.rgba[i + 1] + a.rgba[i + 2] > 0;
        ASSERT_GT(lit, 50) << args << ": the reference image is (nearly) black; the case tests nothing";
        for (int p : ranks) {
            const std::string got = (dir_ / ("got" + std::to_string(p) + ".png")).string();
            const CliRun r = mpirun(p, "render " + volume + " " + args + " " + mpi_args + " --force --json --out " + got);
            ASSERT_EQ(r.status, 0) << p << " ranks: " << r.err;
            const auto j = nlohmann::json::parse(r.out);
            EXPECT_EQ(j["ranks"], p);
            EXPECT_EQ(j["rank_render_ms"].size(), std::size_t(p));
            EXPECT_EQ(j["rank_composite_ms"].size(), std::size_t(p));
            const png::Pixels b = png::read_png(got);
            ASSERT_EQ(a.rgba.size(), b.rgba.size());
            int worst = 0, differ = 0;
            for (std::size_t i = 0; i < a.rgba.size(); ++i) {
                const int d = std::abs(int(a.rgba[i]) - int(b.rgba[i]));
                worst = std::max(worst, d);
                differ += d > 0;
            }
            EXPECT_LE(worst, 1) << args << ", " << p << " ranks (" << differ << " channels differ)";
        }
    }
    fs::path dir_;
    int tfs_ = 0;
};

const char* kSmooth = R"([{"Name": "s", "Points": [0, 0, 0.5, 0, 0.3, 0.08, 0.5, 0, 0.7, 0.02, 0.5, 0, 1, 0.1, 0.5, 0],
  "RGBPoints": [0, 1, 0.2, 0.1, 0.5, 0.2, 1, 0.3, 1, 0.9, 0.9, 1]}])";
const char* kDense = R"([{"Name": "d", "Points": [0, 0, 0.5, 0, 0.2, 0.3, 0.5, 0, 1, 0.35, 0.5, 0],
  "RGBPoints": [0, 1, 0.5, 0.1, 1, 0.2, 0.6, 1]}])";

TEST_F(Mpi, RenderEqualsSingleProcess) {
    REQUIRE_MPI();
    const std::string blobs = save(procedural::sparse_blobs({48, 40, 36}, 16, 2), "blobs_48x40x36_uint8.raw");
    compare(blobs, "--tf " + tf_file(kSmooth) + " --size 64x56", {1, 2, 3, 4, 8});
    // Opaque (alpha range), the camera inside the volume.
    compare(blobs, "--alpha-range 60:255 --camera 50,20,0.3 --size 48x48 --shading", {2, 3});
}

TEST_F(Mpi, RenderHardCases) {
    REQUIRE_MPI();
    // Dense values where rays creep past opacity 0.99 inside back bricks;
    // orthographic axis-aligned with step 1: samples on the brick planes.
    const std::string dense =
        save(procedural::random({34, 30, 28}, ScalarType::UInt16, 0.6, 100, 4000, 0, 5), "dense.nrrd");
    compare(dense, "--tf " + tf_file(kDense) + " --size 48x40 --camera 0,0 --ortho --step 1", {2, 4, 8});
    compare(dense, "--tf " + tf_file(kDense) + " --size 48x40 --camera 90,0,0.2 --skip kdtree", {3});
    // gzip: rank 0 reads and scatters; transparent background.
    const std::string gz = save(procedural::sparse_blobs({40, 36, 30}, 12, 6), "gz_40x36x30_uint8.raw.gz");
    compare(gz, "--tf " + tf_file(kSmooth) + " --size 40x40 --camera 0,90 --transparent", {3});
}

TEST_F(Mpi, RenderRealVolume) {
    REQUIRE_MPI();
    const fs::path v = testing::shared_data() / "engine_256x256x128_uint8.raw";
    if (!fs::exists(v)) GTEST_SKIP() << v << " not present";
    compare(v.string(), "--tf " + std::string(KDSKIP_SOURCE_DIR) + "/docs/tf/engine.json --size 96x96", {4});
}

TEST_F(Mpi, RepeatAlternateKeepsTheImage) {
    REQUIRE_MPI();
    const std::string blobs = save(procedural::sparse_blobs({48, 40, 36}, 16, 2), "rep_48x40x36_uint8.raw");
    // Frames under 120:255, 30:255, 120:255, then the image's: 30:255.
    compare(blobs, "--alpha-range 30:255 --size 40x40", {3}, "--repeat 3 --alternate 120:255");
}

// Occupancy of the grid of `mode` under an alpha range, directly.
std::vector<char> occupancy(const Volume& v, Mode mode, double lo, double hi, Dims& grid) {
    const std::int64_t c = mode == Mode::Cell ? 1 : 0;
    const Dims& d = v.dims();
    grid = {d[0] - c, d[1] - c, d[2] - c};
    std::vector<char> occ(std::size_t(grid[0] * grid[1] * grid[2]));
    for (std::int64_t z = 0; z < grid[2]; ++z)
        for (std::int64_t y = 0; y < grid[1]; ++y)
            for (std::int64_t x = 0; x < grid[0]; ++x) {
                double mn = v.value(x, y, z), mx = mn;
                for (int k = 0; k < (c ? 8 : 1); ++k) {
                    const double w = v.value(x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1));
                    mn = std::min(mn, w);
                    mx = std::max(mx, w);
                }
                occ[std::size_t((z * grid[1] + y) * grid[0] + x)] = mx >= lo && mn <= hi;
            }
    return occ;
}

Box box_of(const nlohmann::json& j) {
    Box b;
    for (std::size_t a = 0; a < 3; ++a) {
        b.lo[a] = j[a].get<std::int32_t>();
        b.hi[a] = j[a + 3].get<std::int32_t>();
    }
    return b;
}

TEST_F(Mpi, BuildGathersTheBricksTrees) {
    REQUIRE_MPI();
    const Volume blobs = procedural::sparse_blobs({45, 38, 33}, 12, 4);
    const std::string path = save(blobs, "b_45x38x33_uint8.raw");
    for (Mode mode : {Mode::Voxel, Mode::Cell}) {
        Dims grid;
        const std::vector<char> occ = occupancy(blobs, mode, 40, 255, grid);
        std::int64_t occupied = 0;
        for (char o : occ) occupied += o;
        const CliRun single = testing::run_cli("build " + path + " --alpha-range 40:255 --json --mode " +
                                               std::string(mode_name(mode)));
        ASSERT_EQ(single.status, 0) << single.err;
        ASSERT_EQ(nlohmann::json::parse(single.out)["occupied"].get<std::int64_t>(), occupied);
        for (int p : testing::quick() ? std::vector<int>{3} : std::vector<int>{1, 2, 3, 4, 8}) {
            const CliRun r = mpirun(p, "build " + path + " --alpha-range 40:255 --json --mode " +
                                           std::string(mode_name(mode)));
            ASSERT_EQ(r.status, 0) << r.err;
            const auto j = nlohmann::json::parse(r.out);
            const mpi::Bricks bricks = mpi::bisect(grid, p);
            ASSERT_EQ(j["bricks"].size(), std::size_t(p));
            EXPECT_EQ(j["occupied"].get<std::int64_t>(), occupied) << p;
            // Per brick: the leaves inside it are the spec's tree of the
            // brick's cells (its voxels cropped, built alone), moved.
            std::vector<Box> leaves;
            for (const auto& l : j["leaves"]) leaves.push_back(box_of(l));
            std::size_t next = 0;
            for (int b = 0; b < p; ++b) {
                const Box& own = bricks.boxes[std::size_t(b)];
                EXPECT_EQ(box_of(j["bricks"][std::size_t(b)]["box"]), own);
                const std::int64_t c = mode == Mode::Cell ? 1 : 0;
                Dims lo{own.lo[0], own.lo[1], own.lo[2]}, n{own.extent(0) + c, own.extent(1) + c, own.extent(2) + c};
                std::vector<std::byte> bytes(std::size_t(n[0] * n[1] * n[2]));
                for (std::int64_t z = 0; z < n[2]; ++z)
                    for (std::int64_t y = 0; y < n[1]; ++y)
                        for (std::int64_t x = 0; x < n[0]; ++x)
                            bytes[std::size_t((z * n[1] + y) * n[0] + x)] =
                                std::byte(blobs.value(lo[0] + x, lo[1] + y, lo[2] + z));
                const Volume part(n, ScalarType::UInt8, std::move(bytes));
                const Tree local = reference::build(part, TransferFunction::alpha_range(40, 255), mode, TreeParams{});
                for (Box want : local.leaves) {
                    for (std::size_t a = 0; a < 3; ++a) {
                        want.lo[a] += own.lo[a];
                        want.hi[a] += own.lo[a];
                    }
                    ASSERT_LT(next, leaves.size());
                    EXPECT_EQ(leaves[next], want) << "brick " << b << " of " << p;
                    ++next;
                }
            }
            EXPECT_EQ(next, leaves.size());
            // Together: every occupied cell in exactly one leaf, as in the
            // single-process tree; leaves tight.
            std::vector<int> covered(occ.size());
            for (const Box& l : leaves)
                for (std::int32_t z = l.lo[2]; z < l.hi[2]; ++z)
                    for (std::int32_t y = l.lo[1]; y < l.hi[1]; ++y)
                        for (std::int32_t x = l.lo[0]; x < l.hi[0]; ++x)
                            ++covered[std::size_t((z * grid[1] + y) * grid[0] + x)];
            for (std::size_t i = 0; i < occ.size(); ++i) {
                EXPECT_LE(covered[i], 1);
                if (occ[i]) {
                    ASSERT_EQ(covered[i], 1) << "occupied cell " << i << " not in one leaf";
                }
            }
        }
    }
}

TEST_F(Mpi, ARankThatCannotReadItsBrickStopsEveryRank) {
    REQUIRE_MPI();
    const std::string path = save(procedural::sparse_blobs({30, 30, 30}, 6, 1), "f_30x30x30_uint8.raw");
    const CliRun r = mpirun(3, "build " + path + " --alpha-range 40:255", "KDSKIP_MPI_TEST_FAIL_READ=2");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("kdskip-mpi: error: rank 2: "), std::string::npos) << r.err;
    std::size_t lines = 0;
    for (std::size_t at = 0; (at = r.err.find("kdskip-mpi: error:", at)) != std::string::npos; ++at) ++lines;
    EXPECT_EQ(lines, 1u) << r.err;
    // A file shorter than its voxels: every rank finds it, one line.
    const fs::path cut = dir_ / "cut_40x40x40_uint8.raw";
    fs::copy_file(path, cut);
    const std::string out = (dir_ / "x.png").string();
    const CliRun c = mpirun(4, "render " + cut.string() + " --alpha-range 40:255 --out " + out);
    EXPECT_EQ(c.status, 2);
    EXPECT_EQ(c.err.find("kdskip-mpi: error:"), c.err.rfind("kdskip-mpi: error:")) << c.err;
    EXPECT_NE(c.err.find("kdskip-mpi: error:"), std::string::npos) << c.err;
    EXPECT_FALSE(fs::exists(out));
    // An error every rank shares names no rank (docs/distributed.md): it
    // reads as the kdskip CLI's line for the same input.
    EXPECT_NE(c.err.find("kdskip-mpi: error: " + cut.string() + ": "), std::string::npos) << c.err;
    EXPECT_EQ(c.err.find("rank "), std::string::npos) << c.err;
    const CliRun empty = mpirun(2, "build " + path + " --alpha-range 40:255 --threads ''");
    EXPECT_EQ(empty.status, 2);
    EXPECT_NE(empty.err.find("kdskip-mpi: error: --threads: an empty value"), std::string::npos) << empty.err;
}

}  // namespace
}  // namespace kdskip
