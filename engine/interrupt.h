#pragma once
// SIGINT and SIGTERM as a request to stop at the next safe point: a learning
// session journals the experiment that finished, marks itself interrupted and
// tells how to continue (exit 130 / 143). The handlers only set a flag and
// are installed without SA_RESTART, so a process wait (poll) returns at once.

#include <cstdint>
#include <stdexcept>
#include <string>

namespace adaptune::engine {

/// Installs the handlers for SIGINT and SIGTERM (once; later calls do
/// nothing). Commands that never call it keep the default: die at once.
void InstallInterruptHandlers();
/// The signal received since the handlers were installed, or 0.
int InterruptSignal();
/// Forgets a received signal (tests).
void ClearInterrupt();

/// Thrown where work stops after a signal.
class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(int signal, int64_t session_id = 0);
  int signal() const { return signal_; }
  /// The session left resumable, or 0.
  int64_t session_id() const { return session_id_; }
  /// 128 + the signal: 130 after SIGINT, 143 after SIGTERM.
  int exit_status() const { return 128 + signal_; }

 private:
  int signal_;
  int64_t session_id_;
};

/// Throws Interrupted when a signal has arrived.
void ThrowIfInterrupted();

}  // namespace adaptune::engine
