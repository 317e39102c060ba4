#include "experiments/child_process.h"

#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/cpu_set.h"
#include "core/errors.h"

namespace smarl::experiments {

namespace {

// This process's environment without spec.unset_env and with spec.env set, as NAME=value entries.
std::vector<std::string> child_environment(const ChildSpec& spec) {
  auto replaced = [&spec](const std::string& name) {
    for (const auto& unset : spec.unset_env) {
      if (unset == name) return true;
    }
    for (const auto& entry : spec.env) {
      if (entry.first == name) return true;
    }
    return false;
  };
  std::vector<std::string> out;
  for (char** entry = environ; entry != nullptr && *entry != nullptr; ++entry) {
    const std::string text(*entry);
    if (!replaced(text.substr(0, text.find('=')))) out.push_back(text);
  }
  for (const auto& [name, value] : spec.env) out.push_back(name + "=" + value);
  return out;
}

}  // namespace

pid_t start_child(const ChildSpec& spec) {
  SMARL_CHECK(!spec.argv.empty(), "a child needs a program");
  const core::CpuSet cpus(spec.cpus);
  int log_fd = -1;
  if (!spec.log_file.empty()) {
    log_fd = ::open(spec.log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (log_fd < 0) {
      throw core::IoError(spec.log_file + ": cannot open for writing: " + std::strerror(errno));
    }
  }
  // Everything the child needs is built before fork: only async-signal-safe calls after it.
  const std::vector<std::string> environment = child_environment(spec);
  std::vector<char*> envp;
  for (const auto& entry : environment) envp.push_back(const_cast<char*>(entry.c_str()));
  envp.push_back(nullptr);
  std::vector<char*> argv;
  for (const auto& arg : spec.argv) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  // No signal may run the caller's handlers in the child between fork and exec (a launcher's
  // handler would forward it instead of ending the child): every signal is blocked across the
  // fork, the child resets the caught ones to their default and then unblocks everything.
  const pid_t parent = ::getpid();
  sigset_t all_signals, caller_mask;
  sigfillset(&all_signals);
  ::pthread_sigmask(SIG_BLOCK, &all_signals, &caller_mask);
  const pid_t pid = ::fork();
  if (pid != 0) ::pthread_sigmask(SIG_SETMASK, &caller_mask, nullptr);
  if (pid < 0) {
    const int error = errno;
    if (log_fd >= 0) ::close(log_fd);
    throw core::IoError(std::string("cannot start ") + spec.argv[0] + ": " + std::strerror(error));
  }
  if (pid == 0) {
    struct sigaction default_action {};
    default_action.sa_handler = SIG_DFL;
    sigemptyset(&default_action.sa_mask);
    for (int signal = 1; signal < NSIG; ++signal) {
      struct sigaction current {};
      if (signal == SIGKILL || signal == SIGSTOP || ::sigaction(signal, nullptr, &current) != 0)
        continue;
      const bool caught = (current.sa_flags & SA_SIGINFO) != 0 ||
                          (current.sa_handler != SIG_DFL && current.sa_handler != SIG_IGN);
      if (caught) ::sigaction(signal, &default_action, nullptr);  // ignored ones stay ignored
    }
    sigset_t none;
    sigemptyset(&none);
    ::pthread_sigmask(SIG_SETMASK, &none, nullptr);
    if (log_fd >= 0) {
      ::dup2(log_fd, STDOUT_FILENO);
      ::dup2(log_fd, STDERR_FILENO);
    }
    if (spec.end_with_parent &&
        (::prctl(PR_SET_PDEATHSIG, SIGTERM) != 0 || ::getppid() != parent)) {
      const char* what = "the parent is gone\n";
      (void)!::write(STDERR_FILENO, what, std::strlen(what));
      ::_exit(kExecFailed);
    }
    if (!cpus.empty() && !cpus.apply()) {
      const char* what = "cannot set the CPU affinity\n";
      (void)!::write(STDERR_FILENO, what, std::strlen(what));
      ::_exit(kExecFailed);
    }
    ::execvpe(argv[0], argv.data(), envp.data());
    const char* what = "cannot start program: ";
    (void)!::write(STDERR_FILENO, what, std::strlen(what));
    (void)!::write(STDERR_FILENO, argv[0], std::strlen(argv[0]));
    (void)!::write(STDERR_FILENO, "\n", 1);
    ::_exit(kExecFailed);
  }
  if (log_fd >= 0) ::close(log_fd);
  return pid;
}

namespace {
ChildExit exit_of(pid_t done, int status) {
  ChildExit exit;
  exit.pid = done;
  if (WIFEXITED(status)) {
    exit.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    exit.signal = WTERMSIG(status);
    exit.exit_code = 128 + exit.signal;
  }
  return exit;
}
}  // namespace

ChildExit wait_child(pid_t pid) {
  int status = 0;
  pid_t done;
  do {
    done = ::waitpid(pid, &status, 0);
  } while (done < 0 && errno == EINTR);
  if (done < 0) throw core::IoError(std::string("waitpid: ") + std::strerror(errno));
  return exit_of(done, status);
}

std::optional<ChildExit> poll_child() {
  int status = 0;
  pid_t done;
  do {
    done = ::waitpid(-1, &status, WNOHANG);
  } while (done < 0 && errno == EINTR);
  if (done < 0) throw core::IoError(std::string("waitpid: ") + std::strerror(errno));
  if (done == 0) return std::nullopt;
  return exit_of(done, status);
}

ChildExit run_child(const ChildSpec& spec) { return wait_child(start_child(spec)); }

std::string describe_exit(const ChildExit& exit) {
  if (exit.signal != 0) {
    return "killed by signal " + std::to_string(exit.signal) + " (" + ::strsignal(exit.signal) +
           ")";
  }
  return "exit " + std::to_string(exit.exit_code);
}

std::string last_log_line(const std::string& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  }
  return last;
}

std::string current_executable(const std::string& fallback) {
  std::error_code error;
  const auto path = std::filesystem::read_symlink("/proc/self/exe", error);
  return error ? fallback : path.string();
}

std::vector<std::string> smarl_command(const std::string& smarl,
                                       const std::vector<std::string>& plugins) {
  std::vector<std::string> argv = {smarl};
  for (const auto& plugin : plugins) {
    argv.push_back("--plugin");
    argv.push_back(plugin);
  }
  return argv;
}

}  // namespace smarl::experiments
