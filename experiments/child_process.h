// Child processes of the CLI: the runs of a sweep (`smarl train` started by `smarl sweep`), the
// ranks of `smarl train --nproc`, the cases of `smarl bench train` and the plot script of
// `smarl report`. POSIX fork + exec; the child's stdout and stderr go to a log file or are
// inherited.
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace smarl::experiments {

struct ChildSpec {
  std::vector<std::string> argv;  // argv[0] without a '/' is looked up on PATH
  std::string log_file;           // stdout and stderr are appended here; empty: inherited
  std::vector<std::pair<std::string, std::string>> env;  // variables set in the child only
  std::vector<std::string> unset_env = {};               // variables removed in the child only
  std::vector<int> cpus = {};    // the CPUs the child may run on (its affinity); empty: inherited
  bool end_with_parent = false;  // SIGTERM to the child when the parent dies (PR_SET_PDEATHSIG)
};

// exit_code is the child's exit status, or 128 + signal when a signal ended it. A program that
// could not be started (not found, not executable, its CPU affinity refused, its parent already
// gone with end_with_parent) exits with kExecFailed, after one line on its stderr.
struct ChildExit {
  pid_t pid = -1;
  int exit_code = 0;
  int signal = 0;  // the signal that ended it, 0 if it exited
};

inline constexpr int kExecFailed = 127;

// Starts a child; throws core::IoError when the log file cannot be opened or fork fails. The child
// starts with no signal blocked and the caller's signal handlers reset to their defaults (signals
// the caller ignores stay ignored).
pid_t start_child(const ChildSpec& spec);

// Waits for the child `pid` (or any child, with -1) to end.
ChildExit wait_child(pid_t pid = -1);

// The exit of any ended child, without waiting (nullopt while every child still runs); throws
// core::IoError when there is no child at all.
std::optional<ChildExit> poll_child();

// start_child + wait_child.
ChildExit run_child(const ChildSpec& spec);

// "exit 2" or "killed by signal 9 (Killed)".
std::string describe_exit(const ChildExit& exit);

// The last non-blank line of a child's log file ("" when there is none or it cannot be read).
std::string last_log_line(const std::string& file);

// The path of the running executable (/proc/self/exe), or `fallback` where it cannot be read.
std::string current_executable(const std::string& fallback);

// The start of a command line that runs the smarl binary `smarl` with the caller's plugins:
// {smarl, "--plugin", P1, "--plugin", P2, ...}; the subcommand and its arguments follow.
std::vector<std::string> smarl_command(const std::string& smarl,
                                       const std::vector<std::string>& plugins);

}  // namespace smarl::experiments
