#pragma once
// A simulated OptoForce / OnRobot HEX EtherDAQ sensor behind a board::Datagram endpoint
// (board/datagram.hpp) that the caller opens: an in-process pipe on the sim board
// (board/sim/inproc_datagram.hpp), or an unconnected UDP socket bound on loopback in tests of
// the real socket. It obeys the EtherDAQ requests (common/fieldbus/etherdaq_protocol.hpp) and
// streams one 36-byte record per sample to its peer (an unconnected socket: whoever sent the
// last request, as the real sensor does) once a request has arrived.
//
// No threads: pump(now) first applies the requests that arrived, then sends every record
// whose sample time t0 + k / rate is <= now, so tests and the simulator drive it on a virtual
// clock (pump the server, then poll the driver). t0 is the `now` of the pump that read the
// StartStreaming request. The wrench is sampled at each record's own time from a source
// callback, or is the constant of set_wrench(). Counts = round(w * counts per unit) minus the
// bias offset (the counts at the moment a Bias-on request was applied).
//
// hs_sequence restarts at 1 with every StartStreaming (like ATI RDT); ft_sequence counts every
// sample since construction. SetFilter is recorded but not modelled (the driver's averaging
// over a cycle is the filter the controller relies on; board/sim/cell_plant adds noise).
//
// Fault injection (all deterministic for the seed):
//  - set_drop_probability(p): each record is not sent with probability p; it still consumes
//    a sequence number, so the receiver sees a gap;
//  - halt() / resume(): the sensor goes silent without a request (cable, power, switch); the
//    records it would have sent consume sequence numbers, as a running sensor's would;
//  - corrupt_next(kind): the next record is sent damaged (see FtCorruption);
//  - set_faults(SimFtFaults): a sensor that is not what its controller is configured for (a
//    wrong scale, a frame turned against the TCP, a lower rate than asked, an error status);
//    the bring-up check (firmware/app/ft_check.hpp) must refuse each.
// Host/sim side: may allocate and throws std::runtime_error on a bad configuration.

#include "board/datagram.hpp"
#include "common/fieldbus/etherdaq_protocol.hpp"
#include "common/math/se3.hpp"

#include <array>
#include <cstdint>
#include <functional>
#include <string>

namespace coweld::sim {

struct SimFtServerConfig {
  double counts_per_force = etherdaq::kDefaultCountsPerForce;
  double counts_per_torque = etherdaq::kDefaultCountsPerTorque;
  double rate_hz = 1000.0;  // until a SetSpeed request changes it
  std::uint64_t seed = 1;
};

enum class FtCorruption : std::uint8_t {
  kTruncated,    // only the first 20 bytes are sent
  kOversized,    // 4 stray bytes appended (40 bytes)
  kStatusFault,  // status word 0x80000000 (sensor fault), payload intact
  kSaturated,    // Fx counts at INT32_MAX (an implausible value, for range checks)
};

/// A simulated sensor that differs from its configuration (coweld-fw --ft-check
/// --sim-ft-fault ROBOT:KIND).
struct SimFtFaults {
  /// The sensor's real counts per unit are `scale` x the configured ones (0.01: the
  /// configuration claims 100 x too many counts per N, so every force reads 100 x too small).
  double scale = 1.0;
  /// The sensor's frame turned about the TCP's z axis by this angle [deg]: it reports the
  /// wrench on its own axes, R_z(angle)^T w_tcp (a sensor bolted on at the wrong hole).
  double rotate_deg = 0.0;
  /// > 0: the sensor streams at most this fast [Hz], whatever SetSpeed asks.
  double max_rate_hz = 0.0;
  /// != 0: every record carries this status word (a sensor reporting an error).
  std::uint32_t status = 0;
  friend bool operator==(const SimFtFaults&, const SimFtFaults&) = default;
};
/// The status word of the `status` fault without a value: bit 31, as corrupt_next's.
inline constexpr std::uint32_t kSimFtErrorStatus = 0x80000000u;

/// Applies one fault "scale=F", "rotate=DEG", "rate=HZ", "status" or "status=WORD" (decimal
/// or 0x hex) to `faults`; false with the reason in `why` (names the text and what is wrong).
bool parse_sim_ft_fault(const std::string& text, SimFtFaults& faults, std::string& why);

class SimFtServer {
 public:
  using WrenchSource = std::function<Vec6(double t)>;

  struct Counters {
    std::uint64_t sent = 0;         // datagrams sent (corrupted ones included)
    std::uint64_t dropped = 0;      // records withheld by the drop probability
    std::uint64_t suppressed = 0;   // records withheld while halted
    std::uint64_t corrupted = 0;
    std::uint64_t requests = 0;     // valid requests applied
    std::uint64_t bad_requests = 0; // wrong size, header, command or data
    std::uint64_t send_errors = 0;
  };

  /// `link` (open, and connected where it is a socket) outlives the server.
  explicit SimFtServer(board::Datagram& link, const SimFtServerConfig& config = {});
  ~SimFtServer() = default;
  SimFtServer(const SimFtServer&) = delete;
  SimFtServer& operator=(const SimFtServer&) = delete;

  /// The local port of the sensor's endpoint (a socket's ephemeral port).
  std::uint16_t port() const noexcept { return link_.local_port(); }

  /// Constant true wrench [N, N m] (replaces a source).
  void set_wrench(const Vec6& wrench);
  /// True wrench as a function of the sample time (replaces a constant).
  void set_wrench_source(WrenchSource source);

  /// Applies pending requests, then sends the records due up to `now` [s]. Returns the
  /// number of records generated (sent, dropped, suppressed or corrupted) in this call.
  std::uint64_t pump(double now);

  void set_drop_probability(double p);
  void halt() noexcept { halted_ = true; }
  void resume() noexcept { halted_ = false; }
  /// A hung converter: records keep coming with fresh sequence numbers but every one carries
  /// the counts of the last record before the freeze.
  void freeze(bool frozen) noexcept {
    frozen_ = frozen;
    have_frozen_counts_ = false;
  }
  void corrupt_next(FtCorruption kind) noexcept;
  /// Throws std::runtime_error for a scale <= 0, a rate < 0 or above 1 kHz.
  void set_faults(const SimFtFaults& faults);
  const SimFtFaults& faults() const noexcept { return faults_; }

  bool streaming() const noexcept { return streaming_; }
  bool halted() const noexcept { return halted_; }
  bool biased() const noexcept { return biased_; }
  /// The rate it streams at: SetSpeed's, or the max_rate_hz fault's when that is lower.
  double rate_hz() const noexcept { return 1000.0 / static_cast<double>(effective_period_ms()); }
  std::uint32_t filter() const noexcept { return filter_; }
  /// hs_sequence the next record will carry.
  std::uint32_t next_sequence() const noexcept { return sequence_ + 1; }
  const Counters& counters() const noexcept { return counters_; }

 private:
  void apply(const etherdaq::Request& request, double now);
  Vec6 wrench_at(double t) const;
  std::array<std::int32_t, 6> counts_at(double t) const;
  void emit(double t);
  bool draw_drop();
  std::uint32_t effective_period_ms() const noexcept;

  board::Datagram& link_;
  SimFtServerConfig config_;

  Vec6 wrench_ = Vec6::Zero();
  WrenchSource source_;

  bool have_client_ = false;

  bool streaming_ = false;
  bool halted_ = false;
  bool frozen_ = false;
  bool have_frozen_counts_ = false;
  std::array<std::int32_t, 6> frozen_counts_{};
  bool biased_ = false;
  std::array<std::int64_t, 6> bias_counts_{};
  std::uint32_t period_ms_ = 1;
  std::uint32_t filter_ = 0;
  std::uint32_t remaining_ = 0;  // records left when started with a count; 0 = unlimited
  bool limited_ = false;
  double t0_ = 0.0;
  std::uint64_t k_ = 0;  // next sample index since t0_
  std::uint32_t sequence_ = 0;
  std::uint32_t ft_sequence_ = 0;

  double drop_probability_ = 0.0;
  std::uint64_t rng_state_ = 0;
  bool corrupt_pending_ = false;
  FtCorruption corruption_ = FtCorruption::kTruncated;
  SimFtFaults faults_{};

  Counters counters_{};
};

}  // namespace coweld::sim
