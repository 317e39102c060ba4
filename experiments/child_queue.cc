#include "experiments/child_queue.h"

#include <exception>
#include <map>

#include "core/errors.h"

namespace smarl::experiments {

std::vector<std::optional<ChildExit>> run_child_queue(const std::vector<ChildSpec>& children,
                                                      int jobs,
                                                      const std::function<void(size_t)>& on_start) {
  SMARL_CHECK(jobs >= 1, "jobs must be >= 1, got " << jobs);
  std::vector<std::optional<ChildExit>> exits(children.size());
  std::map<pid_t, size_t> running;  // pid -> index
  size_t next = 0;
  bool failed = false;
  std::exception_ptr start_error;
  while (true) {
    while (!failed && !start_error && next < children.size() &&
           static_cast<int>(running.size()) < jobs) {
      on_start(next);
      try {
        running.emplace(start_child(children[next]), next);
      } catch (...) {
        start_error = std::current_exception();
      }
      ++next;
    }
    if (running.empty()) break;
    const ChildExit exit = wait_child();
    const auto it = running.find(exit.pid);
    if (it == running.end()) continue;  // not one of ours
    exits[it->second] = exit;
    running.erase(it);
    if (exit.exit_code != 0) failed = true;
  }
  if (start_error) std::rethrow_exception(start_error);
  return exits;
}

}  // namespace smarl::experiments
