// F/T driver against the simulated EtherDAQ sensor over real UDP sockets on loopback
// (board/linux/udp_datagram, 127.0.0.1, ephemeral ports), on a virtual clock: each 5 ms cycle
// pumps the server to `t`, then polls the driver at `t`. Loopback delivery happens inside
// send(), so what the server sent before poll() is in the driver's socket when poll() reads
// it. (The sim board wires the same two through an in-process pipe instead.)
//
// References: sample values are recomputed from the wrench source and the sample times (and
// checked against the continuous wrench to half a count); lost counts against the server's
// own drop counter; wire-level cases (sequence wrap, reordering, foreign senders) against a
// hand-driven raw socket that plays the sensor.

#include "board/linux/udp_datagram.hpp"
#include "board/sim/sim_ft_server.hpp"
#include "common/fieldbus/etherdaq_protocol.hpp"
#include "firmware/fieldbus/ft_sensor_driver.hpp"

#include "support/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>

namespace coweld::fw {
namespace {

using etherdaq::kDefaultCountsPerForce;
using etherdaq::kDefaultCountsPerTorque;

constexpr double kCycle = 0.005;  // paper: 5 ms controller cycle, sensor at 1 kHz
constexpr double kSample = 0.001;

double cycle_time(int c) { return c * kCycle; }

Vec6 test_wrench() {
  Vec6 w;
  w << 3.25, -7.5, 15.125, 0.375, -0.062, 1.5;  // whole counts at 1000 per unit
  return w;
}

/// The simulated sensor's socket: bound on loopback (any free port) and, once the driver is
/// open, connected to the driver's port (unconnected it would answer the last requester).
board::UdpDatagram& loopback(board::UdpDatagram& link) {
  EXPECT_EQ(link.open("127.0.0.1", 0), board::DatagramStatus::kOk);
  return link;
}

struct Rig {
  explicit Rig(const sim::SimFtServerConfig& config = {}, FtDriverOptions options = {})
      : server(loopback(server_link), config) {
    result = driver.open(driver_link, "127.0.0.1", server.port(), config.counts_per_force,
                         config.counts_per_torque, 1000.0, options);
    EXPECT_EQ(server_link.connect("127.0.0.1", driver.local_port()), board::DatagramStatus::kOk);
  }
  FtReading cycle(double t) {
    server.pump(t);
    return driver.poll(t);
  }
  // Start streaming at t = 0 and consume the first record (sample at t0 = 0).
  void start() {
    ASSERT_EQ(result, FtResult::kOk);
    ASSERT_EQ(driver.start(), FtResult::kOk);
    const FtReading r = cycle(0.0);
    ASSERT_EQ(r.status, FtStatus::kFresh);
    ASSERT_EQ(r.samples, 1u);
  }
  board::UdpDatagram server_link;  // before the server and the driver: it outlives them
  board::UdpDatagram driver_link;
  sim::SimFtServer server;
  FtSensorDriver driver;
  FtResult result = FtResult::kNotOpen;
};

TEST(FtSensorDriver, OpenValidatesAddressAndConfig) {
  board::UdpDatagram link;
  FtSensorDriver d;
  EXPECT_EQ(d.poll(0.0).status, FtStatus::kNotOpen);
  EXPECT_EQ(d.start(), FtResult::kNotOpen);
  EXPECT_EQ(d.open(link, "localhost", 40000, 1e4, 1e5, 1000.0), FtResult::kBadAddress);  // no DNS
  EXPECT_EQ(d.open(link, "127.0.0", 40000, 1e4, 1e5, 1000.0), FtResult::kBadAddress);
  EXPECT_EQ(d.open(link, "127.0.0.1", 0, 1e4, 1e5, 1000.0), FtResult::kBadAddress);
  EXPECT_EQ(d.open(link, "127.0.0.1", 40000, 0.0, 1e5, 1000.0), FtResult::kBadConfig);
  EXPECT_EQ(d.open(link, "127.0.0.1", 40000, 1e4, -1.0, 1000.0), FtResult::kBadConfig);
  EXPECT_EQ(d.open(link, "127.0.0.1", 40000, 1e4, 1e5, 2000.0), FtResult::kBadConfig);
  EXPECT_EQ(d.open(link, "127.0.0.1", 40000, 1e4, 1e5, 1000.0, {.timeout = 0.0}), FtResult::kBadConfig);
  EXPECT_FALSE(d.is_open());
}

TEST(FtSensorDriver, NoDataBeforeTheFirstSample) {
  Rig rig;
  ASSERT_EQ(rig.result, FtResult::kOk);
  EXPECT_NE(rig.driver.local_port(), 0);
  // Not started: the server streams nothing, however long we wait.
  for (int c = 0; c < 5; ++c) EXPECT_EQ(rig.cycle(cycle_time(c)).status, FtStatus::kNoData);
  EXPECT_FALSE(rig.server.streaming());
}

TEST(FtSensorDriver, StartsStreamingAtOneKilohertzFiveSamplesPerCycle) {
  sim::SimFtServerConfig config;
  config.rate_hz = 100.0;  // the driver's SetSpeed must change this
  FtDriverOptions options;
  options.filter = etherdaq::Filter::kHz150;
  Rig rig(config, options);
  rig.server.set_wrench(test_wrench());
  rig.start();
  EXPECT_TRUE(rig.server.streaming());
  EXPECT_DOUBLE_EQ(rig.server.rate_hz(), 1000.0);
  EXPECT_EQ(rig.server.filter(), 2u);
  EXPECT_EQ(rig.server.counters().requests, 3u);  // speed, filter, start

  for (int c = 1; c <= 200; ++c) {
    const FtReading r = rig.cycle(cycle_time(c));
    ASSERT_EQ(r.status, FtStatus::kFresh) << "cycle " << c;
    ASSERT_EQ(r.samples, 5u) << "cycle " << c;
    EXPECT_EQ(r.lost, 0u);
    EXPECT_EQ(r.last_sequence, 1u + 5u * static_cast<std::uint32_t>(c));
  }
  const FtCounters& k = rig.driver.counters();
  EXPECT_EQ(k.accepted, 1u + 5u * 200u);
  EXPECT_EQ(k.accepted, rig.server.counters().sent);
  EXPECT_EQ(k.lost, 0u);
  EXPECT_EQ(k.out_of_order + k.rejected_size + k.rejected_status + k.socket_errors, 0u);
}

TEST(FtSensorDriver, AveragesTheFiveSamplesOfACycleExactly) {
  const double cpf = 2000.0;
  const double cpt = 50000.0;
  sim::SimFtServerConfig config;
  config.counts_per_force = cpf;
  config.counts_per_torque = cpt;
  Rig rig(config);
  // A ramp with a wobble, so every sample of a cycle differs and rounding matters.
  auto wrench = [](double t) {
    Vec6 w;
    for (int i = 0; i < 6; ++i) {
      w[i] = (i + 1) * (10.0 * t - 0.3) + 0.01 * std::sin(2000.0 * t + i);
    }
    return w;
  };
  rig.server.set_wrench_source(wrench);
  rig.start();

  for (int c = 1; c <= 50; ++c) {
    const FtReading r = rig.cycle(cycle_time(c));
    ASSERT_EQ(r.status, FtStatus::kFresh);
    ASSERT_EQ(r.samples, 5u);
    // Samples k = 5c-4 .. 5c at t_k = k ms: the reference mean of their quantised counts.
    std::array<std::int64_t, 6> sum{};
    Vec6 continuous = Vec6::Zero();
    for (int k = 5 * c - 4; k <= 5 * c; ++k) {
      const Vec6 w = wrench(k * kSample);
      const auto counts = etherdaq::to_counts(w, cpf, cpt);
      for (std::size_t i = 0; i < 6; ++i) sum[i] += counts[i];
      continuous += w / 5.0;
    }
    for (int i = 0; i < 6; ++i) {
      const double unit = i < 3 ? cpf : cpt;
      const double expected = static_cast<double>(sum[static_cast<std::size_t>(i)]) / 5.0 / unit;
      EXPECT_DOUBLE_EQ(r.wrench[i], expected) << "cycle " << c << " axis " << i;
      // Quantisation bound against the unquantised mean: half a count.
      EXPECT_LE(std::abs(r.wrench[i] - continuous[i]), 0.5 / unit + 1e-12);
    }
  }
}

TEST(FtSensorDriver, ScalesCountsByTheConfiguredCountsPerUnit) {
  // The server and the driver disagree on purpose: a sensor calibrated at 1000/1000 read by a
  // driver told 2000/4000 reads half the force and a quarter of the torque.
  sim::SimFtServerConfig config;
  config.counts_per_force = 1000.0;
  config.counts_per_torque = 1000.0;
  board::UdpDatagram server_link;
  board::UdpDatagram driver_link;
  sim::SimFtServer server(loopback(server_link), config);
  server.set_wrench(test_wrench());
  FtSensorDriver driver;
  ASSERT_EQ(driver.open(driver_link, "127.0.0.1", server.port(), 2000.0, 4000.0, 1000.0), FtResult::kOk);
  ASSERT_EQ(server_link.connect("127.0.0.1", driver.local_port()), board::DatagramStatus::kOk);
  ASSERT_EQ(driver.start(), FtResult::kOk);
  server.pump(0.0);
  const FtReading r = driver.poll(0.0);
  ASSERT_EQ(r.status, FtStatus::kFresh);
  const Vec6 w = test_wrench();  // multiples of 1/1000: exact in counts
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(r.wrench[i], w[i] / 2.0);
  for (int i = 3; i < 6; ++i) EXPECT_DOUBLE_EQ(r.wrench[i], w[i] / 4.0);
}

TEST(FtSensorDriver, BiasRequestZeroesTheReading) {
  Rig rig;
  const Vec6 load = test_wrench();
  rig.server.set_wrench(load);
  rig.start();
  FtReading r = rig.cycle(cycle_time(1));
  ASSERT_EQ(r.status, FtStatus::kFresh);
  EXPECT_TRUE(r.wrench.isApprox(load, 1e-12));

  ASSERT_EQ(rig.driver.request_bias(true), FtResult::kOk);
  r = rig.cycle(cycle_time(2));
  ASSERT_EQ(r.status, FtStatus::kFresh);
  EXPECT_TRUE(rig.server.biased());
  for (int i = 0; i < 6; ++i) EXPECT_EQ(r.wrench[i], 0.0) << "axis " << i;

  // A change of load after biasing reads as the change alone.
  Vec6 delta;
  delta << 1.0, -2.0, 0.5, 0.01, 0.02, -0.03;
  rig.server.set_wrench(load + delta);
  r = rig.cycle(cycle_time(3));
  const auto c_now = etherdaq::to_counts(load + delta, kDefaultCountsPerForce, kDefaultCountsPerTorque);
  const auto c_bias = etherdaq::to_counts(load, kDefaultCountsPerForce, kDefaultCountsPerTorque);
  for (std::size_t i = 0; i < 6; ++i) {
    const double unit = i < 3 ? kDefaultCountsPerForce : kDefaultCountsPerTorque;
    EXPECT_DOUBLE_EQ(r.wrench[static_cast<Eigen::Index>(i)],
                     static_cast<double>(c_now[i] - c_bias[i]) / unit);
  }

  ASSERT_EQ(rig.driver.request_bias(false), FtResult::kOk);
  r = rig.cycle(cycle_time(4));
  EXPECT_FALSE(rig.server.biased());
  EXPECT_TRUE(r.wrench.isApprox(load + delta, 1e-9));
}

TEST(FtSensorDriver, CountsSequenceGapsWhenTheServerDropsRecords) {
  sim::SimFtServerConfig config;
  config.seed = 20190805;
  Rig rig(config);
  rig.server.set_wrench(test_wrench());
  rig.start();
  rig.server.set_drop_probability(0.2);

  std::uint64_t lost_per_poll = 0;
  std::uint64_t generated = 1;  // the record of start()
  for (int c = 1; c <= 400; ++c) {
    rig.server.pump(cycle_time(c));
    const FtReading r = rig.driver.poll(cycle_time(c));
    lost_per_poll += r.lost;
    if (r.samples > 0) {
      EXPECT_TRUE(r.wrench.isApprox(test_wrench(), 1e-12));
    }
  }
  // A gap is seen when the next record arrives: end with a clean cycle.
  rig.server.set_drop_probability(0.0);
  generated += 400 * 5;
  const FtReading last = rig.cycle(cycle_time(401));
  generated += 5;
  lost_per_poll += last.lost;

  const auto& s = rig.server.counters();
  const FtCounters& k = rig.driver.counters();
  EXPECT_GT(s.dropped, 300u);  // ~20 % of 2000
  EXPECT_LT(s.dropped, 500u);
  EXPECT_EQ(k.lost, s.dropped);
  EXPECT_EQ(lost_per_poll, k.lost);
  EXPECT_EQ(k.accepted, s.sent);
  EXPECT_EQ(k.accepted + k.lost, generated);
}

TEST(FtSensorDriver, DropsAreDeterministicForASeed) {
  auto run = [](std::uint64_t seed) {
    sim::SimFtServerConfig config;
    config.seed = seed;
    Rig rig(config);
    rig.start();
    rig.server.set_drop_probability(0.3);
    std::uint64_t pattern = 0;
    for (int c = 1; c <= 64; ++c) pattern = pattern * 3 + rig.cycle(cycle_time(c)).lost;
    return pattern;
  };
  EXPECT_EQ(run(5), run(5));
  EXPECT_NE(run(5), run(6));
}

TEST(FtSensorDriver, StaleWithinOneCycleWhenTheServerStops) {
  Rig rig;  // timeout = one cycle
  rig.server.set_wrench(test_wrench());
  rig.start();
  ASSERT_EQ(rig.cycle(cycle_time(1)).status, FtStatus::kFresh);

  rig.server.halt();  // silent: no request, the sensor just goes quiet
  FtReading r = rig.cycle(cycle_time(2));
  EXPECT_EQ(r.status, FtStatus::kStale);
  EXPECT_EQ(r.samples, 0u);
  EXPECT_NEAR(r.age, kCycle, 1e-12);
  EXPECT_TRUE(r.wrench.isApprox(test_wrench(), 1e-12));  // last value held, flagged
  r = rig.cycle(cycle_time(3));
  EXPECT_EQ(r.status, FtStatus::kStale);
  EXPECT_EQ(rig.driver.counters().stale_polls, 2u);

  // Back again: fresh, and the records it could not send show as lost.
  rig.server.resume();
  r = rig.cycle(cycle_time(4));
  EXPECT_EQ(r.status, FtStatus::kFresh);
  EXPECT_EQ(r.samples, 5u);
  EXPECT_EQ(r.lost, 10u);
  EXPECT_EQ(rig.driver.counters().lost, rig.server.counters().suppressed);

  // A Stop request ends the stream the same way.
  ASSERT_EQ(rig.driver.stop(), FtResult::kOk);
  r = rig.cycle(cycle_time(5));
  EXPECT_FALSE(rig.server.streaming());
  EXPECT_EQ(r.status, FtStatus::kStale);
}

TEST(FtSensorDriver, HeldUntilALongerTimeoutThenStale) {
  FtDriverOptions options;
  options.timeout = 2 * kCycle;
  Rig rig({}, options);
  rig.server.set_wrench(test_wrench());
  rig.start();
  ASSERT_EQ(rig.cycle(cycle_time(1)).status, FtStatus::kFresh);
  rig.server.halt();
  const FtReading held = rig.cycle(cycle_time(2));
  EXPECT_EQ(held.status, FtStatus::kHeld);
  EXPECT_TRUE(held.wrench.isApprox(test_wrench(), 1e-12));
  EXPECT_EQ(rig.cycle(cycle_time(3)).status, FtStatus::kStale);
}

TEST(FtSensorDriver, RestartAfterStopIsNotAGap) {
  Rig rig;
  rig.start();
  for (int c = 1; c <= 10; ++c) rig.cycle(cycle_time(c));
  ASSERT_EQ(rig.driver.stop(), FtResult::kOk);
  rig.cycle(cycle_time(11));
  // The sensor restarts hs_sequence at 1; the driver must neither discard nor count a gap.
  ASSERT_EQ(rig.driver.start(), FtResult::kOk);
  EXPECT_EQ(rig.cycle(cycle_time(12)).status, FtStatus::kFresh);  // NoData -> first sample
  const FtReading r = rig.cycle(cycle_time(13));
  EXPECT_EQ(r.samples, 5u);
  EXPECT_EQ(r.last_sequence, 6u);
  EXPECT_EQ(rig.driver.counters().lost, 0u);
  EXPECT_EQ(rig.driver.counters().out_of_order, 0u);
}

TEST(FtSensorDriver, RejectsAndCountsCorruptedDatagrams) {
  FtDriverOptions options;
  options.max_force = 1000.0;  // HEX-70-XE-1000N
  options.max_torque = 100.0;
  Rig rig({}, options);
  rig.server.set_wrench(test_wrench());
  rig.start();

  // Short datagram: rejected by size; its sequence number is unreadable, so it is also lost.
  rig.server.corrupt_next(sim::FtCorruption::kTruncated);
  FtReading r = rig.cycle(cycle_time(1));
  EXPECT_EQ(r.status, FtStatus::kFresh);
  EXPECT_EQ(r.samples, 4u);
  EXPECT_EQ(r.rejected, 1u);
  EXPECT_EQ(r.lost, 1u);
  EXPECT_TRUE(r.wrench.isApprox(test_wrench(), 1e-12));
  EXPECT_EQ(rig.driver.counters().rejected_size, 1u);

  // Oversized: MSG_TRUNC shows the real length, so it is not taken as a valid 36-byte prefix.
  rig.server.corrupt_next(sim::FtCorruption::kOversized);
  r = rig.cycle(cycle_time(2));
  EXPECT_EQ(r.samples, 4u);
  EXPECT_EQ(rig.driver.counters().rejected_size, 2u);

  // Sensor fault status: rejected and latched, sequence intact (no gap).
  rig.server.corrupt_next(sim::FtCorruption::kStatusFault);
  r = rig.cycle(cycle_time(3));
  EXPECT_EQ(r.samples, 4u);
  EXPECT_EQ(r.rejected, 1u);
  EXPECT_EQ(r.lost, 0u);
  EXPECT_EQ(rig.driver.counters().rejected_status, 1u);
  EXPECT_EQ(rig.driver.counters().latched_status, 0x80000000u);

  // Implausible value beyond the sensor's range.
  rig.server.corrupt_next(sim::FtCorruption::kSaturated);
  r = rig.cycle(cycle_time(4));
  EXPECT_EQ(r.samples, 4u);
  EXPECT_EQ(r.lost, 0u);
  EXPECT_EQ(rig.driver.counters().rejected_range, 1u);
  EXPECT_TRUE(r.wrench.isApprox(test_wrench(), 1e-12));

  EXPECT_EQ(rig.server.counters().corrupted, 4u);
  const FtCounters& k = rig.driver.counters();
  EXPECT_EQ(k.rejected_size + k.rejected_status + k.rejected_range, 4u);
  EXPECT_EQ(k.datagrams, k.accepted + 4u);
}

TEST(FtSensorDriver, SensorCountStartLimitsTheStream) {
  Rig rig;
  ASSERT_EQ(rig.driver.send(etherdaq::start_request(3)), FtResult::kOk);
  EXPECT_EQ(rig.cycle(0.0).samples, 1u);
  EXPECT_EQ(rig.cycle(0.010).samples, 2u);  // 10 more due, only 3 asked for in all
  EXPECT_FALSE(rig.server.streaming());
}

// ---- the sensor played by hand over a raw loopback socket ----------------------------------

class RawSensor {
 public:
  RawSensor() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len), 0);
    port_ = ntohs(a.sin_port);
  }
  ~RawSensor() { ::close(fd_); }
  std::uint16_t port() const { return port_; }
  void send_to(std::uint16_t port, const std::uint8_t* data, std::size_t n) const {
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    to.sin_port = htons(port);
    EXPECT_EQ(::sendto(fd_, data, n, 0, reinterpret_cast<sockaddr*>(&to), sizeof to),
              static_cast<ssize_t>(n));
  }
  void send_record(std::uint16_t port, std::uint32_t seq, std::int32_t fx) const {
    etherdaq::Record rec;
    rec.hs_sequence = seq;
    rec.counts = {fx, 0, 0, 0, 0, 0};
    std::array<std::uint8_t, etherdaq::kRecordSize> b{};
    etherdaq::encode(rec, b);
    send_to(port, b.data(), b.size());
  }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
};

TEST(FtSensorDriver, SequenceWrapAndReorder) {
  RawSensor sensor;
  board::UdpDatagram link;
  FtSensorDriver d;
  ASSERT_EQ(d.open(link, "127.0.0.1", sensor.port(), 1.0, 1.0, 1000.0), FtResult::kOk);
  const std::uint16_t to = d.local_port();

  // Across the 2^32 wrap: consecutive, no loss.
  for (std::uint32_t s : {0xFFFFFFFEu, 0xFFFFFFFFu, 0u, 1u}) sensor.send_record(to, s, 10);
  FtReading r = d.poll(0.0);
  EXPECT_EQ(r.samples, 4u);
  EXPECT_EQ(r.lost, 0u);

  // A duplicate and an older record are discarded, not averaged; a jump of 3 loses 2.
  sensor.send_record(to, 1u, 999);
  sensor.send_record(to, 0xFFFFFFFFu, 999);
  sensor.send_record(to, 4u, 20);
  r = d.poll(0.005);
  EXPECT_EQ(r.samples, 1u);
  EXPECT_EQ(r.lost, 2u);
  EXPECT_EQ(r.wrench[0], 20.0);
  EXPECT_EQ(d.counters().out_of_order, 2u);

}

// A hung converter behind a live stream: records with fresh sequence numbers and the same six
// counts. frozen_time 0.1 s at 1 kHz: the 100th repeat and later are refused; one changed count
// (a live sensor's noise) starts the count again.
TEST(FtSensorDriver, RefusesASensorWhoseCountsFroze) {
  RawSensor sensor;
  board::UdpDatagram link;
  FtSensorDriver d;
  FtDriverOptions o;
  o.frozen_time = 0.1;
  ASSERT_EQ(d.open(link, "127.0.0.1", sensor.port(), 1.0, 1.0, 1000.0, o), FtResult::kOk);
  const std::uint16_t to = d.local_port();
  std::uint32_t seq = 1;
  for (int i = 0; i < 100; ++i) sensor.send_record(to, seq++, 10);  // the first and 99 repeats
  FtReading r = d.poll(0.0);
  EXPECT_EQ(r.samples, 100u);
  EXPECT_EQ(d.counters().rejected_frozen, 0u);
  for (int i = 0; i < 5; ++i) sensor.send_record(to, seq++, 10);  // repeats 100..104
  r = d.poll(0.005);
  EXPECT_EQ(r.samples, 0u);
  EXPECT_EQ(r.rejected, 5u);
  EXPECT_EQ(d.counters().rejected_frozen, 5u);
  sensor.send_record(to, seq++, 11);
  sensor.send_record(to, seq++, 11);
  r = d.poll(0.010);
  EXPECT_EQ(r.samples, 2u) << "a changed count is a live sensor again";
  EXPECT_EQ(r.wrench[0], 11.0);
  // Without the option (the default) nothing is refused for repeating.
  FtSensorDriver plain;
  board::UdpDatagram link2;
  ASSERT_EQ(plain.open(link2, "127.0.0.1", sensor.port(), 1.0, 1.0, 1000.0), FtResult::kOk);
  for (int i = 0; i < 300; ++i) sensor.send_record(plain.local_port(), 1000u + static_cast<std::uint32_t>(i), 7);
  EXPECT_EQ(plain.poll(0.0).samples, 256u);  // one poll reads at most kMaxDatagramsPerPoll
  EXPECT_EQ(plain.counters().rejected_frozen, 0u);
}

TEST(FtSensorDriver, FollowsASensorThatRestartsItsCount) {
  RawSensor sensor;
  board::UdpDatagram link;
  FtSensorDriver d;
  ASSERT_EQ(d.open(link, "127.0.0.1", sensor.port(), 1.0, 1.0, 1000.0), FtResult::kOk);
  const std::uint16_t to = d.local_port();
  // Far behind the last record: a restarted count, followed rather than discarded forever.
  sensor.send_record(to, 100000u, 30);
  sensor.send_record(to, 100001u, 30);
  sensor.send_record(to, 5u, 40);
  sensor.send_record(to, 6u, 60);
  const FtReading r = d.poll(0.0);
  EXPECT_EQ(d.counters().resyncs, 1u);
  EXPECT_EQ(d.counters().lost, 0u);
  EXPECT_EQ(r.samples, 4u);
  EXPECT_EQ(r.last_sequence, 6u);
  EXPECT_DOUBLE_EQ(r.wrench[0], 40.0);  // (30 + 30 + 40 + 60) / 4
}

TEST(FtSensorDriver, IgnoresDatagramsFromOtherSenders) {
  RawSensor sensor;
  RawSensor stranger;
  board::UdpDatagram link;
  FtSensorDriver d;
  ASSERT_EQ(d.open(link, "127.0.0.1", sensor.port(), 1.0, 1.0, 1000.0), FtResult::kOk);
  stranger.send_record(d.local_port(), 1u, 666);  // the connected socket never sees it
  sensor.send_record(d.local_port(), 1u, 7);
  const FtReading r = d.poll(0.0);
  EXPECT_EQ(r.samples, 1u);
  EXPECT_EQ(r.wrench[0], 7.0);
  EXPECT_EQ(d.counters().datagrams, 1u);
}

TEST(FtSensorDriver, ZeroAllocationsInPoll) {
  Rig rig;
  rig.server.set_wrench_source([](double t) -> Vec6 { return test_wrench() * (1.0 + t); });
  rig.start();
  for (int c = 1; c <= 10; ++c) rig.cycle(cycle_time(c));  // warm up

  rig.server.set_drop_probability(0.1);
  long allocations = 0;
  std::uint32_t samples = 0;
  for (int c = 11; c <= 300; ++c) {
    if (c % 50 == 0) rig.server.corrupt_next(sim::FtCorruption::kTruncated);
    if (c == 200) rig.server.halt();  // exercise the stale path too
    if (c == 205) rig.server.resume();
    rig.server.pump(cycle_time(c));  // the simulated sensor may allocate; not measured
    test::AllocCounter counter;
    const FtReading r = rig.driver.poll(cycle_time(c));
    if (c == 120) (void)rig.driver.request_bias(c % 2 == 0);
    allocations += counter.count();
    counter.disarm();
    samples += r.samples;
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(samples, 1000u);
  EXPECT_GT(rig.driver.counters().stale_polls, 0u);
  EXPECT_GT(rig.driver.counters().rejected_size, 0u);
}

}  // namespace
}  // namespace coweld::fw
