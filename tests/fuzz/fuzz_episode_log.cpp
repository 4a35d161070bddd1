// libFuzzer target: the episode log reader that `tbe_sim render` reads (render/src/replay.cpp,
// no GL): tbe::render::read_episode_log, then what the render does with a log before drawing,
// plan_pictures at the first byte's frame rate and merge_near_particles on every belief. Any
// input must give a replay or a tbe::InputError (exit 2 in tbe_sim); anything else (another
// exception, a crash, a sanitizer report, a hang past -timeout) is a finding.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fuzz_support.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/render/replay.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The first byte: the frame rate (1..256 frames a second, 0: one a minute); the rest, the log.
  const double fps = size == 0 ? 25 : (data[0] == 0 ? 1.0 / 60 : data[0]);
  const auto path = tbe::fuzz::write_input("episode.jsonl", data + (size > 0), size - (size > 0));
  try {
    const tbe::render::EpisodeReplay replay = tbe::render::read_episode_log(path);
    for (const tbe::render::ReplaySegment& seg : replay.segments) {
      for (const auto* belief : {&seg.belief_before, &seg.belief_after}) {
        const auto drawn = tbe::render::merge_near_particles(*belief);
        if (drawn.empty() || drawn.size() > belief->size()) std::abort();  // one box at least
      }
    }
    for (const tbe::render::PlannedPicture& p : tbe::render::plan_pictures(replay, fps)) {
      if (p.segment >= replay.segments.size() ||
          p.row >= replay.segments[p.segment].rows.size() / tbe::render::kReplayWidth) {
        std::abort();  // a picture of a row the log does not have
      }
    }
  } catch (const tbe::InputError&) {
  }
  return 0;
}
