// SPDX-License-Identifier: Apache-2.0
// What every kdskip command shares (commands.hpp): one-line messages and
// warnings, the checks of output files, the choices of --mode, --skip and
// --builder. The input options are in input.cpp, each command in its own
// file (build_command.cpp, info_command.cpp, demo_command.cpp, ...).
#include "commands.hpp"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "util/atomic_file.hpp"
#include "util/text.hpp"

namespace kdskip::cli {

std::string one_line(std::string_view message) {
    std::string line;
    for (const char c : message) {
        const auto byte = static_cast<unsigned char>(c);
        if (byte >= 0x20 && byte != 0x7f) {
            line += c;
            continue;
        }
        char escaped[8];
        if (c == '\n')
            std::snprintf(escaped, sizeof escaped, "\\n");
        else if (c == '\r')
            std::snprintf(escaped, sizeof escaped, "\\r");
        else if (c == '\t')
            std::snprintf(escaped, sizeof escaped, "\\t");
        else
            std::snprintf(escaped, sizeof escaped, "\\x%02x", unsigned(byte));
        line += escaped;
    }
    return line;
}

void refuse_empty_values(CLI::App& app) {
    const CLI::Validator non_empty(
        [](std::string& value) { return value.empty() ? std::string("an empty value (give one, or leave the option out)") : std::string(); },
        "", "non-empty");
    for (CLI::Option* option : app.get_options())
        if (option->get_type_size() != 0) option->check(non_empty);
    for (CLI::App* sub : app.get_subcommands({})) refuse_empty_values(*sub);
}

void warn(const std::string& message) { std::fprintf(stderr, "kdskip: warning: %s\n", one_line(message).c_str()); }

void check_png_out(const std::string& path, bool force, const std::string& option) {
    namespace fs = std::filesystem;
    const fs::path p(path);
    if (ascii_lower(p.extension().string()) != ".png")
        throw Error(option + ": " + path + ": kdskip writes PNG images only; give a name ending in .png");
    std::error_code ec;
    const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    if (!fs::is_directory(dir, ec)) throw Error(option + ": " + path + ": no such folder " + dir.string());
    if (::access(dir.c_str(), W_OK) != 0) throw Error(option + ": " + path + ": folder " + dir.string() + " is not writable");
    check_output(path, force, option + ": ");  // never a device, directory or link; a file only with --force
}

std::string builder_list() {
    std::string all;
    for (const auto& n : builder_names()) all += (all.empty() ? "" : ", ") + n;
    return all;
}

std::vector<std::string> mode_names() {
    std::vector<std::string> out;
    for (Mode m : {Mode::Voxel, Mode::Cell, Mode::Label}) out.emplace_back(mode_name(m));
    return out;
}

std::vector<std::string> skip_names() {
    std::vector<std::string> out;
    for (Skip s : {Skip::None, Skip::KdTree, Skip::Grid, Skip::Hybrid}) out.emplace_back(skip_name(s));
    return out;
}

CLI::Option* one_of(CLI::Option* option, const std::string& what, const std::vector<std::string>& names) {
    std::string braces, words;
    for (std::size_t i = 0; i < names.size(); ++i) {
        braces += (i ? "," : "") + names[i];
        words += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
    }
    return option->check(CLI::Validator(
        [=](std::string& value) -> std::string {
            if (std::find(names.begin(), names.end(), value) != names.end()) return {};
            return "unknown " + what + " \"" + value + "\" (" + words + ")";
        },
        "{" + braces + "}"));
}

Mode resolve_mode(const std::string& name) {
    auto m = parse_mode(name);
    if (!m) throw Error("--mode: unknown mode \"" + name + "\" (voxel, cell or label)");
    return *m;
}

void check_output(const std::string& path, bool force, const std::string& option) {
    check_output_file(path, true);  // what is never replaced, --force or not: a device, directory, link
    std::error_code ec;
    if (!force && std::filesystem::exists(std::filesystem::symlink_status(path, ec)))
        throw Error(option + path + " already exists; pass --force to overwrite it");
}

}  // namespace kdskip::cli
