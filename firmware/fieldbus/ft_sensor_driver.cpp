#include "firmware/fieldbus/ft_sensor_driver.hpp"

#include <cmath>

namespace coweld::fw {

const char* to_string(FtStatus s) noexcept {
  switch (s) {
    case FtStatus::kFresh: return "fresh";
    case FtStatus::kHeld: return "held";
    case FtStatus::kStale: return "stale";
    case FtStatus::kNoData: return "no data";
    case FtStatus::kNotOpen: return "not open";
  }
  return "?";
}

const char* to_string(FtResult r) noexcept {
  switch (r) {
    case FtResult::kOk: return "ok";
    case FtResult::kBadAddress: return "bad address";
    case FtResult::kBadConfig: return "bad configuration";
    case FtResult::kSocketError: return "socket error";
    case FtResult::kSendFailed: return "send failed";
    case FtResult::kNotOpen: return "not open";
  }
  return "?";
}

namespace {
// Clock readings of consecutive cycles are sums or products of a period that is not exact in
// binary; without this margin a timeout of one period could be missed by one ulp.
constexpr double kTimeEpsilon = 1e-9;

std::int64_t limit_counts(double limit, double counts_per_unit) noexcept {
  if (!(limit > 0.0)) return 0;
  const double c = std::ceil(limit * counts_per_unit);
  return c >= 9.0e18 ? 0 : static_cast<std::int64_t>(c);
}
}  // namespace

FtSensorDriver::~FtSensorDriver() { close(); }

void FtSensorDriver::close() noexcept {
  if (link_ == nullptr) return;
  if (streaming_) (void)stop();
  link_->close();
  link_ = nullptr;
  local_port_ = 0;
  streaming_ = false;
  reading_ = FtReading{};
}

FtResult FtSensorDriver::open(board::Datagram& link, const char* address, std::uint16_t port,
                              double counts_per_force, double counts_per_torque, double rate_hz,
                              const FtDriverOptions& options) noexcept {
  close();
  if (!(counts_per_force > 0.0) || !(counts_per_torque > 0.0) || !(rate_hz > 0.0) ||
      rate_hz > etherdaq::kMaxRateHz || !(options.timeout > 0.0) ||
      static_cast<std::uint32_t>(options.filter) > etherdaq::kMaxFilter ||
      options.max_force < 0.0 || options.max_torque < 0.0) {
    return FtResult::kBadConfig;
  }
  if (address == nullptr || port == 0) return FtResult::kBadAddress;
  // A connected endpoint: datagrams from any other source are dropped, and send() needs no
  // address.
  board::DatagramStatus st = link.open(nullptr, 0);
  if (st == board::DatagramStatus::kOk) st = link.connect(address, port);
  if (st != board::DatagramStatus::kOk) {
    last_errno_ = link.last_error();
    link.close();
    return st == board::DatagramStatus::kBadAddress ? FtResult::kBadAddress : FtResult::kSocketError;
  }
  link_ = &link;
  local_port_ = link.local_port();
  counts_per_force_ = counts_per_force;
  counts_per_torque_ = counts_per_torque;
  speed_data_ = etherdaq::speed_data(rate_hz);
  options_ = options;
  max_force_counts_ = limit_counts(options.max_force, counts_per_force);
  max_torque_counts_ = limit_counts(options.max_torque, counts_per_torque);
  // Records of frozen_time at the rate asked for, at least two (one repeat is chance).
  frozen_limit_ = 0;
  if (options.frozen_time > 0.0) {
    const double n = std::ceil(std::min(options.frozen_time * rate_hz, 1e6));
    frozen_limit_ = n < 2.0 ? 2u : static_cast<std::uint32_t>(n);
  }
  have_counts_ = false;
  same_counts_ = 0;
  counters_ = FtCounters{};
  reading_ = FtReading{};
  reading_.status = FtStatus::kNoData;
  have_sequence_ = false;
  have_sample_ = false;
  streaming_ = false;
  last_errno_ = 0;
  return FtResult::kOk;
}

FtResult FtSensorDriver::send(const etherdaq::Request& request) noexcept {
  if (link_ == nullptr) return FtResult::kNotOpen;
  std::array<std::uint8_t, etherdaq::kRequestSize> bytes{};
  etherdaq::encode(request, bytes);
  if (link_->send(bytes) == board::DatagramStatus::kOk) {
    ++counters_.requests_sent;
    return FtResult::kOk;
  }
  last_errno_ = link_->last_error();
  ++counters_.send_failures;
  return FtResult::kSendFailed;
}

FtResult FtSensorDriver::start() noexcept {
  if (link_ == nullptr) return FtResult::kNotOpen;
  FtResult r = send({etherdaq::Command::kSetSpeed, speed_data_});
  if (r == FtResult::kOk) r = send(etherdaq::filter_request(options_.filter));
  if (r == FtResult::kOk) r = send(etherdaq::start_request(etherdaq::kInfiniteSamples));
  if (r != FtResult::kOk) return r;
  streaming_ = true;
  have_sequence_ = false;
  have_sample_ = false;
  have_counts_ = false;
  same_counts_ = 0;
  reading_.wrench.setZero();
  reading_.status = FtStatus::kNoData;
  return FtResult::kOk;
}

FtResult FtSensorDriver::stop() noexcept {
  const FtResult r = send(etherdaq::stop_request());
  if (r == FtResult::kOk) streaming_ = false;
  return r;
}

FtResult FtSensorDriver::request_bias(bool on) noexcept { return send(etherdaq::bias_request(on)); }

FtSensorDriver::Verdict FtSensorDriver::check(std::size_t length, std::uint32_t& lost) noexcept {
  if (length != etherdaq::kRecordSize) {
    ++counters_.rejected_size;
    return Verdict::kReject;
  }
  (void)etherdaq::decode(std::span<const std::uint8_t>(buffer_.data(), length), record_);

  // Sequence first: a record whose payload we refuse still tells us nothing was lost.
  if (have_sequence_) {
    // Signed difference: correct across the 2^32 wrap of the counter.
    const auto diff = static_cast<std::int32_t>(record_.hs_sequence - last_sequence_);
    if (diff < -kResyncWindow) {
      // Far behind: the sensor restarted its count (another client's start, a power cycle).
      // Discarding until it catches up would blind us, so follow it.
      ++counters_.resyncs;
    } else if (diff <= 0) {
      ++counters_.out_of_order;
      return Verdict::kDiscard;
    } else {
      const auto gap = static_cast<std::uint32_t>(diff - 1);
      lost += gap;
      counters_.lost += gap;
    }
  }
  have_sequence_ = true;
  last_sequence_ = record_.hs_sequence;

  if (record_.status != 0) {
    counters_.latched_status = record_.status;
    ++counters_.rejected_status;
    return Verdict::kReject;
  }
  for (std::size_t i = 0; i < 6; ++i) {
    const std::int64_t limit = i < 3 ? max_force_counts_ : max_torque_counts_;
    const std::int64_t c = record_.counts[i];
    if (limit > 0 && (c > limit || c < -limit)) {
      ++counters_.rejected_range;
      return Verdict::kReject;
    }
  }
  if (frozen_limit_ > 0) {
    same_counts_ = have_counts_ && record_.counts == last_counts_ ? same_counts_ + 1 : 0;
    last_counts_ = record_.counts;
    have_counts_ = true;
    if (same_counts_ >= frozen_limit_) {
      ++counters_.rejected_frozen;
      return Verdict::kReject;
    }
  }
  return Verdict::kAccept;
}

FtReading FtSensorDriver::poll(double now) noexcept {
  if (link_ == nullptr) {
    reading_ = FtReading{};
    reading_.status = FtStatus::kNotOpen;
    return reading_;
  }

  std::array<std::int64_t, 6> sum{};
  std::uint32_t samples = 0;
  std::uint32_t lost = 0;
  std::uint32_t rejected = 0;
  std::size_t reads = 0;
  for (;;) {
    if (reads == kMaxDatagramsPerPoll) {
      // The rest waits for the next cycle: a bounded poll keeps the cycle's time bounded.
      ++counters_.poll_limit_hits;
      break;
    }
    // The port reports a datagram's real length even when it is longer than the buffer, so
    // an oversized datagram is recognised instead of read as a valid prefix.
    std::size_t n = 0;
    const board::DatagramStatus st = link_->receive(buffer_, n);
    if (st == board::DatagramStatus::kEmpty) break;
    if (st != board::DatagramStatus::kOk && st != board::DatagramStatus::kTruncated) {
      // E.g. ECONNREFUSED: an ICMP "port unreachable" for an earlier request. The error is
      // reported once and cleared, so keep draining.
      last_errno_ = link_->last_error();
      ++counters_.socket_errors;
      ++reads;
      continue;
    }
    ++reads;
    ++counters_.datagrams;
    switch (check(n, lost)) {
      case Verdict::kAccept:
        for (std::size_t i = 0; i < 6; ++i) sum[i] += record_.counts[i];
        ++samples;
        break;
      case Verdict::kReject: ++rejected; break;
      case Verdict::kDiscard: break;
    }
  }

  reading_.samples = samples;
  reading_.lost = lost;
  reading_.rejected = rejected;
  if (samples > 0) {
    counters_.accepted += samples;
    const auto n = static_cast<double>(samples);
    for (std::size_t i = 0; i < 6; ++i) {
      const double unit = i < 3 ? counts_per_force_ : counts_per_torque_;
      // Integer sum (exact), then one rounded division for the mean and one for the unit.
      reading_.wrench[static_cast<Eigen::Index>(i)] = static_cast<double>(sum[i]) / n / unit;
    }
    reading_.status = FtStatus::kFresh;
    reading_.age = 0.0;
    reading_.last_sequence = last_sequence_;
    have_sample_ = true;
    last_fresh_time_ = now;
  } else if (!have_sample_) {
    reading_.status = FtStatus::kNoData;
    reading_.wrench.setZero();
  } else {
    reading_.age = now - last_fresh_time_;
    if (reading_.age + kTimeEpsilon >= options_.timeout) {
      reading_.status = FtStatus::kStale;
      ++counters_.stale_polls;
    } else {
      reading_.status = FtStatus::kHeld;
    }
  }
  return reading_;
}

}  // namespace coweld::fw
