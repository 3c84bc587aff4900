// SPDX-License-Identifier: Apache-2.0
// The output contract (docs/reliability.md, "Outputs and interruption"):
// every file is written whole or not at all (util/atomic_file.hpp), only
// regular files are replaced, and SIGINT/SIGTERM stop bench, resample and
// render cleanly (exit 130/143, no temporary or half files, bench's finished
// measurements kept). Also the JSON of non-UTF-8 names, bench --merge's
// machine checks and one-line errors.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "kdskip/error.hpp"
#include "kdskip/io.hpp"
#include "kdskip/reference.hpp"
#include "kdskip/tree.hpp"
#include "test_util.hpp"
#include "tools/png.hpp"
#include "util/atomic_file.hpp"

namespace kdskip {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;
using testing::run_cli;

std::string read_text(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The temporary files AtomicFile leaves while writing (".NAME.tmp-PID-N").
std::vector<std::string> temporaries_in(const fs::path& dir) {
    std::vector<std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.path().filename().string().find(".tmp-") != std::string::npos) out.push_back(e.path().string());
    return out;
}

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

class Outputs : public testing::TempDirTest {
protected:
    // Special files at dir_/NAME that no writer may replace or remove: a
    // FIFO, a socket, a directory, a symbolic link to a regular file, and
    // (where the test may make one: as root) a character device like
    // /dev/null. Returns them with the words their error names.
    std::vector<std::pair<fs::path, std::string>> special_files() const {
        std::vector<std::pair<fs::path, std::string>> out;
        const fs::path fifo = dir_ / "fifo";
        EXPECT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
        out.emplace_back(fifo, "is a FIFO");
        const fs::path socket_path = dir_ / "socket";
        const int sock = ::socket(AF_UNIX, SOCK_STREAM, 0);
        sockaddr_un addr{};
        addr.sun_family = AF_UNIX;
        std::strncpy(addr.sun_path, socket_path.c_str(), sizeof addr.sun_path - 1);
        if (socket_path.string().size() < sizeof addr.sun_path &&
            ::bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0)
            out.emplace_back(socket_path, "is a socket");
        ::close(sock);
        fs::create_directory(dir_ / "folder");
        out.emplace_back(dir_ / "folder", "is a directory");
        const std::string target = write("target.txt", "the link's target");
        fs::create_symlink(target, dir_ / "link");
        out.emplace_back(dir_ / "link", "is a symbolic link");
        const fs::path device = dir_ / "device";
        if (::mknod(device.c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) out.emplace_back(device, "is a character device");
        return out;
    }
    // Every special file is still what it was.
    void expect_untouched(const std::vector<std::pair<fs::path, std::string>>& files) const {
        for (const auto& [path, kind] : files) {
            std::error_code ec;
            const auto st = fs::symlink_status(path, ec);
            EXPECT_TRUE(fs::exists(st)) << path << " was removed";
            EXPECT_FALSE(fs::is_regular_file(st)) << path << " was replaced by a file";
        }
        EXPECT_EQ(read_text(dir_ / "target.txt"), "the link's target");
        EXPECT_EQ(temporaries_in(dir_), std::vector<std::string>{});
    }
};

TEST_F(Outputs, AtomicFileWritesWholeFilesAndReplacesOnlyWithOverwrite) {
    const fs::path p = dir_ / "a.txt";
    write_file_atomically(p, "first", false);
    EXPECT_EQ(read_text(p), "first");
    EXPECT_NE(error_of([&] { write_file_atomically(p, "second", false); }).find("already exists, not overwritten"),
              std::string::npos);
    EXPECT_EQ(read_text(p), "first");
    write_file_atomically(p, "second", true);
    EXPECT_EQ(read_text(p), "second");
    // More than the buffer, in pieces.
    std::string big(300000, 'x');
    for (std::size_t i = 0; i < big.size(); ++i) big[i] = char('a' + i % 26);
    {
        AtomicFile f(p, true);
        for (std::size_t i = 0; i < big.size(); i += 7000) f.write(big.substr(i, 7000));
        EXPECT_EQ(read_text(p), "second") << "the target changes only at commit";
        EXPECT_TRUE(fs::exists(f.temporary()));
        EXPECT_EQ(f.temporary().parent_path(), p.parent_path());
        f.commit();
    }
    EXPECT_EQ(read_text(p), big);
    EXPECT_EQ(temporaries_in(dir_), std::vector<std::string>{});
}

TEST_F(Outputs, AnAbandonedWriteLeavesTheOldFileAndNoTemporary) {
    const fs::path p = dir_ / "a.txt";
    write_file_atomically(p, "old", false);
    try {
        AtomicFile f(p, true);
        f.write("half of the new");
        throw std::runtime_error("the work failed");  // before commit()
    } catch (const std::runtime_error&) {
    }
    EXPECT_EQ(read_text(p), "old");
    EXPECT_EQ(temporaries_in(dir_), std::vector<std::string>{});
    // A new file abandoned: nothing at all.
    { AtomicFile f(dir_ / "never.txt", false); }
    EXPECT_FALSE(fs::exists(dir_ / "never.txt"));
    EXPECT_EQ(temporaries_in(dir_), std::vector<std::string>{});
}

TEST_F(Outputs, BadTargetsAreRefusedBeforeAnythingIsCreated) {
    EXPECT_NE(error_of([&] { check_output_file("", true); }).find("not a file name"), std::string::npos);
    EXPECT_NE(error_of([&] { check_output_file(dir_ / "sub/", true); }).find("not a file name"), std::string::npos);
    EXPECT_NE(error_of([&] { check_output_file(dir_ / "no" / "such" / "x.png", true); }).find("does not exist"),
              std::string::npos);
    EXPECT_FALSE(fs::exists(dir_ / "no"));
}

TEST_F(Outputs, SpecialFilesAreNeverReplacedOrRemoved) {
    const auto files = special_files();
    const std::vector<std::uint8_t> rgba(4 * 4 * 4, 200);
    for (const auto& [path, kind] : files) {
        for (bool overwrite : {false, true}) {
            const std::string e = error_of([&] { write_file_atomically(path, "x", overwrite); });
            EXPECT_NE(e.find(path.string() + ": " + kind), std::string::npos) << e;
            EXPECT_NE(error_of([&] { png::write_png(path, 4, 4, rgba.data(), overwrite); }).find(kind), std::string::npos);
            EXPECT_NE(error_of([&] { save_raw(Volume::zeros({2, 2, 2}, ScalarType::UInt8), path, overwrite); }).find(kind),
                      std::string::npos);
        }
        try {
            write_file_atomically(path, "x", true);
        } catch (const Error& e) {
            EXPECT_EQ(e.code(), ErrorCode::Io);
        }
    }
    expect_untouched(files);
}

// The defect of issue 12: `render/chart --out NODE --force` removed the node
// when the write failed. Now: one error line, exit 2, the node kept.
TEST_F(Outputs, CliRefusesSpecialOutputsWithOneErrorLine) {
    const auto files = special_files();
    const std::string volume = blobs({12, 10, 8}, 2, 1);
    const std::string spec =
        write("spec.json", R"({"series": ["a"], "groups": [{"label": "g", "bars": [{"label": "b", "segments": [1]}]}]})");
    for (const auto& [path, kind] : files)
        for (const std::string& args :
             {"render " + volume + " --alpha-range 1:255 --size 8x8 --force --out " + path.string(),
              "chart " + spec + " --force --out " + path.string(),
              "build " + volume + " --alpha-range 1:255 --force --save " + path.string(),
              "resample " + volume + " " + path.string() + " --dims 4,4,4"}) {
            const CliRun r = run_cli(args);
            EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
            EXPECT_EQ(r.err.rfind("kdskip: error: ", 0), 0u) << args << "\n" << r.err;
            EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
        }
    expect_untouched(files);
}

// bench --out checks every file it will write before the run.
TEST_F(Outputs, BenchRefusesASpecialFileInItsFolder) {
    const std::string volume = blobs({12, 10, 8}, 2, 1);
    const fs::path out = dir_ / "out";
    fs::create_directory(out);
    ASSERT_EQ(::mkfifo((out / "table.md").c_str(), 0600), 0);
    const CliRun r = run_cli("bench " + volume + " --alpha-range 1:255 --repeat 1 --builders ser --force --out " +
                             out.string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(r.err, "kdskip: error: " + (out / "table.md").string() + ": is a FIFO, not a regular file; not replaced\n");
    EXPECT_TRUE(fs::is_fifo(out / "table.md"));
    EXPECT_FALSE(fs::exists(out / "bench.json")) << "refused before the run";
}

TEST_F(Outputs, TreeSaveIsAtomicToo) {
    const Volume v = procedural::sparse_blobs({16, 16, 16}, 3, 2);
    const Tree t = reference::build(v, TransferFunction::alpha_range(40, 255), Mode::Voxel, TreeParams{});
    const fs::path p = dir_ / "t.kdt";
    write_file_atomically(p, "not a tree", false);
    EXPECT_NE(error_of([&] { t.save(p); }).find("already exists"), std::string::npos);
    EXPECT_EQ(read_text(p), "not a tree");
    t.save(p, true);
    EXPECT_EQ(Tree::load(p), t);
    EXPECT_EQ(temporaries_in(dir_), std::vector<std::string>{});
}

// A CLI run in the background, its stderr read as it comes.
class Background {
public:
    Background(const std::vector<std::string>& args, const fs::path& stdout_file) : args_(args) {
        args_.insert(args_.begin(), KDSKIP_CLI_PATH);
        // Everything the child needs is made before fork(): after it, only
        // async-signal-safe calls until exec.
        std::vector<char*> argv;
        for (auto& a : args_) argv.push_back(a.data());
        argv.push_back(nullptr);
        const std::string out_name = stdout_file.string();
        int fds[2];
        if (::pipe(fds) != 0) throw std::runtime_error("pipe");
        pid_ = ::fork();
        if (pid_ == 0) {
            ::dup2(fds[1], 2);
            const int out = ::open(out_name.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            ::dup2(out, 1);
            ::close(fds[0]);
            ::close(fds[1]);
            ::execv(argv[0], argv.data());
            ::_exit(127);
        }
        ::close(fds[1]);
        err_fd_ = fds[0];
    }
    ~Background() {
        if (pid_ > 0 && !status_) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
        if (err_fd_ >= 0) ::close(err_fd_);
    }
    Background(const Background&) = delete;
    Background& operator=(const Background&) = delete;

    // Reads stderr until it holds `text` (true), or the process ends or
    // `timeout` passes (false).
    bool wait_for(const std::string& text, std::chrono::seconds timeout) {
        const auto end = std::chrono::steady_clock::now() + timeout;
        while (err_.find(text) == std::string::npos)
            if (std::chrono::steady_clock::now() > end || !read_some(200)) return false;
        return true;
    }
    void signal(int sig) const { ::kill(pid_, sig); }
    // The exit status, or 128 + the signal that ended it; -1 on timeout.
    // Reads the rest of stderr.
    int wait_exit(std::chrono::seconds timeout) {
        const auto end = std::chrono::steady_clock::now() + timeout;
        while (!status_) {
            int raw = 0;
            if (::waitpid(pid_, &raw, WNOHANG) == pid_) {
                status_ = raw;
                break;
            }
            if (std::chrono::steady_clock::now() > end) return -1;
            read_some(100);
        }
        while (read_some(0)) {
        }
        return WIFEXITED(*status_) ? WEXITSTATUS(*status_) : 128 + WTERMSIG(*status_);
    }
    // Ended by exit(), not killed by the signal.
    bool exited() const { return status_ && WIFEXITED(*status_); }
    const std::string& err() const { return err_; }

private:
    // Waits up to `timeout_ms` for stderr; false at its end (or, without a
    // timeout, when nothing is there).
    bool read_some(int timeout_ms) {
        pollfd p{err_fd_, POLLIN, 0};
        const int ready = ::poll(&p, 1, timeout_ms);
        if (ready == 0) return timeout_ms > 0;
        if (ready < 0) return errno == EINTR;
        char buf[4096];
        const ::ssize_t n = ::read(err_fd_, buf, sizeof buf);
        if (n <= 0) return false;
        err_.append(buf, std::size_t(n));
        return true;
    }
    std::vector<std::string> args_;
    pid_t pid_ = -1;
    int err_fd_ = -1;
    std::string err_;
    std::optional<int> status_;
};

// Bounded waits, generous for a loaded 2-core machine and the sanitizers.
constexpr std::chrono::seconds kStartTimeout{300}, kStopTimeout{120};

std::size_t occurrences(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

const char* name_of(int sig) { return sig == SIGINT ? "SIGINT" : "SIGTERM"; }

class Interruption : public testing::TempDirTest {
protected:
    // A signal after the first measurement: exit 128 + sig, and the
    // measurements finished by then in bench.json ("complete": false) and
    // its reports, no temporary files.
    void expect_bench_stops(int sig) {
        const std::string volume = blobs({64, 64, 64}, 12, 5);
        const fs::path out = dir_ / "out";
        // 3 builders x 4 TFs, many rebuilds each: far more work than the
        // signal's way takes, even on a fast machine.
        Background run({"bench", volume, "--alpha-range", "40:255", "--alpha-range", "10:255", "--alpha-range",
                        "100:255", "--alpha-range", "200:255", "--builders", "ser,par,fast", "--threads", "1",
                        "--repeat", "1000", "--out", out.string()},
                       dir_ / "stdout.txt");
        ASSERT_TRUE(run.wait_for("kdskip bench: [1/12]", kStartTimeout)) << run.err();
        run.signal(sig);
        ASSERT_EQ(run.wait_exit(kStopTimeout), 128 + sig) << run.err();
        EXPECT_TRUE(run.exited()) << "stopped by its handler, not killed by the signal";
        const std::string& err = run.err();
        const std::size_t finished = occurrences(err, "kdskip bench: [");
        EXPECT_GE(finished, 1u);
        EXPECT_LT(finished, 12u) << "the signal came after the run: too little work for this machine";
        EXPECT_NE(err.find("interrupted by " + std::string(name_of(sig)) + " after " + std::to_string(finished) +
                           " of 12 measurements"),
                  std::string::npos)
            << err;
        const auto j = nlohmann::json::parse(read_text(out / "bench.json"));
        EXPECT_EQ(j["results"].size(), finished);
        EXPECT_EQ(j["complete"], false);
        for (const char* f : {"table.md", "results.csv"}) EXPECT_TRUE(fs::exists(out / f)) << f;
        EXPECT_TRUE(fs::exists(out / (fs::path(volume).stem().string() + "_phases.png")));
        EXPECT_EQ(temporaries_in(dir_), std::vector<std::string>{});
        // The stdout table holds them too; the partial file is a valid --merge input.
        EXPECT_NE(read_text(dir_ / "stdout.txt").find("ser"), std::string::npos);
        const CliRun merged = run_cli("bench --merge " + (out / "bench.json").string() + " --json");
        ASSERT_EQ(merged.status, 0) << merged.err;
        EXPECT_EQ(nlohmann::json::parse(merged.out)["results"].size(), finished);
    }
};

TEST_F(Interruption, BenchKeepsItsFinishedMeasurementsOnSigint) { expect_bench_stops(SIGINT); }

TEST_F(Interruption, BenchKeepsItsFinishedMeasurementsOnSigterm) { expect_bench_stops(SIGTERM); }

// An uninterrupted run says it is complete.
TEST_F(Interruption, AFinishedBenchIsComplete) {
    const std::string volume = blobs({16, 16, 16}, 3, 5);
    const CliRun r = run_cli("bench " + volume + " --alpha-range 40:255 --builders ser --repeat 1 --json");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["complete"], true);
}

TEST_F(Interruption, ResampleLeavesNoFile) {
    const std::string volume = blobs({32, 32, 32}, 4, 5);
    const fs::path out = dir_ / "big_384x384x384_uint8.raw";
    Background run({"resample", volume, out.string(), "--dims", "384,384,384", "--threads", "1"}, dir_ / "stdout.txt");
    ASSERT_TRUE(run.wait_for("kdskip resample: resampling", kStartTimeout)) << run.err();
    run.signal(SIGINT);
    ASSERT_EQ(run.wait_exit(kStopTimeout), 130) << run.err();
    EXPECT_TRUE(run.exited()) << run.err();
    EXPECT_NE(run.err().find("kdskip: interrupted by SIGINT; no partial output left"), std::string::npos) << run.err();
    EXPECT_FALSE(fs::exists(out));
    EXPECT_EQ(temporaries_in(dir_), std::vector<std::string>{});
}

TEST_F(Interruption, RenderRepeatLeavesNoImageAndNoJson) {
    const std::string volume = blobs({48, 48, 48}, 6, 5);
    const fs::path out = dir_ / "frame.png";
    Background run({"render", volume, "--alpha-range", "1:255", "--skip", "none", "--size", "256x256", "--threads", "1",
                    "--step", "0.25", "--repeat", "1000", "--json", "--out", out.string()},
                   dir_ / "stdout.txt");
    ASSERT_TRUE(run.wait_for("kdskip render: frame 1 of 1000", kStartTimeout)) << run.err();
    run.signal(SIGINT);
    ASSERT_EQ(run.wait_exit(kStopTimeout), 130) << run.err();
    EXPECT_TRUE(run.exited()) << run.err();
    EXPECT_FALSE(fs::exists(out));
    EXPECT_EQ(read_text(dir_ / "stdout.txt"), "") << "no JSON";
    EXPECT_EQ(temporaries_in(dir_), std::vector<std::string>{});
}

class CliText : public testing::TempDirTest {};

// Names that are not UTF-8 (Latin-1 file names): the JSON replaces the bad
// bytes (U+FFFD) rather than aborting after the PNG was written.
TEST_F(CliText, JsonOfNonUtf8NamesIsValid) {
    const std::string volume = blobs({12, 10, 8}, 2, 1);
    const std::string latin1 = "caf\xe9";
    const fs::path png = dir_ / (latin1 + ".png");
    const CliRun r = run_cli("render " + volume + " --alpha-range 1:255 --size 8x8 --json --out '" + png.string() + "'");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(png));
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["out"], (dir_ / "caf\xef\xbf\xbd.png").string());

    const fs::path odd = dir_ / (latin1 + "_12x10x8_uint8.raw");
    fs::copy_file(volume, odd);
    const fs::path out = dir_ / "out";
    const CliRun b = run_cli("bench '" + odd.string() + "' --alpha-range 1:255 --builders ser --repeat 1 --json --out " +
                             out.string());
    ASSERT_EQ(b.status, 0) << b.err;
    const auto bj = nlohmann::json::parse(b.out);
    EXPECT_EQ(bj["results"][0]["volume"], "caf\xef\xbf\xbd_12x10x8_uint8");
    EXPECT_EQ(nlohmann::json::parse(read_text(out / "bench.json"))["results"].size(), 1u);
}

// A hand-edited --merge input whose machine is not bench's: one error line
// (it aborted with nlohmann type_error 302/305).
TEST_F(CliText, MergeChecksTheMachine) {
    const std::string volume = blobs({12, 10, 8}, 2, 1);
    const CliRun run = run_cli("bench " + volume + " --alpha-range 1:255 --builders ser --repeat 1 --json");
    ASSERT_EQ(run.status, 0) << run.err;
    const auto good = nlohmann::json::parse(run.out);
    auto cores_text = good;
    cores_text["machine"]["cores"] = "two";
    auto no_cpu = good;
    no_cpu["machine"].erase("cpu");
    for (const auto& machine : {nlohmann::json::object(), nlohmann::json(nullptr), nlohmann::json("x"),
                                cores_text["machine"], no_cpu["machine"]}) {
        auto j = good;
        j["machine"] = machine;
        const std::string f = write("merge.json", j.dump());
        for (const std::string& extra : {std::string(), " --out " + (dir_ / "out").string() + " --force"}) {
            const CliRun r = run_cli("bench --merge " + f + extra);
            EXPECT_EQ(r.status, 2) << machine << "\n" << r.err;
            EXPECT_EQ(r.err.rfind("kdskip: error: --merge: " + f + ": \"machine\" must be an object", 0), 0u) << r.err;
            EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        }
    }
    const CliRun ok = run_cli("bench --merge " + write("good.json", good.dump()));
    EXPECT_EQ(ok.status, 0) << ok.err;
}

// Control characters in a path or an option value are escaped: the error
// stays on one line.
TEST_F(CliText, ErrorsWithNewlinesStayOnOneLine) {
    const std::string missing = (dir_ / "no\nsuch_4x4x4_uint8.raw").string();
    const CliRun r = run_cli("info '" + missing + "'");
    EXPECT_EQ(r.status, 2);
    EXPECT_EQ(r.err.rfind("kdskip: error: " + (dir_ / "no\\nsuch_4x4x4_uint8.raw").string() + ":", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    // CLI11's own messages too.
    const std::string volume = blobs({12, 10, 8}, 2, 1);
    const CliRun c = run_cli("build " + volume + " --alpha-range 1:255 --threads '1\n\t2'");
    EXPECT_EQ(c.status, 2);
    EXPECT_EQ(c.err.rfind("kdskip: error: ", 0), 0u) << c.err;
    EXPECT_NE(c.err.find("1\\n\\t2"), std::string::npos) << c.err;
    EXPECT_EQ(std::count(c.err.begin(), c.err.end(), '\n'), 1) << c.err;
}

// Numbers in errors keep their precision ("got 0.000000" for 1e-9 before).
TEST_F(CliText, NumbersInErrorsKeepTheirPrecision) {
    const std::string volume = blobs({12, 10, 8}, 2, 1);
    const std::string png = (dir_ / "x.png").string();
    CliRun r = run_cli("render " + volume + " --alpha-range 1:255 --out " + png + " --step 1e-9");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("got 1e-09\n"), std::string::npos) << r.err;
    r = run_cli("render " + volume + " --alpha-range 1:255 --out " + png + " --camera 0,90.5");
    EXPECT_NE(r.err.find("got 90.5\n"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(png));
}

}  // namespace
}  // namespace kdskip
