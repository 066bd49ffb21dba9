// SIGINT and SIGTERM for the `nmd` program: every command ends within a
// bounded time with exit 128 + signal (130, 143) and leaves no partial output.
// Outside a StopScope a signal ends the process at once with that code (no
// output is half-written then: write_file_atomic holds signals off while its
// temporary exists). Inside one, the first signal only raises a flag that the
// command's loop polls between units of work (an iteration, a pair, a clip),
// so it can finish or save what it promised; a second one ends it at once.
#pragma once

#include <atomic>
#include <stdexcept>

namespace nmd::tools {

// Thrown by stop_if_interrupted; main turns it into exit 128 + signal.
class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(int signal);
  int signal() const { return signal_; }

 private:
  int signal_;
};

// Installs the handlers of SIGINT and SIGTERM (once, from main).
void install_interrupt_handlers();

// While one exists, a first signal sets the flag instead of ending the process.
class StopScope {
 public:
  StopScope();
  ~StopScope();
  StopScope(const StopScope&) = delete;
  StopScope& operator=(const StopScope&) = delete;
  // True once a signal arrived (for loops that take a flag, as TrainingRun does).
  const std::atomic<bool>& flag() const;
};

// The signal that arrived (SIGINT, SIGTERM), or 0.
int interrupt_signal();
// Throws Interrupted when a signal arrived.
void stop_if_interrupted();
// 128 + the signal that arrived (the shell's convention: 130, 143).
int interrupted_exit_code();

}  // namespace nmd::tools
