// SPDX-License-Identifier: Apache-2.0
#pragma once
// Files written whole or not at all. The bytes go to a temporary file beside
// the target (".NAME.tmp-PID-N", same folder, so same file system), which is
// renamed over the target once complete: a failed or interrupted write leaves
// the old file (or none), never half of one. The one implementation behind
// every file kdskip writes: tree files, raw volumes, PNG, bench reports.
//
// Only regular files are ever replaced: an existing device, directory, FIFO,
// socket or symbolic link at the target is refused (kdskip::Error, code Io)
// and left alone, so that `--out /dev/full --force` cannot delete /dev/full
// and a link planted at the target cannot redirect the write. The final
// rename replaces the directory entry itself and never writes through a link.
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace kdskip {

// Throws kdskip::Error naming `target` unless AtomicFile(target, overwrite)
// could write it: a file name (Argument otherwise) in an existing folder,
// nothing there or (with `overwrite`) a regular file (Io otherwise). Creates
// nothing; for checking before long work.
void check_output_file(const std::filesystem::path& target, bool overwrite);

class AtomicFile {
public:
    // check_output_file(), then creates the temporary file (Error Io if it
    // cannot).
    AtomicFile(const std::filesystem::path& target, bool overwrite);
    // Without commit(), or if commit() failed: the temporary file is closed
    // and removed, the target untouched.
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    // Buffered; Error(Io) naming the target when the file system refuses.
    void write(const void* data, std::size_t size);
    void write(std::string_view text) { write(text.data(), text.size()); }
    // Flushes, syncs and closes the temporary file and puts it in the
    // target's place: with `overwrite` by rename(); without, only if the name
    // is still free (Error Io "already exists" otherwise). At most once.
    void commit();

    const std::filesystem::path& target() const { return target_; }
    const std::filesystem::path& temporary() const { return temporary_; }

private:
    void flush();
    void discard() noexcept;

    std::filesystem::path target_, temporary_;
    std::string where_;
    bool overwrite_;
    int fd_ = -1;
    bool committed_ = false;
    std::vector<char> buffer_;
};

// `bytes` as the whole of `target`, through an AtomicFile.
void write_file_atomically(const std::filesystem::path& target, std::string_view bytes, bool overwrite);

}  // namespace kdskip
