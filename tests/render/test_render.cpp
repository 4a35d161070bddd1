// Offscreen rendering of a short episode's log (tbe_sim render), headless: the pictures are real
// (many colours; the true box's colour at its projected centre, the arm's at the hand), the belief
// is drawn, and the command writes its frames, key frames and (with ffmpeg) the video.
#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <string>

#include <mujoco/mujoco.h>

#include "support/episode_log.hpp"
#include "support/subprocess.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/render/episode_render.hpp"
#include "tbe/render/replay.hpp"

namespace fs = std::filesystem;
using tbe::test::count_lines;
using tbe::test::run_process;

namespace {

std::size_t colours(const tbe::render::Image& img) {
  std::set<int> seen;
  for (std::size_t i = 0; i + 2 < img.rgb.size(); i += 3) {
    seen.insert((img.rgb[i] << 16) | (img.rgb[i + 1] << 8) | img.rgb[i + 2]);
  }
  return seen.size();
}

std::array<int, 3> at(const tbe::render::Image& img, const std::array<double, 2>& px) {
  const int c = std::clamp(static_cast<int>(px[0]), 0, img.width - 1);
  const int r = std::clamp(static_cast<int>(px[1]), 0, img.height - 1);
  return img.pixel(c, r);
}

}  // namespace

TEST_CASE("render: the frames of a logged episode show the box, the arm and the belief") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_render";
  fs::remove_all(dir);
  const fs::path log = tbe::test::short_episode_log(dir);
  const tbe::render::EpisodeReplay replay = tbe::render::read_episode_log(log);
  REQUIRE(replay.iterations >= 1);
  REQUIRE(replay.segments.size() == replay.iterations + 1);  // the iterations, then the grasp
  CHECK(replay.segments.back().iteration == 0);
  const tbe::PandaScene scene = tbe::PandaScene::load(replay.scene_file);
  tbe::render::check_same_scene(replay, scene, log);

  tbe::render::OffscreenRenderer r(scene, 320, 240, tbe::render::CameraView::oblique);
  const tbe::render::ReplaySegment& first = replay.segments.front();
  const double* row = first.rows.data();
  tbe::render::RenderOptions plain;
  plain.draw_belief = false;
  const tbe::render::Image img =
      tbe::render::render_moment(r, replay, first, row, 0.0, false, plain);
  REQUIRE(img.width == 320);
  REQUIRE(img.height == 240);
  CHECK(colours(img) > 200);

  // The true box (blue, rgba 0.2 0.5 0.9) at its projected centre.
  const auto box_px = r.project({row[10], row[11], row[12]});
  REQUIRE(box_px.has_value());
  const auto box = at(img, *box_px);
  CHECK_MESSAGE(box[2] > box[0] + 60, box[0], " ", box[1], " ", box[2]);
  CHECK(box[2] > box[1]);
  // The arm (link 4's white capsule) where the replay row puts it.
  tbe::DataPtr d = tbe::make_data(*scene.model);
  for (std::size_t j = 0; j < 7; ++j) d->qpos[scene.index.arm_qpos[j]] = row[1 + j];
  for (std::size_t j = 0; j < 2; ++j) d->qpos[scene.index.finger_qpos[j]] = row[8 + j];
  mj_kinematics(scene.model.get(), d.get());
  const int link4 = mj_name2id(scene.model.get(), mjOBJ_BODY, "link4");
  int geom = -1;
  for (int g = 0; g < scene.model->ngeom && geom < 0; ++g) {
    if (scene.model->geom_bodyid[g] == link4) geom = g;
  }
  REQUIRE(geom >= 0);
  const double* link = d->geom_xpos + 3 * geom;
  const auto arm_px = r.project({link[0], link[1], link[2]});
  REQUIRE(arm_px.has_value());
  const auto arm = at(img, *arm_px);
  const int spread = std::max({arm[0], arm[1], arm[2]}) - std::min({arm[0], arm[1], arm[2]});
  CHECK_MESSAGE(spread < 30, arm[0], " ", arm[1], " ", arm[2]);  // grey: not the table or box
  CHECK_MESSAGE(std::min({arm[0], arm[1], arm[2]}) > 80, arm[0], " ", arm[1], " ", arm[2]);

  // The belief (orange translucent boxes) changes the picture.
  const tbe::render::Image with_belief =
      tbe::render::render_moment(r, replay, first, row, 0.0, false, {});
  std::size_t changed = 0;
  for (std::size_t i = 0; i < img.rgb.size(); ++i) changed += img.rgb[i] != with_belief.rgb[i];
  CHECK(changed > 300);
}

TEST_CASE("render: tbe_sim render writes frames, key frames and the video") {
  const fs::path dir = fs::temp_directory_path() / "tbe_test_render_cli";
  fs::remove_all(dir);
  const fs::path log = tbe::test::short_episode_log(dir);
  const tbe::render::EpisodeReplay replay = tbe::render::read_episode_log(log);
  const fs::path out = dir / "frames";
  const auto r = run_process({TBE_SIM_EXE, "render", log.string(), "--out", out.string(), "--width",
                              "96", "--height", "72", "--fps", "2", "--video"},
                             "", 300);
  const bool has_ffmpeg = run_process({"/bin/sh", "-c", "command -v ffmpeg"}, "", 10).status == 0;
  CHECK_MESSAGE(r.status == (has_ffmpeg ? 0 : 2), r.err);
  CHECK(r.out.find("key frames") != std::string::npos);
  for (std::size_t i = 1; i <= replay.iterations; ++i) {
    const fs::path key = out / ("iteration_0" + std::to_string(i) + ".png");
    REQUIRE(fs::exists(key));
    CHECK(tbe::test::slurp_file(key).substr(1, 3) == "PNG");
  }
  CHECK(fs::exists(out / "frame_00000.png"));
  CHECK(fs::exists(out / "frame_00001.png"));
  if (has_ffmpeg) {
    CHECK(fs::file_size(out / "episode.mp4") > 1000);
  }
  // Without ffmpeg: one line, status 2, the frames still written.
  fs::remove_all(out);
  const auto no_ff = run_process(
      {"/usr/bin/env", "PATH=" + (dir / "no_bin").string(), TBE_SIM_EXE, "render", log.string(),
       "--out", out.string(), "--width", "32", "--height", "24", "--fps", "1", "--video"},
      "", 300);
  CHECK(no_ff.status == 2);
  CHECK(count_lines(no_ff.err) == 1);
  CHECK(no_ff.err.find("ffmpeg") != std::string::npos);
  CHECK(fs::exists(out / "frame_00000.png"));
  CHECK(!fs::exists(out / "episode.mp4"));
}

TEST_CASE("render: --out paths that look like ffmpeg options, patterns or protocols are paths") {
  const bool has_ffmpeg = run_process({"/bin/sh", "-c", "command -v ffmpeg"}, "", 10).status == 0;
  if (!has_ffmpeg) {
    MESSAGE("no ffmpeg on PATH: skipped");
    return;
  }
  const fs::path dir = fs::temp_directory_path() / "tbe_test_render_paths";
  fs::remove_all(dir);
  const fs::path log = tbe::test::short_episode_log(dir);
  fs::copy_file(log, dir / "-episode.jsonl");
  struct Case {
    std::vector<std::string> args;  // after `render`, run in `dir`
    std::string out;                // the directory the frames and the video are in
  };
  const std::vector<Case> cases = {
      {{"episode.jsonl", "--out", "-y"}, "-y"},              // an ffmpeg option
      {{"episode.jsonl", "--out=-i"}, "-i"},                 // another
      {{"episode.jsonl", "--out", "p%d"}, "p%d"},            // an image2 pattern
      {{"episode.jsonl", "--out", "a %05d%%"}, "a %05d%%"},  // more of one
      {{"episode.jsonl", "--out", "pipe:"}, "pipe:"},        // a protocol
      {{"episode.jsonl", "--out", "concat:x|y"}, "concat:x|y"},
      {{"--out", "dashed", "--", "-episode.jsonl"}, "dashed"},  // `--`, then a log named -...
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv = {TBE_SIM_EXE, "render", "--width", "32",     "--height",
                                     "24",        "--fps",  "1",       "--video"};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const auto r = run_process(argv, "", 300, dir.string());
    CHECK_MESSAGE(r.status == 0, c.out, ": ", r.err);
    CHECK_MESSAGE(fs::exists(dir / c.out / "frame_00000.png"), c.out);
    CHECK_MESSAGE(fs::exists(dir / c.out / "episode.mp4"), c.out);
    if (fs::exists(dir / c.out / "episode.mp4")) {
      CHECK(fs::file_size(dir / c.out / "episode.mp4") > 1000);
    }
    for (const auto& e : fs::directory_iterator(dir / c.out)) {  // no temporary left behind
      CHECK_MESSAGE(e.path().filename().string().find(".tmp.") == std::string::npos, e.path());
    }
  }
}
