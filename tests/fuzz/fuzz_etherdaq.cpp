// fuzz_etherdaq: EtherDAQ F/T datagrams (common/fieldbus/etherdaq_protocol.hpp) and the RT
// driver that reads them (firmware/fieldbus/ft_sensor_driver.hpp), fed through an in-process
// datagram pipe. The input is read as polls: a count byte, then that many datagrams, each a
// kind byte and either a record built from the input's fields (status 0 mostly, so that range,
// sequence and averaging code runs) or raw bytes of any length up to 64. Invariants:
//   - a decoded record or request encodes back to exactly its bytes (the counts round-trip);
//   - counts -> wrench -> counts is the identity at the driver's default scales;
//   - a Fresh reading averages at least one sample, no more than the poll received, and is
//     finite and inside the configured range (what lies outside is rejected, never averaged);
//   - the totals only grow, and no more records are accepted than arrived.
#include "board/sim/inproc_datagram.hpp"
#include "common/fieldbus/etherdaq_protocol.hpp"
#include "firmware/fieldbus/ft_sensor_driver.hpp"

#include "tests/fuzz/byte_reader.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_etherdaq: invariant broken: %s\n", what);
  std::abort();
}

constexpr double kMaxForce = 400.0;
constexpr double kMaxTorque = 40.0;

using Reader = coweld::fuzz::ByteReader;

void check_codec(std::span<const std::uint8_t> bytes) {
  namespace ed = coweld::etherdaq;
  ed::Record r;
  if (ed::decode(bytes, r) == ed::DecodeStatus::kOk) {
    std::array<std::uint8_t, ed::kRecordSize> out{};
    ed::encode(r, out);
    if (bytes.size() != out.size() || std::memcmp(out.data(), bytes.data(), out.size()) != 0)
      broken("a decoded record does not encode to its bytes");
    const auto counts = ed::to_counts(ed::to_wrench(r.counts, ed::kDefaultCountsPerForce, ed::kDefaultCountsPerTorque),
                                      ed::kDefaultCountsPerForce, ed::kDefaultCountsPerTorque);
    if (counts != r.counts) broken("counts -> wrench -> counts is not the identity");
  }
  ed::Request q;
  if (ed::decode(bytes, q) == ed::DecodeStatus::kOk) {
    std::array<std::uint8_t, ed::kRequestSize> out{};
    ed::encode(q, out);
    if (bytes.size() != out.size() || std::memcmp(out.data(), bytes.data(), out.size()) != 0)
      broken("a decoded request does not encode to its bytes");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  namespace ed = coweld::etherdaq;
  check_codec({data, size});
  sim::InprocDatagramPipe pipe;
  if (pipe.b().open("127.0.0.1", ed::kSensorPort) != board::DatagramStatus::kOk) broken("sensor end open");
  fw::FtSensorDriver driver;
  fw::FtDriverOptions options;
  options.max_force = kMaxForce;
  options.max_torque = kMaxTorque;
  if (driver.open(pipe.a(), "127.0.0.1", ed::kSensorPort, ed::kDefaultCountsPerForce, ed::kDefaultCountsPerTorque,
                  1000.0, options) != fw::FtResult::kOk)
    broken("driver open");
  if (driver.start() != fw::FtResult::kOk) broken("driver start");
  Reader in{data, size};
  double now = 0;
  std::uint64_t sent = 0;
  fw::FtCounters before = driver.counters();
  for (int poll = 0; poll < 200 && !in.empty(); ++poll) {
    const int count = in.u8() % 8;
    std::uint32_t this_poll = 0;
    for (int d = 0; d < count; ++d) {
      std::array<std::uint8_t, 64> buf{};
      std::size_t len = 0;
      const std::uint8_t kind = in.u8();
      if (kind % 4 != 3) {
        ed::Record r;
        r.hs_sequence = kind % 4 == 0 ? in.u32() : static_cast<std::uint32_t>(driver.last().last_sequence + 1 + in.u8() % 3);
        r.ft_sequence = in.u32();
        r.status = (in.u8() % 8 == 0) ? in.u32() : 0;
        for (auto& c : r.counts) c = static_cast<std::int32_t>(in.u32()) >> (in.u8() % 24);
        ed::encode(r, std::span<std::uint8_t, ed::kRecordSize>(buf.data(), ed::kRecordSize));
        len = ed::kRecordSize;
      } else {
        len = in.u8() % 65;
        for (std::size_t i = 0; i < len; ++i) buf[i] = in.u8();
      }
      if (pipe.b().send({buf.data(), len}) == board::DatagramStatus::kOk) {
        ++sent;
        ++this_poll;
      }
    }
    now += 1e-3 * (1 + in.u8() % 8);
    const fw::FtReading r = driver.poll(now);
    if (r.status == fw::FtStatus::kFresh) {
      if (r.samples == 0 || r.samples > this_poll) broken("a Fresh reading averages no sample, or more than arrived");
      for (int i = 0; i < 6; ++i) {
        if (!std::isfinite(r.wrench(i))) broken("a Fresh wrench is not finite");
        if (std::abs(r.wrench(i)) > (i < 3 ? kMaxForce : kMaxTorque) * (1 + 1e-9))
          broken("a Fresh wrench lies outside the configured range");
      }
    }
    const fw::FtCounters& c = driver.counters();
    if (c.datagrams < before.datagrams || c.accepted < before.accepted || c.lost < before.lost)
      broken("a total went down");
    if (c.accepted > sent || c.datagrams > sent) broken("more records accepted than arrived");
    before = c;
  }
  // The sensor end sees only well-formed requests from the driver.
  std::array<std::uint8_t, 64> buf{};
  std::size_t n = 0;
  while (pipe.b().receive(buf, n) == board::DatagramStatus::kOk) {
    ed::Request q;
    if (ed::decode({buf.data(), n}, q) != ed::DecodeStatus::kOk) broken("the driver sent a malformed request");
  }
  return 0;
}
