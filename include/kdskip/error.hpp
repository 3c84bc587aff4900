// SPDX-License-Identifier: Apache-2.0
#pragma once
// kdskip reports every problem with its input as a kdskip::Error whose message
// says what went wrong and where ("aneurism.raw: file has 100 bytes, expected
// 16777216 for 256x256x256 uint8"). The CLI prints it as one line; bindings
// pick their exception type from its code, never from the message text.
#include <stdexcept>
#include <string>
#include <string_view>

namespace kdskip {

// What kind of problem an Error is (Python: the exception type it becomes).
enum class ErrorCode : unsigned char {
    Argument,     // a bad value given by the caller: parameter, option, range (ValueError)
    NotFound,     // a file that does not exist (FileNotFoundError)
    Format,       // a file or text that is malformed, truncated or foreign (ValueError)
    Unsupported,  // valid input the library does not handle: a type, encoding, version (NotImplementedError)
    OutOfMemory,  // an allocation failed or a size cannot fit (MemoryError)
    Io,           // the file system refused: cannot open, read, write, is a directory (OSError)
    Internal,     // a broken invariant of kdskip itself (RuntimeError)
};

inline constexpr ErrorCode kErrorCodes[] = {ErrorCode::Argument,    ErrorCode::NotFound,    ErrorCode::Format,
                                           ErrorCode::Unsupported, ErrorCode::OutOfMemory, ErrorCode::Io,
                                           ErrorCode::Internal};

// "argument", "not_found", "format", "unsupported", "out_of_memory", "io", "internal".
constexpr std::string_view error_code_name(ErrorCode code) {
    switch (code) {
        case ErrorCode::Argument: return "argument";
        case ErrorCode::NotFound: return "not_found";
        case ErrorCode::Format: return "format";
        case ErrorCode::Unsupported: return "unsupported";
        case ErrorCode::OutOfMemory: return "out_of_memory";
        case ErrorCode::Io: return "io";
        case ErrorCode::Internal: return "internal";
    }
    return "internal";
}

class Error : public std::runtime_error {
public:
    // Without a code: a bad argument, what most throw sites report.
    explicit Error(const std::string& message) : Error(ErrorCode::Argument, message) {}
    Error(ErrorCode code, const std::string& message) : std::runtime_error(without_nul(message)), code_(code) {}

    ErrorCode code() const noexcept { return code_; }

private:
    // what() is a C string: a NUL inside the message (a name read from a
    // file) would end it there, so it is written as \x00, as the CLI
    // writes the other control characters.
    static std::string without_nul(const std::string& message) {
        if (message.find('\0') == std::string::npos) return message;
        std::string out;
        for (const char c : message) c == '\0' ? out += "\\x00" : out += c;
        return out;
    }

    ErrorCode code_;
};

}  // namespace kdskip
