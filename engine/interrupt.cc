#include "engine/interrupt.h"

#include <signal.h>

#include <atomic>
#include <cstring>

namespace adaptune::engine {
namespace {

std::atomic<int> received{0};
std::atomic<bool> installed{false};

extern "C" void OnSignal(int signal) { received.store(signal); }

}  // namespace

void InstallInterruptHandlers() {
  if (installed.exchange(true)) return;
  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: blocking calls return EINTR
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int InterruptSignal() { return received.load(); }

void ClearInterrupt() { received.store(0); }

Interrupted::Interrupted(int signal, int64_t session_id)
    : std::runtime_error(std::string("interrupted by ") +
                         (signal == SIGINT    ? "SIGINT"
                          : signal == SIGTERM ? "SIGTERM"
                                              : strsignal(signal))),
      signal_(signal),
      session_id_(session_id) {}

void ThrowIfInterrupted() {
  if (const int s = InterruptSignal(); s != 0) throw Interrupted(s);
}

}  // namespace adaptune::engine
