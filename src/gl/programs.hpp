// SPDX-License-Identifier: Apache-2.0
#pragma once
// Compiled ray-casting programs, kept per HeadlessContext, volume type and
// channel count: a GlRenderer per volume (or per skip mode, as the tests
// make them) then compiles its shader once per context instead of every
// time (llvmpipe's compile takes seconds without Mesa's disk cache).

namespace kdskip::gl::detail {

// The current context when it is a live HeadlessContext's, else nullptr
// (another context, or none: no caching).
const void* current_headless_context();
// Forgets the programs of a HeadlessContext that is going away.
void forget_programs(const void* context);

}  // namespace kdskip::gl::detail
