// SPDX-License-Identifier: Apache-2.0
// `kdskip view`: its options, and the window of apps/view/ where GLFW 3.3
// and Dear ImGui were found when building (cmake/kdskipViewer.cmake); else
// one error line that says what is missing.
#include <CLI/CLI.hpp>

#include "commands.hpp"
#ifdef KDSKIP_HAVE_VIEWER
#include "view/viewer.hpp"
#endif
// Why there is no viewer (cmake/kdskipViewer.cmake says; a target that
// compiles apps/ without it, as fuzz/ does, has none).
#ifndef KDSKIP_VIEWER_MISSING
#define KDSKIP_VIEWER_MISSING "not configured with it"
#endif

namespace kdskip::cli {

void add_view_options(CLI::App* v, ViewOptions& o) {
    one_of(v->add_option("--device", o.device, "renderer: cpu (progressive), gl (the GPU ray caster)"), "device",
           {"cpu", "gl"})
        ->capture_default_str();
    v->add_option("--camera", o.camera, "initial orbit camera, as `kdskip render --camera` takes it")
        ->type_name("AZ,EL[,DIST]")
        ->default_str(RenderOptions::default_camera());
    v->add_option("--size", o.size, "size of the 3-D view in pixels (the TF editor is beside it)")
        ->type_name("WxH")
        ->capture_default_str();
    one_of(v->add_option("--skip", o.skip, "initial empty-space skipping (a toggle in the window)"), "skip mode",
           skip_names())
        ->capture_default_str();
    add_threads_option(v, o.threads, "render and rebuild threads (default: all cores)");
    v->add_option("--screenshot", o.screenshot,
                  "save the window as PNG after the first full frame and exit (with --script: after the script)")
        ->type_name("FILE.png");
    v->add_option("--script", o.script, "play UI actions frame by frame (docs/viewer.md), then exit")
        ->type_name("FILE.json");
    v->add_option("--log", o.log, "write one JSON object per frame (JSON Lines; docs/viewer.md)")->type_name("FILE");
    v->add_flag("--force", o.force, "overwrite --screenshot and --log files");
}

int run_view(const ViewOptions& o) {
#ifdef KDSKIP_HAVE_VIEWER
    return view::run(o);
#else
    (void)o;
    throw Error("view: this kdskip was built without the viewer (" KDSKIP_VIEWER_MISSING
                "; scripts/install-deps.sh installs GLFW and Dear ImGui, then reconfigure)");
#endif
}

}  // namespace kdskip::cli
