#include "host/link/log_recorder.hpp"

#include "common/link/link_protocol.hpp"

#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <span>
#include <stdexcept>

namespace coweld::link {

LogRecorder::LogRecorder(lcm::LCM& lcm, const std::filesystem::path& file, const std::string& channels) : lcm_(&lcm) {
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  file_ = std::make_unique<lcm::LogFile>(file.string(), "w");
  if (!file_->good()) throw std::runtime_error(file.string() + ": cannot open for writing");
  sub_ = lcm.subscribe(channels, &LogRecorder::on_message, this);
}

LogRecorder::~LogRecorder() { close(); }

void LogRecorder::close() {
  if (sub_ != nullptr) {
    lcm_->unsubscribe(sub_);
    sub_ = nullptr;
  }
  file_.reset();
}

void LogRecorder::on_message(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  if (!file_) return;
  if (!only_.empty()) {
    CellId from;
    const std::span<const std::uint8_t> raw(static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size);
    if (!cell_of_message(raw, from) || !(from == only_)) {
      ++foreign_;
      return;
    }
  }
  lcm::LogEvent e;
  e.eventnum = static_cast<int64_t>(events_);
  e.timestamp = rbuf->recv_utime;
  e.channel = channel;
  e.datalen = static_cast<int32_t>(rbuf->data_size);
  e.data = rbuf->data;
  file_->writeEvent(&e);
  ++events_;
  if (channel == kTelemetryChannel) ++telemetry_;
}

}  // namespace coweld::link
