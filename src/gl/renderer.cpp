// SPDX-License-Identifier: Apache-2.0
// kdskip::GlRenderer: the CPU builds the structures and tables
// (src/render/skip_structures.hpp), this file uploads them and dispatches
// src/gl/shader.hpp, one invocation per pixel.
#include <epoxy/gl.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <utility>

#include "kdskip/error.hpp"
#include "kdskip/gl.hpp"
#include "kdskip/threads.hpp"
#include "gl/programs.hpp"
#include "gl/shader.hpp"
#include "render/empty_space.hpp"
#include "render/macrocells.hpp"
#include "render/skip_structures.hpp"
#include "render/view.hpp"
#include "util/timer.hpp"

namespace kdskip {

namespace {

std::string hex(unsigned v) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%04x", v);
    return buf;
}

// Throws on a pending GL error (out of device memory in its own words).
void check_gl(const std::string& what) {
    GLenum first = glGetError();
    if (first == GL_NO_ERROR) return;
    while (glGetError() != GL_NO_ERROR) {
    }
    if (first == GL_OUT_OF_MEMORY)
        throw Error(ErrorCode::OutOfMemory, "out of GPU memory (GL_OUT_OF_MEMORY) while " + what);
    throw Error(ErrorCode::Internal, "OpenGL error " + hex(first) + " while " + what);
}

void require_context() {
    // glGetString needs no extension lookup, so epoxy resolves it without a context.
    const auto* version = glGetString(GL_VERSION);
    if (!version) throw Error(ErrorCode::Unsupported, "GlRenderer needs a current OpenGL 4.3 context on this thread (none is current)");
    GLint major = 0, minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    if (major * 10 + minor < 43)
        throw Error(ErrorCode::Unsupported, "GlRenderer needs OpenGL 4.3 (compute shaders); the current context has " +
                    std::to_string(major) + "." + std::to_string(minor));
}

std::string one_line(std::string s) {
    for (char& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    while (!s.empty() && s.back() == ' ') s.pop_back();
    if (s.size() > 600) s = s.substr(0, 600) + "...";
    return s;
}

// Program variants beyond the volume type, so that a frame needing none
// runs the shader it ran before them: kBisect, a TF of more than 8 visible
// intervals (the visible-set test bisects them); kChunked, a frame of
// several dispatches (llvmpipe's loop limit; see render()); kScaled, the
// shading of an 8- or 16-bit volume with a spacing outside [1e-10, 1e10]
// (its gradient kept as mantissas and exponents); kNearest, nearest
// sampling (label volumes).
enum Variant { kBisect = 1, kChunked = 2, kScaled = 4, kNearest = 8, kVariants = 16 };

GLuint compile_program(ScalarType type, int channels, int variant) {
    const bool is_float = type == ScalarType::Float32 || type == ScalarType::Float64;
    const bool is_signed = type == ScalarType::Int8 || type == ScalarType::Int16 || type == ScalarType::Int32;
    const bool is_double = type == ScalarType::Float64;
    const bool float_texture = is_float && !is_double;
    const std::string source = std::string("#version 430\n#define VOLUME_SAMPLER ") +
                               (float_texture ? "sampler3D" : is_signed ? "isampler3D" : "usampler3D") +
                               "\n#define VOLUME_TEXEL " + (float_texture ? "vec4" : is_signed ? "ivec4" : "uvec4") +
                               "\n#define CHANNELS " + std::to_string(channels) +
                               "\n#define FLOAT_VOLUME " + (is_float ? "1" : "0") +
                               "\n#define DOUBLE_VOLUME " + (is_double ? "1" : "0") +
                               "\n#define DOUBLE_GRADIENT " + (is_float || type == ScalarType::Int32 ? "1" : "0") +
                               "\n#define BISECT_VISIBLE " + (variant & kBisect ? "1" : "0") +
                               "\n#define CHUNKED " + (variant & kChunked ? "1" : "0") +
                               "\n#define SCALED_GRADIENT " + (variant & kScaled ? "1" : "0") +
                               "\n#define NEAREST " + (variant & kNearest ? "1" : "0") + "\n" +
                               gl::detail::kRayCastShader;
    const GLuint shader = glCreateShader(GL_COMPUTE_SHADER);
    const char* text = source.c_str();
    glShaderSource(shader, 1, &text, nullptr);
    glCompileShader(shader);
    GLint ok = 0;
    glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        GLint length = 0;
        glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
        std::string log(std::size_t(std::max(length, 1)), '\0');
        glGetShaderInfoLog(shader, GLsizei(log.size()), nullptr, log.data());
        glDeleteShader(shader);
        throw Error(ErrorCode::Internal, "the GL ray caster's compute shader does not compile: " + one_line(log.c_str()));
    }
    const GLuint program = glCreateProgram();
    glAttachShader(program, shader);
    glLinkProgram(program);
    glDeleteShader(shader);
    glGetProgramiv(program, GL_LINK_STATUS, &ok);
    if (!ok) {
        GLint length = 0;
        glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
        std::string log(std::size_t(std::max(length, 1)), '\0');
        glGetProgramInfoLog(program, GLsizei(log.size()), nullptr, log.data());
        glDeleteProgram(program);
        throw Error(ErrorCode::Internal, "the GL ray caster's compute shader does not link: " + one_line(log.c_str()));
    }
    check_gl("compiling the ray caster");
    return program;
}

// Programs per (HeadlessContext, volume type, channels and variant); see programs.hpp.
std::mutex programs_mutex;
std::map<std::pair<const void*, int>, GLuint> programs;

// The program for `type`, `channels` and `variant` in the current context,
// and whether the caller owns it.
GLuint program_for(ScalarType type, int channels, int variant, bool& owned) {
    const void* context = gl::detail::current_headless_context();
    owned = context == nullptr;
    if (owned) return compile_program(type, channels, variant);
    const std::lock_guard<std::mutex> lock(programs_mutex);
    const auto key = std::make_pair(context, (int(type) * (kMaxChannels + 1) + channels) * kVariants + variant);
    auto it = programs.find(key);
    if (it == programs.end() || !glIsProgram(it->second))
        it = programs.insert_or_assign(key, compile_program(type, channels, variant)).first;
    return it->second;
}

struct TexFormat {
    GLenum internal, format, type;
};

TexFormat tex_format(ScalarType t) {
    switch (t) {
        case ScalarType::UInt8: return {GL_R8UI, GL_RED_INTEGER, GL_UNSIGNED_BYTE};
        case ScalarType::Int8: return {GL_R8I, GL_RED_INTEGER, GL_BYTE};
        case ScalarType::UInt16: return {GL_R16UI, GL_RED_INTEGER, GL_UNSIGNED_SHORT};
        case ScalarType::Int16: return {GL_R16I, GL_RED_INTEGER, GL_SHORT};
        case ScalarType::Int32: return {GL_R32I, GL_RED_INTEGER, GL_INT};
        // float64: its two words (the shader rounds samples to float, as the
        // CPU does, and shades from the double values, as the CPU does).
        case ScalarType::Float64: return {GL_RG32UI, GL_RG_INTEGER, GL_UNSIGNED_INT};
        case ScalarType::Float32: break;
    }
    return {GL_R32F, GL_RED, GL_FLOAT};
}

// GPU time of the commands between begin() and end() (GL_TIME_ELAPSED).
class GpuTimer {
public:
    GpuTimer() { glGenQueries(1, &query_); }
    ~GpuTimer() { glDeleteQueries(1, &query_); }
    void begin() const { glBeginQuery(GL_TIME_ELAPSED, query_); }
    double end_ms() const {
        glEndQuery(GL_TIME_ELAPSED);
        GLuint64 ns = 0;
        glGetQueryObjectui64v(query_, GL_QUERY_RESULT, &ns);
        return double(ns) * 1e-6;
    }

private:
    GLuint query_ = 0;
};

// llvmpipe ends a shader invocation after 65535 loop iterations
// (LP_MAX_TGSI_LOOP_ITERATIONS, one count shared by every loop of the
// shader) and counts them per SIMD batch of invocations, whose lanes may
// each be in another iteration of an outer loop: the lanes per batch (its
// GL_RENDERER says "llvmpipe (LLVM 15.0.6, 256 bits)": 8), or 0 for another
// driver (which has no such limit).
int llvmpipe_lanes(const std::string& renderer) {
    if (renderer.find("llvmpipe") == std::string::npos) return 0;
    const std::size_t bits = renderer.find(" bits)");
    std::size_t from = bits;
    while (from > 0 && renderer[from - 1] >= '0' && renderer[from - 1] <= '9') --from;
    const int width = bits == std::string::npos || from == bits ? 512 : std::atoi(renderer.substr(from, bits - from).c_str());
    return std::clamp(width / 32, 1, 64);
}

// Buffer bindings of shader.hpp (kExtinction: multi-channel volumes only).
enum Binding { kTable, kVisible, kBits, kDist, kCoarse, kNodes, kMacro, kPixels, kCounts, kState, kExtinction, kBindings };

// The loop iterations of shader.hpp's visible() for this table's visible
// set, at most: a few intervals one by one; more, the bisection's
// iterations, then the scan from the first interval whose hi is not below v
// over those whose lo is not above it (one, or more where rounded bounds
// overlap).
int visible_search(const detail::Classification& c) {
    const std::size_t n = c.visible.size();
    if (n <= 8) return int(std::max<std::size_t>(n, 1));
    int bisection = 0;
    while ((std::size_t{1} << bisection) <= n) ++bisection;
    std::size_t scan = 1;
    for (std::size_t i = 0, j = 0; i < n; ++i) {
        j = std::max(j, i);
        while (j + 1 < n && c.visible[j + 1].lo <= c.visible[i].hi) ++j;
        scan = std::max(scan, j - i + 1);
    }
    return bisection + int(std::min<std::size_t>(scan, std::size_t{1} << 20)) + 1;
}

// A visible set as shader.hpp's u_vis holds it: lo, hi, lo closed, hi closed.
std::vector<float> visible_intervals(const detail::Classification& c) {
    std::vector<float> vis;
    for (const auto& r : c.visible) vis.insert(vis.end(), {r.lo, r.hi, r.lo_closed ? 1.0f : 0.0f, r.hi_closed ? 1.0f : 0.0f});
    return vis;
}

// One channel's volume as a 3-D texture, uploaded in slabs of z; throws
// when device memory runs out.
GLuint upload_texture(const Volume& volume) {
    const Dims& d = volume.dims();
    const TexFormat f = tex_format(volume.type());
    GLuint texture = 0;
    glGenTextures(1, &texture);
    glBindTexture(GL_TEXTURE_3D, texture);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAX_LEVEL, 0);
    glTexStorage3D(GL_TEXTURE_3D, 1, f.internal, GLsizei(d[0]), GLsizei(d[1]), GLsizei(d[2]));
    if (const GLenum err = glGetError(); err != GL_NO_ERROR) {
        glDeleteTextures(1, &texture);
        throw Error(err == GL_OUT_OF_MEMORY ? ErrorCode::OutOfMemory : ErrorCode::Internal,
                    std::string(err == GL_OUT_OF_MEMORY ? "out of GPU memory (GL_OUT_OF_MEMORY)" : "OpenGL error " + hex(err)) +
                    " allocating the volume's 3-D texture (" + std::to_string(volume.byte_size() >> 20) + " MiB)");
    }
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    const std::int64_t slice = d[0] * d[1];
    const std::int64_t slab = std::max<std::int64_t>(1, (std::int64_t{64} << 20) / std::max<std::int64_t>(1, slice * 8));
    static_assert(std::endian::native == std::endian::little, "float64 voxels upload as (low, high) words");
    for (std::int64_t z = 0; z < d[2]; z += slab) {
        const std::int64_t n = std::min(slab, d[2] - z);
        const void* src = volume.data() + std::size_t(z * slice) * scalar_size(volume.type());
        glTexSubImage3D(GL_TEXTURE_3D, 0, 0, 0, GLint(z), GLsizei(d[0]), GLsizei(d[1]), GLsizei(n), f.format, f.type, src);
    }
    return texture;
}

}  // namespace

void gl::detail::forget_programs(const void* context) {
    const std::lock_guard<std::mutex> lock(programs_mutex);
    for (auto it = programs.begin(); it != programs.end();) it = it->first.first == context ? programs.erase(it) : std::next(it);
}

struct GlRenderer::State {
    const Volume* volume = nullptr;  // (channel 0's)
    Skip skip = kDefaultSkip;
    std::unique_ptr<detail::SkipStructures> cpu;  // the structures, tables and overlay
    GLuint program = 0;  // the frame's variant (of `variants`)
    // One texture per channel (see the constructor of channels).
    std::array<GLuint, kMaxChannels> textures{};
    int channels = 1;
    GLuint variants[kVariants] = {};
    bool owns_program = true;  // false: the context's cached programs
    GLuint buffers[kBindings] = {};
    std::unique_ptr<GpuTimer> timer;
    std::array<std::int32_t, 3> box_lo{0, 0, 0}, box_hi{0, 0, 0};
    bool box_valid = false, gate = false, have_tf = false;
    std::array<std::int32_t, 3> bit_blocks{1, 1, 1}, dist_dims{1, 1, 1}, coarse_dims{1, 1, 1}, macro_dims{1, 1, 1};
    std::int32_t node_count = 0;
    double prepare_ms = 0, build_ms = 0, volume_upload_ms = 0, tf_upload_ms = 0;
    std::string renderer;
    // llvmpipe's invocations per SIMD batch (0: another driver); see render().
    int loop_lanes = 0;
    // The table of the last frame's step, when it is not the default one.
    mutable double table_step = -1;
    float table_base = 0, table_scale = 0;
    std::int32_t table_first_id = 0;  // nearest sampling: the id of entry 0
    GLint table_visible = 0;
    int table_search = 1;  // loop iterations of the shader's visible-set test, at most
    GLsizeiptr state_bytes = 0;  // the size of buffers[kState] (the rays' state between dispatches)
    // Several channels: each one's table in its slot of buffers[kTable] and
    // buffers[kExtinction] (u_ch_* in shader.hpp), -1 steps until uploaded.
    struct ChannelTable {
        double step = -1;
        float base = 0, scale = 0;
        std::vector<float> visible;  // visible_intervals
        int search = 1;              // visible_search
    };
    std::array<ChannelTable, kMaxChannels> channel_tables;

    GLint loc(const char* name) const { return glGetUniformLocation(program, name); }
    template <class T>
    void upload(Binding b, const std::vector<T>& data, const char* what) {
        // Never empty: a zero-sized storage buffer is unbindable.
        const std::size_t bytes = std::max<std::size_t>(16, data.size() * sizeof(T));
        glBindBuffer(GL_SHADER_STORAGE_BUFFER, buffers[b]);
        glBufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(bytes), nullptr, GL_STATIC_DRAW);
        if (!data.empty()) glBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, GLsizeiptr(data.size() * sizeof(T)), data.data());
        check_gl(std::string("uploading ") + what);
    }
    void upload_table(const detail::Classification& c) {
        upload(kTable, c.rgba, "the TF table");
        upload(kVisible, visible_intervals(c), "the TF's visible set");
        // Uniforms at each frame: the program may be shared with other renderers.
        table_base = c.base;
        table_scale = c.scale;
        table_first_id = std::int32_t(c.first_id);
        table_visible = GLint(c.visible.size());
        table_step = c.step;
        table_search = visible_search(c);
    }
    // Several channels: channel `channel`'s table into its slot, then every
    // channel's visible set again (a few intervals each; the slots of the
    // others' tables stay).
    void upload_channel_table(int channel, const detail::Classification& c) {
        const auto slot = GLintptr(channel) * detail::kTableSize;
        glBindBuffer(GL_SHADER_STORAGE_BUFFER, buffers[kTable]);
        glBufferSubData(GL_SHADER_STORAGE_BUFFER, slot * 16, GLsizeiptr(c.rgba.size() * sizeof(float)), c.rgba.data());
        glBindBuffer(GL_SHADER_STORAGE_BUFFER, buffers[kExtinction]);
        glBufferSubData(GL_SHADER_STORAGE_BUFFER, slot * 4, GLsizeiptr(c.extinction.size() * sizeof(float)),
                        c.extinction.data());
        check_gl("uploading the TF table of channel " + std::to_string(channel));
        ChannelTable& t = channel_tables[std::size_t(channel)];
        t = {c.step, c.base, c.scale, visible_intervals(c), visible_search(c)};
        std::vector<float> vis;
        for (int ch = 0; ch < channels; ++ch)
            vis.insert(vis.end(), channel_tables[std::size_t(ch)].visible.begin(), channel_tables[std::size_t(ch)].visible.end());
        upload(kVisible, vis, "the TFs' visible sets");
    }
    // After set_transfer_function (`channel`, or -1: every channel) or
    // set_value_range: the default step's tables of the channels that
    // changed.
    void upload_tables(int channel) {
        const double step = RenderOptions{}.step;
        if (channels == 1) return upload_table(*cpu->table(step));
        for (int ch = 0; ch < channels; ++ch)
            if (channel < 0 || ch == channel) upload_channel_table(ch, *cpu->table(step, ch));
    }
    // The tables of the frame's step (a TF's first frame at another step
    // than the default: its tables made and uploaded).
    void tables_for_step(double step) {
        if (channels == 1) {
            if (step != table_step) upload_table(*cpu->table(step));
            return;
        }
        for (int ch = 0; ch < channels; ++ch)
            if (channel_tables[std::size_t(ch)].step != step) upload_channel_table(ch, *cpu->table(step, ch));
    }
    // After the CPU structures' preparation: the textures and programs.
    void prepare();
    bool prepared = false;  // prepare() ran (in a context): GL objects to free
    ~State();
    // The occupancy bits, block distances, tree and macrocells of the
    // current TFs (the union's, for several channels).
    void upload_structures();
    // After a TF edit of `channel` (-1: every channel).
    void tf_changed(int channel);
};

namespace {

// Throws unless every axis of `d` fits the device's 3-D textures.
void check_texture_size(const Dims& d) {
    GLint max_side = 0;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max_side);
    if (d[0] > max_side || d[1] > max_side || d[2] > max_side)
        throw Error(ErrorCode::Unsupported, "volume " + std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]) +
                    " exceeds this GL device's largest 3-D texture (" + std::to_string(max_side) +
                    " per side, GL_MAX_3D_TEXTURE_SIZE; kdskip does not brick volumes on the GPU): render it with "
                    "--device cpu, or resample it");
}

}  // namespace

GlRenderer::GlRenderer(const Volume& volume, Skip skip, int threads, Sampling sampling)
    : s_(std::make_unique<State>()) {
    require_context();
    Stopwatch clock;
    s_->cpu = std::make_unique<detail::SkipStructures>(volume, skip, threads, kDefaultBuilder, sampling);
    s_->prepare();
    s_->prepare_ms = clock.ms();
}

// Several channels: one texture per channel, each as a single volume's
// (integer types as integer textures, float64 as its two words), rather
// than one texture of the channels interleaved as components: every type
// keeps its format (float64's two words per channel do not fit four
// components for three or four channels), the upload needs no interleaving
// copy of the volume on the host, and a channel's texture is what a volume
// of one channel uploads. The price is a texelFetch per corner and channel
// (interleaved: one per corner for all); measured on llvmpipe, a sample of
// four channels costs about twice one of one channel (docs/rendering.md,
// "GPU"), most of a sample's cost being the march's, not the fetches'.
// (Interleaving was not measured: it needs the channels interpolated
// together, as vectors, which the per-channel loop of shader.hpp is not.)
GlRenderer::GlRenderer(std::vector<Volume> channels, Skip skip, int threads) : s_(std::make_unique<State>()) {
    require_context();
    Stopwatch clock;
    s_->cpu = std::make_unique<detail::SkipStructures>(std::move(channels), skip, threads, kDefaultBuilder);
    s_->prepare();
    s_->prepare_ms = clock.ms();
}

void GlRenderer::State::prepare() {
    State& s = *this;
    s.prepared = true;
    s.volume = &s.cpu->volume();
    s.channels = s.cpu->channels();
    s.skip = s.cpu->skip();
    s.renderer = gl::current_renderer();
    s.loop_lanes = llvmpipe_lanes(s.renderer);
    check_texture_size(s.volume->dims());
    s.program = s.variants[0] = program_for(s.volume->type(), s.channels, 0, s.owns_program);
    s.timer = std::make_unique<GpuTimer>();
    glGenBuffers(kBindings, s.buffers);
    if (s.channels > 1) {
        // The tables' slots, filled channel by channel (upload_channel_table).
        glBindBuffer(GL_SHADER_STORAGE_BUFFER, s.buffers[kTable]);
        glBufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(s.channels) * detail::kTableSize * 16, nullptr, GL_STATIC_DRAW);
        glBindBuffer(GL_SHADER_STORAGE_BUFFER, s.buffers[kExtinction]);
        glBufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(s.channels) * detail::kTableSize * 4, nullptr, GL_STATIC_DRAW);
        check_gl("allocating the TF tables");
    }
    s.timer->begin();
    try {
        for (int ch = 0; ch < s.channels; ++ch) s.textures[std::size_t(ch)] = upload_texture(s.cpu->volume(ch));
    } catch (...) {
        s.timer->end_ms();
        throw;
    }
    s.volume_upload_ms = s.timer->end_ms();
    check_gl("uploading the volume's 3-D texture (" + std::to_string(s.volume->byte_size() * std::size_t(s.channels) >> 20) +
             " MiB)");
}

GlRenderer::~GlRenderer() = default;

// (Also when a constructor throws: a texture that did not fit frees those before it.)
GlRenderer::State::~State() {
    if (!prepared) return;  // (no GL call without a context)
    timer.reset();
    glDeleteBuffers(kBindings, buffers);
    for (GLuint t : textures)
        if (t) glDeleteTextures(1, &t);
    if (owns_program)
        for (GLuint v : variants)
            if (v) glDeleteProgram(v);
}

void GlRenderer::set_transfer_function(const TransferFunction& tf, const TreeParams& params) {
    Stopwatch clock;
    s_->cpu->set_transfer_function(tf, params);
    s_->tf_changed(-1);
    s_->build_ms = clock.ms();
}

void GlRenderer::set_transfer_function(int channel, const TransferFunction& tf, const TreeParams& params) {
    Stopwatch clock;
    s_->cpu->set_transfer_function(channel, tf, params);
    s_->tf_changed(channel);
    s_->build_ms = clock.ms();
}

void GlRenderer::State::tf_changed(int channel) {
    gate = cpu->gate_by_bits();
    timer->begin();
    upload_tables(channel);
    upload_structures();
    tf_upload_ms = timer->end_ms();
    have_tf = cpu->has_transfer_function();
}

void GlRenderer::State::upload_structures() {
    State& s = *this;
    const detail::SkipStructures& cpu = *s.cpu;
    // The per-cell bits (every line, an empty block's zero) and the block
    // distances.
    std::vector<std::uint32_t> bits, dist, coarse;
    if (const detail::BlockDistance* distances = cpu.blocks()) {
        const detail::CellBitsView b = cpu.bits();
        const auto& nb = b.blocks;
        bits.assign(b.rows, b.rows + std::size_t(nb[0] * nb[1] * nb[2] * 16));
        s.bit_blocks = {std::int32_t(nb[0]), std::int32_t(nb[1]), std::int32_t(nb[2])};
        const detail::BlockDistance& bd = *distances;
        s.dist_dims = bd.dims();
        const std::size_t blocks = std::size_t(bd.dims()[0]) * std::size_t(bd.dims()[1]) * std::size_t(bd.dims()[2]);
        dist.assign((blocks + 3) / 4, 0u);
        std::memcpy(dist.data(), bd.data(), blocks);
        s.coarse_dims = bd.coarse_dims();
        const auto& nc = bd.coarse_dims();
        coarse.assign((std::size_t(nc[0]) * std::size_t(nc[1]) * std::size_t(nc[2]) + 3) / 4, 0u);
        std::size_t i = 0;
        for (std::int32_t z = 0; z < nc[2]; ++z)
            for (std::int32_t y = 0; y < nc[1]; ++y)
                for (std::int32_t x = 0; x < nc[0]; ++x, ++i)
                    coarse[i / 4] |= std::uint32_t(bd.coarse_distance(x, y, z)) << (8 * (i % 4));
        // The hybrid rays' box: the occupied blocks', one cell wider all round.
        const auto& lo = bd.occupied_lo();
        const auto& hi = bd.occupied_hi();
        s.box_valid = lo[0] < hi[0] && lo[1] < hi[1] && lo[2] < hi[2];
        for (int a = 0; a < 3; ++a) {
            s.box_lo[std::size_t(a)] = std::max(lo[std::size_t(a)] - 1, 0);
            s.box_hi[std::size_t(a)] = std::min<std::int32_t>(hi[std::size_t(a)] + 1, std::int32_t(b.grid[std::size_t(a)]));
        }
    }
    s.upload(kBits, bits, "the occupancy bits");
    s.upload(kDist, dist, "the block distances");
    s.upload(kCoarse, coarse, "the coarse block distances");

    // The tree's nodes as the tree file stores them (40 bytes each); only
    // kdtree rays walk them (hybrid's tree waits for tree()).
    std::vector<std::int32_t> nodes;
    static_assert(sizeof(Node) == 40);
    if (s.skip == Skip::KdTree) {
        const Tree& tree = cpu.tree();
        nodes.resize(tree.nodes.size() * 10);
        if (!tree.nodes.empty()) std::memcpy(nodes.data(), tree.nodes.data(), tree.nodes.size() * sizeof(Node));
    }
    s.node_count = std::int32_t(nodes.size() / 10);
    s.upload(kNodes, nodes, "the tree");

    std::vector<std::uint32_t> macro;
    if (const detail::Macrocells* g = cpu.grid()) {
        macro.assign(std::size_t((g->count() + 3) / 4), 0u);
        for (std::int64_t m = 0; m < g->count(); ++m)
            if (g->visible(m)) macro[std::size_t(m / 4)] |= 1u << (8 * (m % 4));
        s.macro_dims = {std::int32_t(g->dims()[0]), std::int32_t(g->dims()[1]), std::int32_t(g->dims()[2])};
    }
    s.upload(kMacro, macro, "the macrocells");
}

Image GlRenderer::render(const Camera& camera, const RenderOptions& o, GlRenderStats* stats) const {
    check_render_input(camera, o);
    State& s = *s_;
    if (!s.have_tf)  // (the CPU's words: which channel has no TF)
        for (int ch = 0; ch < s.channels; ++ch) s.cpu->transfer_function(ch);
    detail::check_samples_per_ray(s.volume->dims(), s.volume->spacing(), o.step);
    Stopwatch clock;
    s.tables_for_step(o.step);
    const detail::View view(camera, *s.volume, o.width, o.height);
    const std::size_t pixels = std::size_t(o.width) * std::size_t(o.height);
    const bool count = stats != nullptr;
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, s.buffers[kPixels]);
    glBufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(pixels * 4), nullptr, GL_STREAM_READ);
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, s.buffers[kCounts]);
    glBufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(count ? pixels * 8 : 16), nullptr, GL_STREAM_READ);
    check_gl("allocating the image (" + std::to_string(o.width) + "x" + std::to_string(o.height) + ")");

    // On llvmpipe (llvmpipe_lanes) a long ray would silently stop short: each
    // dispatch there takes at most `chunk` samples of every ray. A sample
    // costs a march iteration and the visible-set test's (and the shading's
    // three), or a march iteration and a leap's probe (up to 6); the
    // traversal takes the rest of a lane's share: the DDA's macrocells, the
    // tree's nodes (each popped once, restarts aside; at most half the share,
    // so that a ray through a tree of thousands of nodes keeps its samples'
    // budget). Several channels: the channel loop's iteration and each
    // channel's visible-set test and shading. The rays' colour, transmittance and termination wait in a
    // buffer between dispatches. One dispatch for most frames there (the
    // aneurism at step 1, shaded or not), and always on other drivers.
    std::int64_t chunk = std::numeric_limits<std::int32_t>::max(), dispatches = 1;
    if (s.loop_lanes > 0) {
        const Dims& d = s.volume->dims();
        const auto& sp = s.volume->spacing();
        const double diagonal = std::hypot(double(d[0] - 1) * sp[0], double(d[1] - 1) * sp[1], double(d[2] - 1) * sp[2]);
        const std::int64_t ray_samples = std::int64_t(diagonal / (o.step * std::min({sp[0], sp[1], sp[2]}))) + 2;
        const std::int64_t share = 65535 / s.loop_lanes;
        std::int64_t traversal = 64;  // the setup's and the hybrid box's
        if (s.skip == Skip::Grid) traversal += std::int64_t(s.macro_dims[0]) + s.macro_dims[1] + s.macro_dims[2];
        if (s.skip == Skip::KdTree) traversal += std::int64_t(s.node_count);
        traversal = std::min(traversal, share / 2);
        std::int64_t classify = s.table_search + (o.shading ? 3 : 0);
        if (s.channels > 1) {
            classify = 0;
            for (int ch = 0; ch < s.channels; ++ch)
                classify += 1 + s.channel_tables[std::size_t(ch)].search + (o.shading ? 3 : 0);
        }
        const std::int64_t per_sample = 2 + std::max<std::int64_t>(classify, 6);
        chunk = std::max<std::int64_t>(1, (share - traversal) / per_sample);
        dispatches = (ray_samples + chunk - 1) / chunk;
    }
    const ScalarType type = s.volume->type();
    const bool small_ints = type != ScalarType::Float32 && type != ScalarType::Float64 && type != ScalarType::Int32;
    bool extreme_spacing = false;
    for (double x : s.volume->spacing()) extreme_spacing = extreme_spacing || !(x >= 1e-10 && x <= 1e10);
    const bool nearest = s.cpu->sampling() == Sampling::Nearest;
    GLint most_visible = s.table_visible;
    std::array<GLint, 2 * kMaxChannels> channel_visible{};  // u_ch_vis: first, count
    std::array<float, kMaxChannels> channel_base{}, channel_scale{};
    if (s.channels > 1) {
        GLint first = 0;
        for (int ch = 0; ch < s.channels; ++ch) {
            const State::ChannelTable& t = s.channel_tables[std::size_t(ch)];
            const auto count = GLint(t.visible.size() / 4);
            channel_visible[std::size_t(2 * ch)] = first;
            channel_visible[std::size_t(2 * ch + 1)] = count;
            channel_base[std::size_t(ch)] = t.base;
            channel_scale[std::size_t(ch)] = t.scale;
            first += count;
            most_visible = std::max(most_visible, count);
        }
    }
    const int variant = nearest ? kNearest | (dispatches > 1 ? kChunked : 0)
                                : (most_visible > 8 ? kBisect : 0) | (dispatches > 1 ? kChunked : 0) |
                                      (o.shading && small_ints && extreme_spacing ? kScaled : 0);
    if (!s.variants[variant]) s.variants[variant] = program_for(type, s.channels, variant, s.owns_program);
    s.program = s.variants[variant];

    const GLuint p = s.program;
    auto dvec3 = [&](const char* name, const detail::Vec3& v) { glProgramUniform3d(p, s.loc(name), v[0], v[1], v[2]); };
    auto ivec3 = [&](const char* name, const std::array<std::int32_t, 3>& v) {
        glProgramUniform3i(p, s.loc(name), v[0], v[1], v[2]);
    };
    const auto basis = view.basis();
    dvec3("u_eye", basis.eye);
    dvec3("u_forward", basis.forward);
    dvec3("u_right", basis.right);
    dvec3("u_up", basis.up);
    glProgramUniform2d(p, s.loc("u_half"), basis.half_w, basis.half_h);
    glProgramUniform1i(p, s.loc("u_ortho"), view.ortho() ? 1 : 0);
    glProgramUniform2i(p, s.loc("u_size"), o.width, o.height);
    const Dims& d = s.volume->dims();
    const auto& sp = s.volume->spacing();
    glProgramUniform3d(p, s.loc("u_spacing"), sp[0], sp[1], sp[2]);
    {
        // The 8- and 16-bit shading's 1 / (2 spacing) as a float mantissa
        // and an exponent: as a float it overflows or underflows for
        // spacings far from 1 (shader.hpp's shade).
        float m[3];
        int e[3];
        for (std::size_t a = 0; a < 3; ++a) m[a] = float(std::frexp(0.5 / sp[a], &e[a]));
        glProgramUniform3f(p, s.loc("u_grad_m"), m[0], m[1], m[2]);
        glProgramUniform3i(p, s.loc("u_grad_e"), e[0], e[1], e[2]);
    }
    ivec3("u_dims", {std::int32_t(d[0]), std::int32_t(d[1]), std::int32_t(d[2])});
    glProgramUniform1d(p, s.loc("u_dt"), o.step * std::min({sp[0], sp[1], sp[2]}));
    glProgramUniform1d(p, s.loc("u_eps"), 1e-5 * double(std::max<std::int64_t>({1, d[0], d[1], d[2]})));
    glProgramUniform1d(p, s.loc("u_inf"), std::numeric_limits<double>::infinity());
    const int mode = s.skip == Skip::None ? 0 : s.skip == Skip::KdTree ? 1 : s.skip == Skip::Grid ? 2 : 3;
    glProgramUniform1i(p, s.loc("u_mode"), mode);
    glProgramUniform1i(p, s.loc("u_shading"), o.shading ? 1 : 0);
    glProgramUniform1i(p, s.loc("u_transparent"), o.transparent ? 1 : 0);
    glProgramUniform1i(p, s.loc("u_gate"), s.gate ? 1 : 0);
    glProgramUniform1i(p, s.loc("u_count"), count ? 1 : 0);
    ivec3("u_box_lo", s.box_lo);
    ivec3("u_box_hi", s.box_hi);
    glProgramUniform1i(p, s.loc("u_box_valid"), s.box_valid ? 1 : 0);
    ivec3("u_bit_blocks", s.bit_blocks);
    ivec3("u_dist_dims", s.dist_dims);
    ivec3("u_coarse_dims", s.coarse_dims);
    ivec3("u_macro_dims", s.macro_dims);
    glProgramUniform1i(p, s.loc("u_node_count"), s.node_count);
    glProgramUniform1f(p, s.loc("u_base"), s.table_base);
    glProgramUniform1f(p, s.loc("u_scale"), s.table_scale);
    glProgramUniform1i(p, s.loc("u_first_id"), s.table_first_id);
    glProgramUniform1i(p, s.loc("u_nvis"), s.table_visible);
    glProgramUniform1i(p, s.loc("u_volume"), 0);
    if (s.channels > 1) {
        glProgramUniform1fv(p, s.loc("u_ch_base"), s.channels, channel_base.data());
        glProgramUniform1fv(p, s.loc("u_ch_scale"), s.channels, channel_scale.data());
        glProgramUniform2iv(p, s.loc("u_ch_vis"), s.channels, channel_visible.data());
    }
    check_gl("setting the ray caster's uniforms");

    glBindBuffer(GL_SHADER_STORAGE_BUFFER, s.buffers[kState]);
    // (reallocated only when its size changes, not on every frame)
    if (const auto state_bytes = GLsizeiptr(dispatches > 1 ? pixels * 32 : 16); state_bytes != s.state_bytes) {
        glBufferData(GL_SHADER_STORAGE_BUFFER, state_bytes, nullptr, GL_STREAM_COPY);
        check_gl("allocating the rays' state (" + std::to_string(o.width) + "x" + std::to_string(o.height) + ")");
        s.state_bytes = state_bytes;
    }

    glUseProgram(p);
    for (int ch = 0; ch < s.channels; ++ch) {
        glActiveTexture(GLenum(GL_TEXTURE0 + ch));
        glBindTexture(GL_TEXTURE_3D, s.textures[std::size_t(ch)]);
    }
    glActiveTexture(GL_TEXTURE0);
    for (int b = 0; b < (s.channels > 1 ? kBindings : kExtinction); ++b)
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, GLuint(b), s.buffers[b]);
    glFinish();  // the uploads above are not the frame's
    Stopwatch dispatch_clock;
    s.timer->begin();
    for (std::int64_t i = 0; i < dispatches; ++i) {
        glProgramUniform1i(p, s.loc("u_k_begin"), GLint(i * chunk));
        glProgramUniform1i(p, s.loc("u_k_end"), GLint(i + 1 == dispatches ? std::numeric_limits<std::int32_t>::max() : (i + 1) * chunk));
        glProgramUniform1i(p, s.loc("u_first"), i == 0 ? 1 : 0);
        glProgramUniform1i(p, s.loc("u_last"), i + 1 == dispatches ? 1 : 0);
        if (i > 0) glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
        glDispatchCompute(GLuint((o.width + 7) / 8), GLuint((o.height + 7) / 8), 1);
    }
    const double gpu_ms = s.timer->end_ms();
    glFinish();
    const double dispatch_ms = dispatch_clock.ms();
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    check_gl("rendering");

    Image img;
    img.width = o.width;
    img.height = o.height;
    img.rgba.resize(pixels * 4);
    glBindBuffer(GL_SHADER_STORAGE_BUFFER, s.buffers[kPixels]);
    glGetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, GLsizeiptr(pixels * 4), img.rgba.data());
    if (stats) {
        std::vector<std::uint32_t> counts(pixels * 2);
        glBindBuffer(GL_SHADER_STORAGE_BUFFER, s.buffers[kCounts]);
        glGetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, GLsizeiptr(pixels * 8), counts.data());
        stats->rays = stats->samples = 0;
        for (std::size_t i = 0; i < pixels; ++i) {
            stats->rays += counts[2 * i];
            stats->samples += counts[2 * i + 1];
        }
        stats->steps = -1;  // not counted on the GPU
        stats->samples_occupied = -1;
        stats->renderer = s.renderer;
        stats->frame_ms = gpu_ms;
        stats->dispatch_ms = dispatch_ms;
        stats->upload_ms = s.volume_upload_ms + s.tf_upload_ms;
    }
    check_gl("reading the image back");
    glUseProgram(0);
    if (stats) stats->ms = clock.ms();
    return img;
}

void GlRenderer::draw_boxes(Image& image, const Camera& camera, std::array<std::uint8_t, 4> rgba) const {
    s_->cpu->draw_boxes(image, camera, rgba);
}

int GlRenderer::threads() const { return s_->cpu->threads(); }
int GlRenderer::channels() const { return s_->channels; }
std::array<double, 2> GlRenderer::value_range(int channel) const { return s_->cpu->value_range(channel); }
void GlRenderer::set_value_range(double lo, double hi, int channel) {
    State& s = *s_;
    s.cpu->set_value_range(lo, hi, channel);
    // (A channel's table once it has a TF: a single volume's, or each of several channels'.)
    const bool has_tf = s.channels == 1 ? s.have_tf : s.channel_tables[std::size_t(channel)].step >= 0;
    if (has_tf) s.upload_tables(channel);
}

Skip GlRenderer::skip() const { return s_->skip; }
double GlRenderer::prepare_ms() const { return s_->prepare_ms; }
double GlRenderer::build_ms() const { return s_->build_ms; }
double GlRenderer::volume_upload_ms() const { return s_->volume_upload_ms; }
double GlRenderer::tf_upload_ms() const { return s_->tf_upload_ms; }
const Tree& GlRenderer::tree() const { return s_->cpu->tree(); }
std::int64_t GlRenderer::boxes() const { return s_->cpu->boxes(); }

}  // namespace kdskip
