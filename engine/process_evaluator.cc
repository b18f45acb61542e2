#include "engine/process_evaluator.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <thread>

#include "engine/interrupt.h"

namespace adaptune::engine {
namespace {

ExperimentOutcome Failed(const std::string& status,
                         const std::string& message) {
  ExperimentOutcome o;
  o.ok = false;
  o.status = status;
  o.message = message;
  return o;
}

std::string Shorten(const std::string& text) {
  std::string s = text.substr(0, 80);
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return text.size() > 80 ? s + "..." : s;
}

std::string SecondsText(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g s", s);
  return text;
}

std::string SizeText(size_t bytes) {
  char text[32];
  if (bytes % (size_t{1} << 20) == 0) {
    std::snprintf(text, sizeof(text), "%zu MiB", bytes >> 20);
  } else {
    std::snprintf(text, sizeof(text), "%zu bytes", bytes);
  }
  return text;
}

std::string ExitText(int status) {
  if (WIFEXITED(status))
    return "exit status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return std::string("signal ") + strsignal(WTERMSIG(status));
  return "unknown status";
}

}  // namespace

LineProcess::LineProcess(std::string command,
                         double timeout_s,
                         std::string directory,
                         std::string role,
                         size_t max_reply_bytes)
    : command_(std::move(command)),
      timeout_s_(timeout_s),
      directory_(std::move(directory)),
      role_(std::move(role)),
      max_reply_bytes_(max_reply_bytes) {
  // A write to a process that has exited must be an error code, not a signal
  // that kills adaptune.
  struct sigaction ignore {};
  ignore.sa_handler = SIG_IGN;
  sigaction(SIGPIPE, &ignore, nullptr);
}

LineProcess::~LineProcess() { Stop(false); }

ProcessEvaluator::ProcessEvaluator(std::string command,
                                   double timeout_s,
                                   adaptive::PerformanceWeights weights,
                                   std::vector<std::string> names,
                                   std::string directory,
                                   size_t max_reply_bytes)
    : process_(std::move(command),
               timeout_s,
               std::move(directory),
               "evaluator",
               max_reply_bytes),
      weights_(weights),
      names_(std::move(names)) {}

bool LineProcess::Start(std::string* why) {
  int in[2], out[2];
  if (pipe(in) != 0) {
    *why = std::string("pipe: ") + std::strerror(errno);
    return false;
  }
  if (pipe(out) != 0) {
    *why = std::string("pipe: ") + std::strerror(errno);
    close(in[0]);
    close(in[1]);
    return false;
  }
  const pid_t pid = fork();
  if (pid < 0) {
    *why = std::string("fork: ") + std::strerror(errno);
    for (int fd : {in[0], in[1], out[0], out[1]}) close(fd);
    return false;
  }
  if (pid == 0) {
    setpgid(0, 0);  // its own process group: a timeout kills the shell and what
                    // it started
    dup2(in[0], STDIN_FILENO);
    dup2(out[1], STDOUT_FILENO);
    for (int fd : {in[0], in[1], out[0], out[1]}) close(fd);
    if (!directory_.empty() && chdir(directory_.c_str()) != 0) _exit(126);
    execl("/bin/sh", "sh", "-c", command_.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  setpgid(pid, pid);
  close(in[0]);
  close(out[1]);
  fcntl(in[1], F_SETFD, FD_CLOEXEC);
  fcntl(out[0], F_SETFD, FD_CLOEXEC);
  pid_ = pid;
  to_child_ = in[1];
  from_child_ = out[0];
  buffer_.clear();
  ++starts_;
  return true;
}

namespace {

// Waits up to `seconds` for `pid` to exit; true (and `status` set) once reaped.
bool WaitFor(pid_t pid, double seconds, int* status) {
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  for (;;) {
    const pid_t r = waitpid(pid, status, WNOHANG);
    if (r == pid || (r < 0 && errno == ECHILD)) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// True while any process of group `pgid` is alive.
bool GroupAlive(pid_t pgid) { return kill(-pgid, 0) == 0 || errno == EPERM; }

}  // namespace

void LineProcess::Stop(bool kill_now) {
  if (pid_ < 0) return;
  if (to_child_ >= 0)
    close(to_child_);  // end of the session for a well-behaved process
  to_child_ = -1;
  int status = 0;
  // A well-behaved process exits when its input closes.
  bool reaped = reaped_ || (!kill_now && WaitFor(pid_, 1.0, &status));
  // Whatever is left of its group (the command itself, or what it started in
  // the background) is asked to stop, then made to.
  if (!reaped || GroupAlive(pid_)) {
    kill(-pid_, SIGTERM);
    if (!reaped) kill(pid_, SIGTERM);
    const auto grace = std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(kill_now ? 200 : 500);
    while (std::chrono::steady_clock::now() < grace) {
      if (!reaped) reaped = WaitFor(pid_, 0.0, &status);
      if (reaped && !GroupAlive(pid_)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    kill(-pid_, SIGKILL);
    if (!reaped) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
    }
  }
  if (from_child_ >= 0) close(from_child_);
  from_child_ = -1;
  pid_ = -1;
  reaped_ = false;
  buffer_.clear();
}

bool LineProcess::Exchange(const std::string& request_line,
                           std::string* reply,
                           std::string* status,
                           std::string* message) {
  closed_cleanly_ = false;
  std::string why;
  if (pid_ < 0 && !Start(&why)) {
    *status = "failed";
    *message = "cannot start `" + command_ + "`: " + why;
    return false;
  }
  const std::string request = request_line + "\n";
  // Any fault below leaves the process in an unknown state: kill it, start
  // afresh next time.
  auto fault = [&](const std::string& s, const std::string& m) {
    Stop(true);
    *status = s;
    *message = m;
    return false;
  };
  for (size_t sent = 0; sent < request.size();) {
    const ssize_t n =
        write(to_child_, request.data() + sent, request.size() - sent);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // A process that exits at once (a command that fails to start its
      // work) closes its input before the request arrives: its exit status,
      // if it comes at once, says why, as when its output closes below.
      const std::string error = std::strerror(errno);
      int exit_status = 0;
      const bool exited = WaitFor(pid_, 0.5, &exit_status);
      reaped_ = exited;
      return fault("exited",
                   exited ? "the " + role_ + " exited (" +
                                ExitText(exit_status) + ") before answering"
                          : "the " + role_ + " stopped reading its input (" +
                                error + ")");
    }
    sent += static_cast<size_t>(n);
  }
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(timeout_s_);
  size_t scanned = 0;  // bytes of buffer_ already searched for a newline
  for (;;) {
    const auto newline = buffer_.find('\n', scanned);
    if (newline != std::string::npos) {
      *reply = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      return true;
    }
    scanned = buffer_.size();
    if (buffer_.size() > max_reply_bytes_) {
      return fault("bad_reply", "the answer is longer than " +
                                    SizeText(max_reply_bytes_) +
                                    " without a line end");
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      return fault("timeout", "no answer within " + SecondsText(timeout_s_));
    }
    pollfd p{from_child_, POLLIN, 0};
    const int ready =
        poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (InterruptSignal() != 0) {
      return fault("interrupted",
                   "the " + role_ + "'s answer was cut short by a signal");
    }
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;
    char chunk[65536];
    const ssize_t n = read(from_child_, chunk, sizeof(chunk));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // Its output is closed: no answer can come. An exit status, if it comes
      // at once, says why; a process that keeps running is stopped.
      const std::string partial = buffer_;
      int exit_status = 0;
      const bool exited = WaitFor(pid_, 0.5, &exit_status);
      reaped_ = exited;  // Stop then ends only what is left of its group
      closed_cleanly_ =
          partial.empty() && (!exited || (WIFEXITED(exit_status) &&
                                          WEXITSTATUS(exit_status) == 0));
      Stop(true);
      *status = "exited";
      const std::string what =
          exited ? "the " + role_ + " exited (" + ExitText(exit_status) + ")"
                 : "the " + role_ +
                       " closed its output and kept running (stopped)";
      *message =
          what + (partial.empty() ? " before answering"
                                  : " after half a line: " + Shorten(partial));
      return false;
    }
    buffer_.append(chunk, static_cast<size_t>(n));
  }
}

ExperimentOutcome ProcessEvaluator::Evaluate(
    const std::vector<double>& values) {
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  for (size_t i = 0; i < names_.size() && i < values.size(); ++i)
    params[names_[i]] = values[i];
  std::string line, status, message;
  if (!process_.Exchange(nlohmann::ordered_json{{"params", params}}.dump(),
                         &line, &status, &message)) {
    return Failed(status, message);
  }
  bool bad = false;
  ExperimentOutcome o = ParseEvaluatorReply(line, weights_, &bad);
  if (bad) process_.Restart();
  return o;
}

ExperimentOutcome ParseEvaluatorReply(
    const std::string& line,
    const adaptive::PerformanceWeights& weights,
    bool* fault) {
  *fault = true;
  nlohmann::json reply;
  try {
    reply = nlohmann::json::parse(line);
  } catch (const std::exception&) {
    return Failed("bad_reply", "the answer is not JSON: " + Shorten(line));
  }
  if (!reply.is_object())
    return Failed("bad_reply",
                  "the answer is not a JSON object: " + Shorten(line));
  if (reply.contains("error")) {
    *fault = false;
    return Failed("error", reply["error"].is_string()
                               ? reply["error"].get<std::string>()
                               : reply["error"].dump());
  }
  ExperimentOutcome o;
  double* fields[] = {&o.rms, &o.me, &o.st};
  const char* keys[] = {"rms", "me", "st"};
  for (int i = 0; i < 3; ++i) {
    if (!reply.contains(keys[i]) || !reply[keys[i]].is_number()) {
      return Failed("bad_reply", std::string("the answer lacks a number \"") +
                                     keys[i] + "\": " + Shorten(line));
    }
    *fields[i] = reply[keys[i]].get<double>();
    if (!std::isfinite(*fields[i]))
      return Failed("bad_reply",
                    std::string("\"") + keys[i] + "\" is not finite");
  }
  // A complete line with values out of range: the stream is still in step,
  // the process is kept.
  *fault = false;
  return MetricsOutcome(o.rms, o.me, o.st, weights);
}

ExperimentOutcome MetricsOutcome(double rms,
                                 double me,
                                 double st,
                                 const adaptive::PerformanceWeights& weights) {
  const double values[] = {rms, me, st};
  const char* keys[] = {"rms", "me", "st"};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(values[i]))
      return Failed("bad_reply",
                    std::string("\"") + keys[i] + "\" is not finite");
    if (values[i] < 0.0) {
      char text[120];
      std::snprintf(text, sizeof(text),
                    "\"%s\" is %g, below 0 (a metric is >= 0)", keys[i],
                    values[i]);
      return Failed("bad_reply", text);
    }
  }
  ExperimentOutcome o;
  o.rms = rms;
  o.me = me;
  o.st = st;
  o.pi = adaptive::PerformanceIndex(o.rms, o.me, o.st, weights);
  if (!std::isfinite(o.pi)) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  "PI = %g x %g + %g x %g + %g x %g overflows", weights.rms,
                  o.rms, weights.me, o.me, weights.st, o.st);
    return Failed("overflow", text);
  }
  o.ok = true;
  o.status = "ok";
  return o;
}

}  // namespace adaptune::engine
