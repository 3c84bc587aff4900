// SPDX-License-Identifier: Apache-2.0
#include "util/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "kdskip/error.hpp"

namespace kdskip {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kBufferSize = std::size_t{1} << 16;

[[noreturn]] void fail(const std::string& where, const std::string& what, ErrorCode code = ErrorCode::Io) {
    throw Error(code, where + ": " + what);
}

std::string errno_text(int err) { return std::string("(") + std::strerror(err) + ")"; }

std::string where_of(const fs::path& target) { return target.empty() ? std::string("(empty path)") : target.string(); }

// What stands at `target` when it is not a regular file, for the message.
const char* kind_of(const struct stat& st) {
    if (S_ISLNK(st.st_mode)) return "a symbolic link";
    if (S_ISDIR(st.st_mode)) return "a directory";
    if (S_ISCHR(st.st_mode)) return "a character device";
    if (S_ISBLK(st.st_mode)) return "a block device";
    if (S_ISFIFO(st.st_mode)) return "a FIFO";
    if (S_ISSOCK(st.st_mode)) return "a socket";
    return "not a regular file";
}

// Refuses what may not be replaced. Returns whether a (regular) file exists.
bool check_existing(const fs::path& target, const std::string& where) {
    struct stat st {};
    if (::lstat(target.c_str(), &st) != 0) return false;  // nothing there (or unreadable: open() will say)
    if (S_ISREG(st.st_mode)) return true;
    // "is a directory" as the readers say it; the others name what they are.
    if (S_ISDIR(st.st_mode)) fail(where, "is a directory");
    if (S_ISLNK(st.st_mode))
        fail(where, "is a symbolic link, not replaced (give the path of the file it points to)");
    fail(where, std::string("is ") + kind_of(st) + ", not a regular file; not replaced");
}

// A file name beside `target` that no other writer uses.
fs::path temporary_beside(const fs::path& target) {
    static std::atomic<unsigned> counter{0};
    std::string name = ".";
    name += target.filename().string();
    name += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
    return target.parent_path() / name;
}

}  // namespace

void check_output_file(const fs::path& target, bool overwrite) {
    const std::string where = where_of(target);
    if (target.empty() || !target.has_filename() || target.filename() == "." || target.filename() == "..")
        fail(where, "not a file name", ErrorCode::Argument);
    if (check_existing(target, where) && !overwrite) fail(where, "already exists, not overwritten");
    const fs::path folder = target.parent_path().empty() ? fs::path(".") : target.parent_path();
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) fail(where, "cannot create: the folder " + folder.string() + " does not exist");
}

AtomicFile::AtomicFile(const fs::path& target, bool overwrite)
    : target_(target), where_(where_of(target)), overwrite_(overwrite) {
    check_output_file(target_, overwrite_);
    temporary_ = temporary_beside(target_);
    fd_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0) fail(where_, "cannot create " + errno_text(errno));
    buffer_.reserve(kBufferSize);
}

AtomicFile::~AtomicFile() {
    if (!committed_) discard();
}

void AtomicFile::discard() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    if (!temporary_.empty()) ::unlink(temporary_.c_str());
    temporary_.clear();
}

void AtomicFile::flush() {
    const char* data = buffer_.data();
    std::size_t size = buffer_.size();
    while (size > 0) {
        const ::ssize_t n = ::write(fd_, data, size);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) fail(where_, "write failed " + errno_text(n < 0 ? errno : ENOSPC));
        data += n;
        size -= std::size_t(n);
    }
    buffer_.clear();
}

void AtomicFile::write(const void* data, std::size_t size) {
    if (fd_ < 0) fail(where_, "write after commit", ErrorCode::Internal);
    const char* bytes = static_cast<const char*>(data);
    while (size > 0) {
        const std::size_t n = std::min(size, kBufferSize - buffer_.size());
        buffer_.insert(buffer_.end(), bytes, bytes + n);
        bytes += n;
        size -= n;
        if (buffer_.size() == kBufferSize) flush();
    }
}

void AtomicFile::commit() {
    if (fd_ < 0) fail(where_, "commit twice", ErrorCode::Internal);
    flush();
    // Data on disk before the name points at it: after a crash, the old file
    // or the whole new one.
    if (::fsync(fd_) != 0) fail(where_, "write failed " + errno_text(errno));
    const int fd = fd_;
    fd_ = -1;  // closed by close() even when it fails
    if (::close(fd) != 0) fail(where_, "write failed " + errno_text(errno));
    // Without `overwrite`, link() puts the file in place only if the name is
    // still free (no check-then-rename race); file systems without hard
    // links fall back to the rename.
    if (!overwrite_) {
        if (::link(temporary_.c_str(), target_.c_str()) == 0) {
            ::unlink(temporary_.c_str());
            committed_ = true;
            return;
        }
        if (errno == EEXIST) fail(where_, "already exists, not overwritten");
    }
    // Checked again just before the rename, which would replace a device or
    // link as readily as a file.
    check_existing(target_, where_);
    if (::rename(temporary_.c_str(), target_.c_str()) != 0) fail(where_, "cannot write " + errno_text(errno));
    committed_ = true;
}

void write_file_atomically(const fs::path& target, std::string_view bytes, bool overwrite) {
    AtomicFile file(target, overwrite);
    file.write(bytes);
    file.commit();
}

}  // namespace kdskip
