#pragma once
// The kdskip subcommands. Each returns the process exit status; problems with
// the user's input are thrown as kdskip::Error and printed by main().
#include <optional>
#include <string>

#include "kdskip/builder.hpp"
#include "kdskip/io.hpp"

namespace kdskip::cli {

// Options every command that reads a volume and a TF shares.
struct InputOptions {
    std::string volume;
    std::string dims;       // --dims X,Y,Z for raw files without a telling name
    std::string type;       // --type T
    std::string tf;         // --tf FILE (ParaView preset JSON)
    std::optional<std::string> tf_name;
    std::string alpha_range;  // --alpha-range LO:HI

    Volume load() const;
    TransferFunction transfer_function() const;
};

struct BuildOptions {
    InputOptions input;
    std::string mode = "voxel";
    std::string builder = std::string(kDefaultBuilder);
    std::optional<int> threads;  // all cores unless given
    int dl = 4, leaf_div = 10, gain_div = 20, repeat = 1;
    bool json = false;
};

int run_build(const BuildOptions& options);
int run_info(const InputOptions& options);
int run_demo(std::optional<int> threads);

// All cores unless the user asked for a number (which must be >= 1).
int resolve_threads(std::optional<int> requested);
Mode resolve_mode(const std::string& name);

}  // namespace kdskip::cli
