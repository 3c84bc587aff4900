// SPDX-License-Identifier: Apache-2.0
// The JSON of `kdskip bench` results (apps/bench.hpp), written by a run and
// read back by --merge: one serialiser, field names from report::field.
#include <fstream>
#include <optional>

#include "bench.hpp"
#include "kdskip/error.hpp"

namespace kdskip::cli::bench {

using nlohmann::json;
namespace field = report::field;

json to_json(const Result& r) {
    json out = {{field::volume, r.volume},     {field::path, r.path},        {field::volume_dims, r.volume_dims},
                {field::type, r.type},         {field::mode, r.mode},        {field::tf, r.tf},
                {field::builder, r.builder},   {field::threads, r.threads},  {field::repeat, r.repeat},
                {field::timings_ms, report::timings_json(r.times)}};
    report::add_tree_summary(out, r.tree);
    report::add_memory(out, std::size_t(r.aux_bytes));
    return out;
}

Result result_from(const json& in) {
    Result r;
    r.volume = in.at(field::volume).get<std::string>();
    r.path = in.at(field::path).get<std::string>();
    for (int a = 0; a < 3; ++a) r.volume_dims[a] = in.at(field::volume_dims).at(a).get<std::int64_t>();
    r.type = in.at(field::type).get<std::string>();
    r.mode = in.at(field::mode).get<std::string>();
    r.tf = in.at(field::tf).get<std::string>();
    r.builder = in.at(field::builder).get<std::string>();
    r.threads = in.at(field::threads).get<int>();
    r.repeat = in.at(field::repeat).get<int>();
    r.tree = report::tree_summary_from(in);
    r.times = report::timings_from(in.at(field::timings_ms));
    r.aux_bytes = in.at(field::aux_bytes).get<std::int64_t>();
    return r;
}

json to_json(const Run& run) {
    json out = {{field::machine, run.machine}, {field::results, json::array()}};
    for (const auto& r : run.results) out[field::results].push_back(to_json(r));
    if (run.builders_agree) out[field::builders_agree] = *run.builders_agree;
    if (run.complete) out[field::complete] = *run.complete;
    return out;
}

namespace {

// The machine's fields the reports read, with their types: a hand-edited
// file fails here, with one message, rather than deep in a report.
void check_machine(const json& machine, const std::string& file) {
    const bool ok = machine.is_object() && machine.contains(field::cpu) && machine[field::cpu].is_string() &&
                    machine.contains(field::cores) && machine[field::cores].is_number_integer() &&
                    machine.contains(field::memory_bytes) && machine[field::memory_bytes].is_number() &&
                    machine.contains(field::compiler) && machine[field::compiler].is_string() &&
                    machine.contains(field::date) && machine[field::date].is_string();
    if (!ok)
        throw Error(ErrorCode::Format, "--merge: " + file + ": \"" + field::machine + "\" must be an object with " +
                                           field::cpu + " (text), " + field::cores + " (integer), " +
                                           field::memory_bytes + " (number), " + field::compiler + " and " +
                                           field::date + " (text), as bench --json writes it");
}

}  // namespace

Run merge_runs(const std::vector<std::string>& files) {
    Run run;
    run.machine = nullptr;
    for (const auto& f : files) {
        std::ifstream in(f);
        if (!in) throw Error(ErrorCode::Io, "--merge: cannot read " + f);
        json j = json::parse(in, nullptr, false);
        if (j.is_discarded() || !j.is_object() || !j.contains(field::results) || !j[field::results].is_array() ||
            !j.contains(field::machine))
            throw Error(ErrorCode::Format, "--merge: " + f + " is not the output of kdskip bench --json");
        // Every field, with its type, so that a hand-edited file fails here
        // with its name rather than deep in a report.
        for (const auto& r : j[field::results]) try {
                run.results.push_back(result_from(r));
            } catch (const json::exception& e) {
                throw Error(ErrorCode::Format,
                            "--merge: " + f + ": a result lacks a field or has the wrong type (" + e.what() + ")");
            }
        check_machine(j[field::machine], f);
        if (run.machine.is_null()) run.machine = j[field::machine];  // the first run's machine
        if (j.contains(field::complete) && j[field::complete] == false) run.complete = false;
    }
    return run;
}

}  // namespace kdskip::cli::bench
