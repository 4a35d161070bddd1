#include "interrupt.hpp"

#include <csignal>

namespace tbe::cli {
namespace {

volatile std::sig_atomic_t g_signal = 0;
struct sigaction g_old_int {
}, g_old_term{};

extern "C" void record_signal(int sig) {
  g_signal = sig;
}

}  // namespace

InterruptScope::InterruptScope() {
  g_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = record_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
}

InterruptScope::~InterruptScope() {
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

int interrupted() noexcept {
  return g_signal;
}

CommandExit interruption(const std::string& what) {
  const int sig = interrupted();
  return CommandExit{128 + sig, std::string("interrupted by ") +
                                    (sig == SIGINT ? "SIGINT" : "SIGTERM") + ": " + what};
}

}  // namespace tbe::cli
