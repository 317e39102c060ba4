#include "core/stop_signals.h"

#include <signal.h>

#include <atomic>

#include "core/errors.h"

namespace smarl::core {

namespace {
volatile sig_atomic_t g_received = 0;
std::atomic<bool> g_installed{false};
struct sigaction g_previous_term, g_previous_int;
bool g_term_installed = false, g_int_installed = false;

// Installs the handler for `signal` unless this process ignores it (a background job of a script
// ignores SIGINT; it should keep doing so, as it would without smarl's handler).
bool install(int signal, const struct sigaction& action, struct sigaction* previous) {
  ::sigaction(signal, nullptr, previous);
  if (previous->sa_handler == SIG_IGN) return false;
  ::sigaction(signal, &action, nullptr);
  return true;
}

extern "C" void record_stop_signal(int signal) {
  if (g_received == 0) g_received = signal;
}
}  // namespace

StopSignals::StopSignals() {
  SMARL_CHECK(!g_installed.exchange(true), "StopSignals is already installed");
  g_received = 0;
  struct sigaction action = {};
  action.sa_handler = record_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  g_term_installed = install(SIGTERM, action, &g_previous_term);
  g_int_installed = install(SIGINT, action, &g_previous_int);
}

StopSignals::~StopSignals() {
  if (g_term_installed) ::sigaction(SIGTERM, &g_previous_term, nullptr);
  if (g_int_installed) ::sigaction(SIGINT, &g_previous_int, nullptr);
  g_installed = false;
}

int StopSignals::received() { return g_received; }

const char* stop_signal_name(int signal) {
  switch (signal) {
    case SIGTERM:
      return "SIGTERM";
    case SIGINT:
      return "SIGINT";
    default:
      return "a signal";
  }
}

}  // namespace smarl::core
