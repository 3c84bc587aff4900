// SPDX-License-Identifier: Apache-2.0
// kdskip::gl without OpenGL: built when CMake found no epoxy / EGL
// (KDSKIP_GL=OFF, or AUTO without them); every entry point says so.
#include "kdskip/error.hpp"
#include "kdskip/gl.hpp"

namespace kdskip {

namespace {
[[noreturn]] void unavailable() {
    throw Error(ErrorCode::Unsupported, "kdskip was built without OpenGL (libepoxy-dev and libegl-dev were not found): --device gl is "
                "unavailable");
}
}  // namespace

namespace gl {
bool available() { return false; }
std::vector<DeviceInfo> list_devices() { unavailable(); }
std::vector<DisplayInfo> probe_displays() { unavailable(); }
std::string current_renderer() { unavailable(); }
struct HeadlessContext::State {};
HeadlessContext::HeadlessContext() { unavailable(); }
HeadlessContext::~HeadlessContext() = default;
void HeadlessContext::make_current() const { unavailable(); }
CurrentScope::CurrentScope(const HeadlessContext&) { unavailable(); }
CurrentScope::~CurrentScope() = default;
}  // namespace gl

struct GlRenderer::State {};
GlRenderer::GlRenderer(const Volume&, Skip, int, Sampling) { unavailable(); }
GlRenderer::GlRenderer(std::vector<Volume>, Skip, int) { unavailable(); }
GlRenderer::~GlRenderer() = default;
void GlRenderer::set_transfer_function(const TransferFunction&, const TreeParams&) { unavailable(); }
void GlRenderer::set_transfer_function(int, const TransferFunction&, const TreeParams&) { unavailable(); }
int GlRenderer::channels() const { unavailable(); }
Image GlRenderer::render(const Camera&, const RenderOptions&, GlRenderStats*) const { unavailable(); }
void GlRenderer::draw_boxes(Image&, const Camera&, std::array<std::uint8_t, 4>) const { unavailable(); }
Skip GlRenderer::skip() const { unavailable(); }
int GlRenderer::threads() const { unavailable(); }
std::array<double, 2> GlRenderer::value_range(int) const { unavailable(); }
void GlRenderer::set_value_range(double, double, int) { unavailable(); }
double GlRenderer::prepare_ms() const { unavailable(); }
double GlRenderer::build_ms() const { unavailable(); }
double GlRenderer::volume_upload_ms() const { unavailable(); }
double GlRenderer::tf_upload_ms() const { unavailable(); }
const Tree& GlRenderer::tree() const { unavailable(); }
std::int64_t GlRenderer::boxes() const { unavailable(); }

}  // namespace kdskip
