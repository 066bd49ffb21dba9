// SIGINT / SIGTERM handling (interrupt.hpp). The handler does only what is
// async-signal-safe: stores to lock-free atomics, or _exit.
#include "interrupt.hpp"

#include <unistd.h>

#include <csignal>
#include <string>

namespace nmd::tools {
namespace {

std::atomic<int> g_signal{0};     // the first signal that arrived
std::atomic<bool> g_stop{false};  // g_signal != 0, as the flag loops poll
std::atomic<int> g_scopes{0};     // live StopScopes

static_assert(std::atomic<int>::is_always_lock_free && std::atomic<bool>::is_always_lock_free,
              "the signal handler needs lock-free atomics");

extern "C" void on_interrupt(int sig) {
  // A second signal, or one outside a StopScope, ends the process now.
  if (g_scopes.load() == 0 || g_signal.load() != 0) ::_exit(128 + sig);
  g_signal.store(sig);
  g_stop.store(true);
}

}  // namespace

Interrupted::Interrupted(int signal)
    : std::runtime_error(std::string("interrupted by ") + (signal == SIGTERM  ? "SIGTERM"
                                                           : signal == SIGINT ? "SIGINT"
                                                                              : "a signal")),
      signal_(signal) {}

void install_interrupt_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // reads and writes in progress carry on; loops poll the flag
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

StopScope::StopScope() {
  ++g_scopes;
}

StopScope::~StopScope() {
  --g_scopes;
}

const std::atomic<bool>& StopScope::flag() const {
  return g_stop;
}

int interrupt_signal() {
  return g_signal.load();
}

void stop_if_interrupted() {
  if (const int sig = g_signal.load()) throw Interrupted(sig);
}

int interrupted_exit_code() {
  return 128 + g_signal.load();
}

}  // namespace nmd::tools
