// SPDX-License-Identifier: Apache-2.0
#include "view/backend.hpp"

#include <zlib.h>

#include <chrono>

namespace kdskip::view {

RendererFactory renderer_factory(const cli::Scene& scene, RendererConfig config) {
    if (config.device == Device::Gl) config.gl_context = GlContext::Current;
    return [&scene, config](Skip skip) {
        RendererConfig c = config;
        c.skip = skip;
        return scene.make_renderer(c);
    };
}

TreeId TreeId::of(const Tree& tree) {
    TreeId id;
    id.nodes = std::int64_t(tree.nodes.size());
    id.leaves = std::int64_t(tree.leaves.size());
    id.occupied = tree.occupied;
    uLong crc = ::crc32(0L, Z_NULL, 0);
    const auto* bytes = reinterpret_cast<const Bytef*>(tree.nodes.data());
    std::size_t left = tree.nodes.size() * sizeof(Node);
    while (left > 0) {
        const auto chunk = uInt(std::min<std::size_t>(left, 1u << 30));
        crc = ::crc32(crc, bytes, chunk);
        bytes += chunk;
        left -= chunk;
    }
    id.crc32 = std::uint32_t(crc);
    const double cells = double(tree.grid_dims[0]) * double(tree.grid_dims[1]) * double(tree.grid_dims[2]);
    double inside = 0;
    for (const Box& b : tree.leaves) inside += double(b.volume());
    id.skipped = cells > 0 ? 1.0 - inside / cells : 0.0;
    return id;
}

RenderService::RenderService(RendererFactory factory, Skip skip) : factory_(std::move(factory)) {
    // The first renderer tells where they run; a CPU one gets the worker.
    renderer_ = factory_(skip);
    renderer_skip_ = skip;
    inline_ = renderer_->needs_calling_thread();
    if (!inline_) worker_ = std::thread([this] { loop(); });
}

RenderService::~RenderService() {
    {
        std::lock_guard lock(mutex_);
        stop_ = true;
    }
    cv_.notify_all();
    if (worker_.joinable()) worker_.join();
}

void RenderService::submit(Job job) {
    if (inline_) {
        Result r = run(job);
        std::lock_guard lock(mutex_);
        last_submitted_ = last_done_ = job.id;
        done_ = std::move(r);
        return;
    }
    {
        std::lock_guard lock(mutex_);
        if (pending_)
            for (auto& [channel, tf] : pending_->tfs) job.tfs.try_emplace(channel, std::move(tf));
        last_submitted_ = job.id;
        pending_ = std::move(job);
    }
    cv_.notify_all();
}

std::optional<Result> RenderService::poll() {
    std::lock_guard lock(mutex_);
    std::optional<Result> r = std::move(done_);
    done_.reset();
    return r;
}

Result RenderService::wait() {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return last_done_ == last_submitted_ && !pending_ && !running_; });
    Result r = done_ ? std::move(*done_) : Result{};
    done_.reset();
    return r;
}

bool RenderService::idle() const {
    std::lock_guard lock(mutex_);
    return !pending_ && !running_;
}

void RenderService::loop() {
    while (true) {
        Job job;
        {
            std::unique_lock lock(mutex_);
            cv_.wait(lock, [&] { return stop_ || pending_; });
            if (stop_) return;
            job = std::move(*pending_);
            pending_.reset();
            running_ = true;
        }
        Result r = run(job);
        {
            std::lock_guard lock(mutex_);
            running_ = false;
            last_done_ = job.id;
            done_ = std::move(r);
        }
        cv_.notify_all();
    }
}

Result RenderService::run(Job& job) {
    Result r;
    r.id = job.id;
    r.coarse = job.coarse;
    r.skip = job.skip;
    try {
        if (renderer_skip_ != job.skip) {
            renderer_.reset();
            renderer_skip_.reset();
            renderer_ = factory_(job.skip);
            renderer_skip_ = job.skip;
            // The new renderer has the scene's TFs: the edits since, again.
            for (const auto& [channel, tf] : tfs_) job.tfs.try_emplace(channel, tf);
        }
        for (auto& [channel, tf] : job.tfs) {
            if (renderer_->channels() == 1)
                renderer_->set_transfer_function(tf);
            else
                renderer_->set_transfer_function(channel, tf);
            r.rebuild_ms += renderer_->build_ms();
            r.rebuilt_channels.push_back(channel);
            tfs_.insert_or_assign(channel, std::move(tf));
        }
        r.rebuilt = !r.rebuilt_channels.empty();
        FrameStats stats;
        r.image = renderer_->render(job.camera, job.options, &stats);
        r.stats = stats;  // ms, rays, samples
        if (job.boxes && job.skip != Skip::None) renderer_->draw_boxes(r.image, job.camera);
        r.boxes = renderer_->boxes();
        r.tree = TreeId::of(renderer_->tree());
    } catch (const std::exception& e) {
        r.error = e.what();
        r.image = {};
    }
    return r;
}

}  // namespace kdskip::view
