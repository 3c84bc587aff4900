// SPDX-License-Identifier: Apache-2.0
// The CLI's argument parsing: the input is an argv, one argument per line,
// given to the real main of apps/kdskip.cpp compiled with
// KDSKIP_CLI_PARSE_ONLY (it returns after parsing, running no command) and
// renamed kdskip_cli_main. The value parsers the commands call after parsing
// (dims, alpha ranges, memory sizes) get each argument too.
#include <string>
#include <vector>

#include "kdskip/error.hpp"
#include "kdskip/io.hpp"
#include "tools/report.hpp"

int kdskip_cli_main(int argc, char** argv);

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    std::vector<std::string> args{"kdskip"};
    for (std::size_t pos = 0; pos <= text.size() && args.size() < 64;) {
        const std::size_t end = std::min(text.find('\n', pos), text.size());
        args.push_back(text.substr(pos, end - pos));
        pos = end + 1;
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    (void)kdskip_cli_main(static_cast<int>(args.size()), argv.data());
    for (std::size_t i = 1; i < args.size(); ++i) {
        try {
            (void)kdskip::report::parse_dims(args[i]);
        } catch (const kdskip::Error&) {
        }
        try {
            (void)kdskip::report::parse_alpha_range(args[i]);
        } catch (const kdskip::Error&) {
        }
        (void)kdskip::parse_memory_size(args[i]);
    }
    return 0;
}
