// The inference library driven from a translation unit built as an engine
// builds it: -fno-exceptions -fno-rtti, with Eigen's run-time malloc guard on
// (EIGEN_RUNTIME_NO_MALLOC, its assertion counting instead of aborting, active in
// Release too). Plain types only in this interface, so the Catch2 side of the
// test includes no Eigen and every Eigen function of the executable is the
// guarded one.
#pragma once

#include <string>
#include <vector>

namespace nmd::test {

struct NoAllocReport {
  std::string error;            // why the run stopped early ("" if it did not)
  long calls = 0;               // calls made while allocation was forbidden
  long failed_calls = 0;        // of those, how many did not return the expected status
  long guard_violations = 0;    // allocations Eigen's guard saw while forbidden
  bool guard_detects = false;   // the guard counts a deliberate allocation
  bool foot_lock = false;       // the checkpoint has a rig and FootLock ran under the guard
  std::vector<float> transfer;  // the last transfer's output, foot-locked (for a sanity check)
};

// Loads `checkpoint_bytes` (from memory), sizes a Session and a Stream, then with
// allocation forbidden (and `begin` / `end` called around it, for an outside
// counter) encodes styles, transfers clips of several lengths, streams frames and
// makes calls that must fail (null pointers, non-finite frames); with a rig in
// the checkpoint, sizes a FootLock too and locks transferred clips.
NoAllocReport run_without_allocation(const std::vector<unsigned char>& checkpoint_bytes,
                                     void (*begin)(), void (*end)());

}  // namespace nmd::test
