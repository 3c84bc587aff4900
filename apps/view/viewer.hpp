// SPDX-License-Identifier: Apache-2.0
#pragma once
// The window of `kdskip view` (GLFW + Dear ImGui; docs/viewer.md).
#include "commands.hpp"

namespace kdskip::view {

// Opens the window and runs until it is closed, or plays --script /
// takes --screenshot and returns 0. kdskip::Error for bad options, a bad
// volume, or no display.
int run(const cli::ViewOptions& options);

}  // namespace kdskip::view
