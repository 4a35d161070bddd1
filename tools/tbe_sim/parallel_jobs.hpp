// Independent jobs of an experiment (episodes, grasps) run side by side, one thread each.
#pragma once

#include <cstddef>
#include <functional>

namespace tbe::cli {

// Runs job(k) for every k in [0, total) on `threads` threads (0: all cores), one index per task.
// Once a job throws, no further job starts (a full disk is noticed at the first row it stops);
// when the running ones have ended, rethrows the exception of the lowest index that threw. With
// `progress`, rewrites one line on stderr after each job ("12/100 <unit>, 2.40 /min, 320 s
// left") and ends it with a newline. A job whose turn comes once `stop` (if given) returns true
// is not started; returns the number of jobs that ran.
std::size_t run_jobs(std::size_t total, int threads, bool progress, const char* unit,
                     const std::function<void(std::size_t)>& job,
                     const std::function<bool()>& stop = {});

}  // namespace tbe::cli
