#pragma once
// Wrist force/torque sensor driver: an OptoForce / OnRobot HEX (EtherDAQ) sensor streaming
// one 36-byte record per sample over UDP (common/fieldbus/etherdaq_protocol.hpp), read once per
// controller cycle. The paper's rig streams at 1 kHz into a 5 ms cycle: five samples a cycle,
// which poll() averages into one wrench.
//
// Real time. open() connects the board's datagram endpoint (start-up, not RT). Everything after
// it is noexcept, allocation-free and non-blocking: poll() drains the endpoint until it is
// empty (at most kMaxDatagramsPerPoll datagrams, then it stops and counts the hit), and the
// request calls send one datagram. Results are status codes and counters.
//
// What poll() checks, per datagram, in this order:
//  - size: exactly 36 bytes (the port reports the true length of an oversized one);
//  - hs_sequence against the last accepted record: a jump of d > 1 counts d - 1 lost records;
//    -1000 <= d <= 0 (duplicate, reordered) is discarded; d < -1000 is a sensor that restarted
//    its count, which the driver follows (counted as a resync);
//  - status != 0: a sensor fault; the sample is discarded, the status latched;
//  - range (optional): |F| or |T| per axis above the configured limit is implausible;
//  - frozen: a record whose six counts equal the previous record's, when that has gone on for
//    `frozen_time` of records (at the configured rate), is refused. A live sensor's ADCs never
//    repeat six channels exactly for long (their noise is several counts); a sensor whose
//    converter hung but whose firmware still streams does, with fresh sequence numbers.
// Accepted samples are summed in integer counts, so the mean of n samples is exact; the
// wrench is mean counts / counts per unit [N, N m] in the sensor frame.
//
// Freshness: a poll with at least one accepted sample is Fresh. Without one the driver holds
// the last mean: Held while less than `timeout` has passed since the last Fresh poll, Stale
// from then on (timeout = one cycle makes the first empty cycle Stale). Before the first
// sample after start() the status is NoData. Times are the caller's clock, in seconds.
//
// Bias is the sensor's own: request_bias(true) makes the sensor subtract its present load.
//
// The driver owns no socket: it talks through a board::Datagram (board/datagram.hpp) that the
// composition root gives it: a UDP socket on Linux, an in-process pipe to the simulated
// sensor on the sim board, the RTOS's IP stack on another port.

#include "board/datagram.hpp"
#include "common/fieldbus/etherdaq_protocol.hpp"
#include "common/math/se3.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace coweld::fw {

enum class FtStatus : std::uint8_t {
  kFresh,    // at least one new sample this poll: wrench is their mean
  kHeld,     // no new sample, the last one is younger than the timeout: wrench is the last mean
  kStale,    // no new sample for at least the timeout: wrench is the last mean, do not use it
  kNoData,   // nothing received since start(): wrench is zero
  kNotOpen,  // open() has not succeeded
};
const char* to_string(FtStatus s) noexcept;

enum class FtResult : std::uint8_t {
  kOk,
  kBadAddress,   // not a dotted IPv4 address (no name lookup: none on the RT board)
  kBadConfig,    // counts per unit <= 0, rate outside (0, 1000] Hz, timeout <= 0, bad filter
  kSocketError,  // the datagram endpoint could not be opened or connected (last_errno())
  kSendFailed,   // a request could not be sent now (errno in last_errno())
  kNotOpen,
};
const char* to_string(FtResult r) noexcept;

struct FtDriverOptions {
  double timeout = 0.005;                            // s without samples before Stale
  etherdaq::Filter filter = etherdaq::Filter::kNone;  // the sensor's low-pass
  double max_force = 0.0;                            // N per axis, 0 = no range check
  double max_torque = 0.0;                           // N m per axis, 0 = no range check
  double frozen_time = 0.0;  // s of records with six identical counts before they are refused; 0 = no check
};

struct FtReading {
  Vec6 wrench = Vec6::Zero();  // [Fx Fy Fz Tx Ty Tz] in N, N m
  FtStatus status = FtStatus::kNotOpen;
  std::uint32_t samples = 0;        // samples averaged into this reading (0 unless Fresh)
  std::uint32_t lost = 0;           // records lost (sequence gaps) seen in this poll
  std::uint32_t rejected = 0;       // datagrams rejected in this poll (size, status, range)
  double age = 0.0;                 // s since the last Fresh poll (0 when Fresh)
  std::uint32_t last_sequence = 0;  // hs_sequence of the newest accepted record
};

/// Totals since open() (start() does not reset them).
struct FtCounters {
  std::uint64_t datagrams = 0;        // everything recv() returned
  std::uint64_t accepted = 0;         // samples averaged into readings
  std::uint64_t lost = 0;             // sum of sequence gaps
  std::uint64_t out_of_order = 0;     // hs_sequence not newer than the last (discarded)
  std::uint64_t resyncs = 0;          // hs_sequence far behind: sensor restarted, followed
  std::uint64_t rejected_size = 0;    // not 36 bytes
  std::uint64_t rejected_status = 0;  // status != 0
  std::uint64_t rejected_range = 0;   // outside the configured range
  std::uint64_t rejected_frozen = 0;  // the same six counts for frozen_time and longer
  std::uint64_t socket_errors = 0;    // recv errors other than EAGAIN/EINTR (e.g. ECONNREFUSED)
  std::uint64_t poll_limit_hits = 0;  // polls that stopped at kMaxDatagramsPerPoll
  std::uint64_t stale_polls = 0;
  std::uint64_t requests_sent = 0;
  std::uint64_t send_failures = 0;
  std::uint32_t latched_status = 0;   // last non-zero status word the sensor reported
};

class FtSensorDriver {
 public:
  static constexpr std::size_t kMaxDatagramsPerPoll = 256;
  /// A record more than this far behind the last is a restarted count, not a reordering.
  static constexpr std::int32_t kResyncWindow = 1000;

  FtSensorDriver() noexcept = default;
  ~FtSensorDriver();  // sends Stop if streaming (best effort) and closes the endpoint
  FtSensorDriver(const FtSensorDriver&) = delete;
  FtSensorDriver& operator=(const FtSensorDriver&) = delete;

  /// Opens `link` on any local port and connects it to the sensor at `address` (dotted IPv4)
  /// : `port`. The driver uses `link` (which must outlive it, or the next open/close) until
  /// close(). The rate is what start() requests (SetSpeed has 1 ms resolution: 1000, 500,
  /// 333.3, ... Hz). Re-opening closes the previous endpoint. Not RT.
  FtResult open(board::Datagram& link, const char* address, std::uint16_t port, double counts_per_force,
                double counts_per_torque, double rate_hz,
                const FtDriverOptions& options = {}) noexcept;
  void close() noexcept;
  bool is_open() const noexcept { return link_ != nullptr; }

  /// Sends SetSpeed, SetFilter and StartStreaming (until stopped) and forgets the last
  /// sequence number, so a sensor that restarts its count is not seen as a gap. UDP may lose
  /// a request: if poll() stays NoData, call start() again.
  FtResult start() noexcept;
  FtResult stop() noexcept;
  FtResult request_bias(bool on) noexcept;
  FtResult send(const etherdaq::Request& request) noexcept;

  /// One controller cycle: reads every pending record and returns their mean. `now` in s.
  FtReading poll(double now) noexcept;

  const FtReading& last() const noexcept { return reading_; }
  const FtCounters& counters() const noexcept { return counters_; }
  int last_errno() const noexcept { return last_errno_; }
  double rate_hz() const noexcept { return etherdaq::rate_from_speed_data(speed_data_); }
  std::uint16_t local_port() const noexcept { return local_port_; }

 private:
  enum class Verdict : std::uint8_t { kAccept, kReject, kDiscard };
  Verdict check(std::size_t length, std::uint32_t& lost) noexcept;

  board::Datagram* link_ = nullptr;
  std::uint16_t local_port_ = 0;
  double counts_per_force_ = etherdaq::kDefaultCountsPerForce;
  double counts_per_torque_ = etherdaq::kDefaultCountsPerTorque;
  std::uint32_t speed_data_ = 1;
  FtDriverOptions options_{};
  std::int64_t max_force_counts_ = 0;   // 0 = no check
  std::int64_t max_torque_counts_ = 0;  // 0 = no check

  bool streaming_ = false;
  bool have_sequence_ = false;
  bool have_sample_ = false;
  std::uint32_t last_sequence_ = 0;
  double last_fresh_time_ = 0.0;
  std::array<std::int32_t, 6> last_counts_{};
  bool have_counts_ = false;
  std::uint32_t same_counts_ = 0;   // records in a row whose counts equal the one before
  std::uint32_t frozen_limit_ = 0;  // that many in a row: frozen (0 = no check)

  etherdaq::Record record_{};
  alignas(8) std::array<std::uint8_t, 64> buffer_{};  // > 36 so an oversized datagram shows
  FtReading reading_{};
  FtCounters counters_{};
  int last_errno_ = 0;
};

}  // namespace coweld::fw
