#pragma once
// Driving a controller on the simulated board by hand: its state and latched cause as text, and
// a job staged and admitted the way the comms thread does it (tests/support/running_cell.hpp,
// tests/soak/soak.cpp). No GoogleTest here: the soak is a program of its own.
#include "common/job/job_view.hpp"
#include "firmware/app/fw_runtime.hpp"

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace coweld::test {

using namespace coweld::fw;  // FwRuntime, format_fault, kNoSlot

/// "State (latched cause)".
inline std::string describe(FwRuntime& rt) {
  char buf[256];
  format_fault(rt.controller().machine().latched_cause(), buf, sizeof buf);
  return std::string(to_string(rt.controller().state())) + " (" + buf + ")";
}

/// Copies `bytes` into the store's staging slot and admits it; false with the reason in `why`.
inline bool stage(FwRuntime& rt, const std::vector<std::uint8_t>& bytes, std::uint8_t& slot, std::string& why) {
  slot = rt.store().staging_slot();
  if (slot == kNoSlot) {
    why = "no staging slot";
    return false;
  }
  auto buf = rt.store().buffer(slot);
  std::memcpy(buf.data(), bytes.data(), bytes.size());
  JobView view;
  const JobResult res = view.open(buf.first(bytes.size()));
  if (!res.ok()) {
    why = res.what();
    return false;
  }
  char text[256] = {};
  const bool ok = rt.controller().admit(slot, view, text, sizeof text);
  why = text;
  return ok;
}

}  // namespace coweld::test
