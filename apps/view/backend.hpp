// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the viewer renders with, and where it runs.
//
// The renderers are the front's (include/kdskip/front.hpp). RenderService
// runs one renderer's jobs: on a worker thread for the CPU renderer, so
// that a rebuild or a frame never stalls the UI; inline on the UI thread for
// a renderer that needs the UI thread's GL context (needs_calling_thread()).
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "input.hpp"
#include "kdskip/front.hpp"

namespace kdskip::view {

// Makes the renderer of a skip mode (a toggle in the window makes a new
// one), under the scene's TFs.
using RendererFactory = std::function<std::unique_ptr<VolumeRenderer>(Skip)>;
// Scene::make_renderer with `config` but its skip mode; `scene` must outlive
// the factory. Device gl renders in the OpenGL 4.3+ context current on the
// calling thread, the window's (GlContext::Current): it runs on the UI
// thread, set_transfer_function included (CPU tree build and upload).
RendererFactory renderer_factory(const cli::Scene& scene, RendererConfig config);

// One frame to draw: the TFs that changed since the last job, by channel
// (a volume or label volume has channel 0 only; a label volume's TF is its
// table's), so that only those channels are reclassified.
struct Job {
    std::uint64_t id = 0;
    std::map<int, TransferFunction> tfs;
    Skip skip = kDefaultSkip;
    Camera camera;
    RenderOptions options;
    bool boxes = false;   // draw the leaf boxes over the image
    bool coarse = false;  // a progressive frame (the options' size is already reduced)
};

// Exactly which tree a frame had: the renderer's cell-mode tree.
struct TreeId {
    std::int64_t nodes = 0, leaves = 0, occupied = 0;
    std::uint32_t crc32 = 0;  // zlib CRC-32 of the nodes' bytes (Tree::to_bytes after the header)
    double skipped = 0;       // fraction of the grid's cells outside every leaf
    static TreeId of(const Tree& tree);
};

struct Result {
    std::uint64_t id = 0;
    Image image;
    RenderStats stats;
    bool rebuilt = false;
    double rebuild_ms = 0;              // of this job's set_transfer_function calls (0 unless rebuilt)
    std::vector<int> rebuilt_channels;  // the channels whose TF this job set
    std::int64_t boxes = 0;
    TreeId tree;
    Skip skip = kDefaultSkip;
    bool coarse = false;
    std::string error;  // the job failed (then no image)
};

class RenderService {
public:
    // The renderer of `skip` is made now (errors of the volume throw here).
    RenderService(RendererFactory factory, Skip skip);
    ~RenderService();
    RenderService(const RenderService&) = delete;
    RenderService& operator=(const RenderService&) = delete;

    // Queues a job; a job still waiting is replaced (its TFs carried over for
    // the channels the new one has none for, so that no rebuild is lost). Inline renderers run
    // it now.
    void submit(Job job);
    // The newest finished result, once.
    std::optional<Result> poll();
    // Blocks until the last submitted job is done and returns its result.
    Result wait();
    bool idle() const;

private:
    void loop();
    Result run(Job& job);

    RendererFactory factory_;
    std::unique_ptr<VolumeRenderer> renderer_;
    std::optional<Skip> renderer_skip_;
    std::map<int, TransferFunction> tfs_;  // the TFs jobs set, by channel (kept for a new skip mode)
    bool inline_ = false;

    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::optional<Job> pending_;
    std::optional<Result> done_;
    std::uint64_t last_submitted_ = 0, last_done_ = 0;
    bool running_ = false, stop_ = false;
    std::thread worker_;
};

}  // namespace kdskip::view
