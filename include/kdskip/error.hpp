#pragma once
// kdskip reports every problem with its input as a kdskip::Error whose message
// says what went wrong and where ("aneurism.raw: file has 100 bytes, expected
// 16777216 for 256x256x256 uint8"). The CLI prints it as one line.
#include <stdexcept>
#include <string>

namespace kdskip {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace kdskip
