// A graceful stop on SIGTERM (what Slurm and other schedulers send before they preempt or cancel a
// job) and SIGINT (Ctrl-C). While a StopSignals object lives, either signal only records itself;
// long loops poll received() at a point where stopping is safe (the trainer: after an iteration,
// then it writes a checkpoint and exits with kStoppedExitCode). Further signals while a stop is
// under way are recorded as nothing more (a Ctrl-C in a terminal reaches a sweep and its runs at
// once, and the sweep forwards SIGTERM as well); SIGKILL or SIGQUIT (Ctrl-\) still end a process
// at once.
#pragma once

namespace smarl::core {

// The exit status of a process that stopped on SIGTERM / SIGINT after saving what it needs to be
// resumed (BSD's EX_TEMPFAIL: "try again later").
inline constexpr int kStoppedExitCode = 75;

class StopSignals {
 public:
  // Installs the handlers (SA_RESTART, so interrupted system calls carry on) for the signals this
  // process does not ignore (a background job of a script keeps ignoring SIGINT); the previous
  // handlers come back on destruction. One object at a time.
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // The first SIGTERM or SIGINT received since construction, or 0.
  static int received();
};

// "SIGTERM", "SIGINT", or "a signal".
const char* stop_signal_name(int signal);

}  // namespace smarl::core
