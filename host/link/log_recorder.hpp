#pragma once
// Records every coweld LCM message (channels COWELD_*) on an LCM instance into an LCM log
// file, the format lcm-logger writes and lcm-logplayer replays (`coweld log record`, `coweld
// demo`). Messages are written as they are handled: call the LCM instance's handle() (or
// handleTimeout) in a loop of the caller's.

#include "common/link/cell_id.hpp"

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

namespace lcm {
class LCM;
class LogFile;
class ReceiveBuffer;
class Subscription;
}  // namespace lcm

namespace coweld::link {

class LogRecorder {
 public:
  /// Opens `file` for writing (throws std::runtime_error naming it) and subscribes.
  LogRecorder(lcm::LCM& lcm, const std::filesystem::path& file, const std::string& channels = "COWELD_.*");
  ~LogRecorder();
  LogRecorder(const LogRecorder&) = delete;
  LogRecorder& operator=(const LogRecorder&) = delete;

  std::uint64_t events() const noexcept { return events_; }
  std::uint64_t telemetry() const noexcept { return telemetry_; }
  /// Record only the messages of `cell` from now on (every message carries its cell id,
  /// cell_id.hpp); the others are skipped and counted in foreign().
  void only_cell(const CellId& cell) noexcept { only_ = cell; }
  std::uint64_t foreign() const noexcept { return foreign_; }
  /// Flushes and closes the file (also done by the destructor).
  void close();

 private:
  void on_message(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  lcm::LCM* lcm_;
  std::unique_ptr<lcm::LogFile> file_;
  lcm::Subscription* sub_ = nullptr;
  std::uint64_t events_ = 0;
  std::uint64_t telemetry_ = 0;
  CellId only_;  // empty: every cell
  std::uint64_t foreign_ = 0;
};

}  // namespace coweld::link
