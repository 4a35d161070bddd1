#include "render_command.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/core.h>

#include "errors.hpp"
#include "output_files.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/render/replay.hpp"
#ifdef TBE_HAVE_RENDER
#include "tbe/render/episode_render.hpp"
#endif

namespace tbe::cli {
namespace {

namespace fs = std::filesystem;

struct RenderCommandOptions {
  std::string log;
  std::string out;
  std::string scene;
  int width = 640;
  int height = 480;
  double fps = 25;
  std::string camera = "oblique";
  bool video = false;
};

#ifdef TBE_HAVE_RENDER

// The first executable `ffmpeg` on PATH, or "".
std::string find_ffmpeg() {
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(start, end - start)) / "ffmpeg";
    if (end > start && ::access(candidate.c_str(), X_OK) == 0) {
      std::error_code ec;
      const fs::path absolute = fs::absolute(candidate, ec);  // ffmpeg runs in another directory
      return ec ? "" : absolute.string();
    }
    start = end + 1;
  }
  return "";
}

// Runs ffmpeg on DIR/frame_%05d.png into DIR/episode.mp4 (through a temporary file). Returns
// false if it fails. ffmpeg runs in DIR and is given only names made here, each as a file: URL:
// no part of DIR reaches it, so none is read as an option ("-y"), a protocol ("pipe:") or an
// image sequence pattern ("%d").
bool encode_video(const std::string& ffmpeg, const fs::path& dir, double fps) {
  const std::string tmp_name = "episode.mp4.tmp." + std::to_string(::getpid());
  const std::string rate = fmt::format("{}", fps);
  std::vector<std::string> args = {ffmpeg,
                                   "-nostdin",
                                   "-y",
                                   "-loglevel",
                                   "error",
                                   "-framerate",
                                   rate,
                                   "-f",
                                   "image2",
                                   "-pattern_type",
                                   "sequence",
                                   "-i",
                                   "file:frame_%05d.png",
                                   "-vf",
                                   "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                                   "-c:v",
                                   "libx264",
                                   "-pix_fmt",
                                   "yuv420p",
                                   "-f",
                                   "mp4",
                                   "file:" + tmp_name};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  const pid_t pid = ::fork();
  if (pid < 0) return false;
  if (pid == 0) {
    if (::chdir(dir.c_str()) != 0) ::_exit(127);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  const fs::path tmp = dir / tmp_name;
  if (::waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::error_code ec;
    fs::remove(tmp, ec);
    return false;
  }
  std::error_code ec;
  fs::rename(tmp, dir / "episode.mp4", ec);
  return !ec;
}

// Removes frame_NNNNN.png files from an earlier, longer render (numbers >= first), so that the
// frames in `dir` and the video are this episode's only.
void remove_stale_frames(const fs::path& dir, std::size_t first) {
  for (std::size_t k = first;; ++k) {
    std::error_code ec;
    if (!fs::remove(dir / fmt::format("frame_{:05d}.png", k), ec)) break;
  }
}

#endif

void run_render(const RenderCommandOptions& o) {
  // CLI11 takes the `--` that ends the options as --out's value; a directory named so is ./--.
  if (o.out == "--") throw UsageError("render --out: give a directory (`--` ends the options)");
  if (o.out.empty()) throw UsageError("render --out: give a directory (not an empty path)");
  note_input(o.log);
  const render::EpisodeReplay replay = render::read_episode_log(o.log);
  const fs::path scene_path = o.scene.empty() ? replay.scene_file : fs::path(o.scene);
  note_input(scene_path);
  // The log's robot through the config's `robot:` reader (JSON is YAML): a bad one is the
  // reader's one-line error, naming the log.
  const RobotDescription robot =
      replay.robot_json.empty()
          ? RobotDescription{}
          : parse_episode_config("robot: " + replay.robot_json, o.log + " scene.robot").robot;
  const PandaScene scene = PandaScene::load(scene_path, replay.object, robot);
  render::check_same_scene(replay, scene, o.log);
  // Every check of the log before any output: a log too long for --fps writes nothing.
  (void)render::plan_pictures(replay, o.fps);
#ifndef TBE_HAVE_RENDER
  throw UsageError(
      "render: this tbe_sim was built without rendering (OSMesa or lodepng not found at configure "
      "time, or TBE_WITH_RENDER=OFF: install libosmesa6-dev and liblodepng-dev, then configure "
      "again)");
#else
  render::RenderOptions ro;
  ro.width = o.width;
  ro.height = o.height;
  ro.fps = o.fps;
  ro.camera = render::camera_view_from_string(o.camera);
  const fs::path dir(o.out);
  ensure_output_dir(dir);
  const render::RenderStats stats = render::render_episode(
      replay, scene, ro, [&](const std::string& name, const std::string& png) {
        write_file_atomically(dir / name, png);
      });
  remove_stale_frames(dir, stats.frames);
  fmt::print(
      "render: {} frames at {} fps and {} key frames, {} x {}, camera {}, in {}: {:.1f} ms per "
      "frame\n",
      stats.frames, o.fps, stats.key_frames, o.width, o.height, o.camera, dir.string(),
      stats.ms_per_frame);
  if (o.video) {
    const std::string ffmpeg = find_ffmpeg();
    if (ffmpeg.empty()) {
      throw UsageError("render --video: ffmpeg not found on PATH (the frames are in " +
                       dir.string() + ")");
    }
    if (!encode_video(ffmpeg, dir, o.fps)) {
      throw UsageError("render --video: ffmpeg failed (the frames are in " + dir.string() + ")");
    }
    fmt::print("render: {}\n", (dir / "episode.mp4").string());
  }
#endif
}

}  // namespace

CLI::App* add_render_command(CLI::App& app) {
  auto o = std::make_shared<RenderCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "replay a --log in 3D, offscreen (software GL; a build with OSMesa and lodepng): "
      "frame_NNNNN.png at --fps, iteration_NN.png after each iteration's filter step, with "
      "--video episode.mp4 (ffmpeg)");
  cmd->add_option("log", o->log, "a log written by `tbe_sim --log`")->required();
  cmd->add_option("--out", o->out, "output directory (made if missing)")->required();
  cmd->add_option("--scene", o->scene,
                  "the scene to draw (default: the log's); must be the scene the episode ran in");
  cmd->add_option("--width", o->width, "pixels (640)")->check(CLI::Range(16, 4096));
  cmd->add_option("--height", o->height, "pixels (480)")->check(CLI::Range(16, 4096));
  cmd->add_option("--fps", o->fps, "frames per second of episode time (25)")
      ->check(CLI::Range(0.01, 1000.0));
  cmd->add_option("--camera", o->camera, "oblique (default), top or side")
      ->check(CLI::IsMember({"oblique", "top", "side"}));
  cmd->add_flag("--video", o->video, "also encode episode.mp4 with ffmpeg (H.264)");
  cmd->callback([o] { run_render(*o); });
  return cmd;
}

}  // namespace tbe::cli
