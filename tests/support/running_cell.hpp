#pragma once
// A controller on the simulated board with the paper job (tests/support/paper_job.hpp): the
// fixture of the tests that drive the real firmware's cycle by cycle (fault paths, the fault
// matrix). RunningCell::SetUp loads and starts the job; a test that needs another state first
// overrides SetUp and calls boot(), load() and start() itself.
#include "board/sim/sim_cell_board.hpp"
#include "common/files/data_paths.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "support/cell_staging.hpp"
#include "support/paper_job.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace coweld::test {

using namespace coweld::fw;  // FwRuntime, CellController, format_fault, kNoSlot

class RunningCell : public ::testing::Test {
 protected:
  void SetUp() override {
    boot();
    load();
    start();
  }
  /// A controller from paper-sim.yaml, run until it is idle.
  void boot() {
    rt_ = std::make_unique<FwRuntime>(read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"),
                                          RuntimeOptions{});
    rt_->start_inline();
    cycles_until(State::kIdle, 400);
  }
  /// The paper job staged, admitted and loaded.
  void load() {
    std::uint8_t slot = 0;
    std::string why;
    ASSERT_TRUE(stage(*rt_, paper_job_bytes(), slot, why)) << why;
    ASSERT_TRUE(c().post(Command{CommandKind::kLoad, 1, slot}));
    rt_->run_cycles(1);
    ASSERT_EQ(c().state(), State::kJobLoaded) << describe(*rt_);
  }
  void start() { ASSERT_TRUE(c().post(Command{CommandKind::kStart, 2, 0})); }

  CellController& c() { return rt_->controller(); }
  sim::SimCellBoard& board() { return *rt_->sim_board(); }

  /// Runs until the state is s; returns false after `limit` cycles.
  bool cycles_until(State s, std::uint64_t limit) {
    for (std::uint64_t k = 0; k < limit; ++k) {
      if (c().state() == s) return true;
      rt_->run_cycles(1);
      drain();
    }
    return c().state() == s;
  }
  void run(std::uint64_t n) {
    for (std::uint64_t k = 0; k < n; ++k) {
      rt_->run_cycles(1);
      drain();
    }
  }
  void drain() {
    TelemetrySample t;
    while (c().pop_telemetry(t)) {
      if (drained_ > 0 && t.cycle != last_.cycle + 1) telemetry_gaps_ += t.cycle - last_.cycle - 1;
      ++drained_;
      last_ = t;
      // The following check as the supervisor does it: the answered target against its window.
      for (int r = 0; r < t.robot_count; ++r) {
        const double q = t.following_ratio[static_cast<std::size_t>(r)];
        if (q > 0.0) {
          following_ratio_max_ = std::max(following_ratio_max_, q);
          ++following_checked_;
        }
      }
    }
  }
  /// The latest status (read_status only reports what is new since the last read).
  ControllerStatus status() {
    c().read_status(status_);
    return status_;
  }

  std::unique_ptr<FwRuntime> rt_;
  TelemetrySample last_;
  ControllerStatus status_;
  double following_ratio_max_ = 0.0;  // over every drained sample
  long following_checked_ = 0;
  std::uint64_t drained_ = 0;         // telemetry samples drained
  std::uint64_t telemetry_gaps_ = 0;  // cycles missing between consecutive drained samples
};

}  // namespace coweld::test
