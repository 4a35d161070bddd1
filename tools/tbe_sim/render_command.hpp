// `tbe_sim render LOG.jsonl --out DIR`: the episode of a `--log` replayed in 3D, offscreen
// (frames, one key frame per iteration, optionally a video). Built with rendering only when
// OSMesa and lodepng were found at configure time; otherwise the command says so (exit 2).
#pragma once

#include <CLI/CLI.hpp>

namespace tbe::cli {

// Registers `render` on `app`; it runs as a callback inside app.parse().
CLI::App* add_render_command(CLI::App& app);

}  // namespace tbe::cli
