// SPDX-License-Identifier: Apache-2.0
#include "kdskip/builder.hpp"


#include "builders/registry.hpp"
#include "util/timer.hpp"

namespace kdskip {

Builder::Builder(int threads) : threads_(threads) {}

void Builder::prepare(const Volume& volume, Mode mode) {
    if (volume.empty()) throw Error("builder: empty volume");
    volume_ = &volume;
    mode_ = mode;
    times_ = {};
    Stopwatch watch;
    do_prepare();
    times_.prepare = watch.ms();
}

Tree Builder::build(const TransferFunction& tf, const TreeParams& params) {
    if (!volume_) throw Error("builder: build() before prepare()");
    check_params(params);
    double prepare = times_.prepare;
    times_ = {};
    times_.prepare = prepare;
    Stopwatch watch;
    Tree tree = do_build(tf, params);
    times_.total = watch.ms();
    // Here, so that every builder's tree says what it was built from.
    tree.built_with = {mode_, params, tf.visible_set_hash(), volume_->dims(), volume_->type()};
    return tree;
}

const std::vector<std::string>& builder_names() {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> n;
        for (const auto& e : detail::builder_registry()) n.push_back(e.name);
        return n;
    }();
    return names;
}

std::unique_ptr<Builder> make_builder(std::string_view name, int threads) {
    check_threads(threads);
    for (const auto& e : detail::builder_registry())
        if (e.name == name) return e.make(threads);
    std::string known;
    for (const auto& n : builder_names()) known += (known.empty() ? "" : ", ") + n;
    throw Error("unknown builder \"" + std::string(name) + "\" (known: " + known + ")");
}

}  // namespace kdskip
