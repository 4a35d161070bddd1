#include "parallel_jobs.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <mutex>
#include <vector>

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

namespace tbe::cli {

std::size_t run_jobs(std::size_t total, int threads, bool progress, const char* unit,
                     const std::function<void(std::size_t)>& job,
                     const std::function<bool()>& stop) {
  std::vector<std::exception_ptr> errors(total);
  std::atomic<std::size_t> done{0};
  std::atomic<bool> failed{false};  // a job threw: start no more (its error ends the run)
  std::mutex print;
  const auto t0 = std::chrono::steady_clock::now();
  tbb::task_arena arena(threads == 0 ? tbb::task_arena::automatic : threads);
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, total, 1),
        [&](const tbb::blocked_range<std::size_t>& range) {
          for (std::size_t k = range.begin(); k != range.end(); ++k) {
            if (failed || (stop && stop())) continue;
            try {
              job(k);
            } catch (...) {
              errors[k] = std::current_exception();
              failed = true;
            }
            const std::size_t n = ++done;
            if (progress) {
              const std::lock_guard lock(print);
              const double el =
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
              const double left = el / static_cast<double>(n) * static_cast<double>(total - n);
              std::fprintf(stderr, "\r%zu/%zu %s, %.2f /min, %.0f s left   ", n, total, unit,
                           60.0 * static_cast<double>(n) / el, left);
            }
          }
        },
        tbb::simple_partitioner{});
  });
  if (progress) std::fprintf(stderr, "\n");
  for (const auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return done;
}

}  // namespace tbe::cli
