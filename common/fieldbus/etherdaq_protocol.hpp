#pragma once
// OptoForce / OnRobot HEX "EtherDAQ" high-speed UDP streaming protocol: the wire format that
// the wrist F/T driver (firmware/fieldbus/ft_sensor_driver) and the simulated sensor
// (board/sim/sim_ft_server) both speak, so neither can drift from the other.
//
// Source. OptoForce's public EtherDAQ UDP example (C, BSD licence, 2016) and the etherdaq ROS
// drivers derived from it describe the format; it is the ATI Net F/T "RDT" layout on the same
// port with OptoForce's command codes. There is no vendor specification beyond that sample
// code, so what it leaves open is marked "assumed" below.
//
// Transport: UDP, sensor port 49152. All fields are big-endian (network order).
//
// Request, host -> sensor, 8 bytes:
//   [0..1] uint16 header  = 0x1234
//   [2..3] uint16 command (Command below)
//   [4..7] uint32 data    (meaning depends on the command)
//   Stop            0x0000  data unused (0)
//   StartStreaming  0x0002  data = number of records to send, 0 = until stopped
//   Bias            0x0042  data = 0xFF bias on (zero at the present load), 0x00 bias off
//   SetFilter       0x0081  data = 0 none, 1 500 Hz, 2 150 Hz, 3 50 Hz, 4 15 Hz, 5 5 Hz, 6 1.5 Hz
//   SetSpeed        0x0082  data = sample period in ms (rate = 1000 / data Hz; 1 = 1 kHz)
//   The sensor sends no acknowledgement; a lost request is noticed only by its effect.
//
// Record, sensor -> host, 36 bytes (one sample per datagram):
//   [0..3]   uint32 hs_sequence  increments by one per record sent; a gap = lost records
//   [4..7]   uint32 ft_sequence  the sensor's internal sample counter
//   [8..11]  uint32 status       0 = healthy; any other value is a sensor fault (assumed:
//                                the sample code only latches non-zero values as errors)
//   [12..35] int32  Fx Fy Fz Tx Ty Tz in counts
//   Force [N] = counts / counts_per_force, torque [N m] = counts / counts_per_torque. The
//   sensor publishes both in its calibration page (netftcalapi.xml: calcpf, calcpt); the
//   sample code's defaults are 10000 counts/N and 100000 counts/(N m).
//
// Everything here is noexcept and allocation-free (RT-safe).

#include "common/math/se3.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::etherdaq {

inline constexpr std::uint16_t kSensorPort = 49152;
inline constexpr std::uint16_t kRequestHeader = 0x1234;
inline constexpr std::size_t kRequestSize = 8;
inline constexpr std::size_t kRecordSize = 36;

inline constexpr double kDefaultCountsPerForce = 10000.0;    // counts per N
inline constexpr double kDefaultCountsPerTorque = 100000.0;  // counts per N m

inline constexpr std::uint32_t kInfiniteSamples = 0;
inline constexpr std::uint32_t kBiasOn = 0xFF;
inline constexpr std::uint32_t kBiasOff = 0x00;
inline constexpr double kMaxRateHz = 1000.0;  // SetSpeed's unit is 1 ms

enum class Command : std::uint16_t {
  kStop = 0x0000,
  kStartStreaming = 0x0002,
  kBias = 0x0042,
  kSetFilter = 0x0081,
  kSetSpeed = 0x0082,
};

/// Low-pass filter setting of SetFilter (the sensor's own digital filter, cut-off frequency).
enum class Filter : std::uint32_t {
  kNone = 0,
  kHz500 = 1,
  kHz150 = 2,
  kHz50 = 3,
  kHz15 = 4,
  kHz5 = 5,
  kHz1_5 = 6,
};
inline constexpr std::uint32_t kMaxFilter = 6;

struct Request {
  Command command = Command::kStop;
  std::uint32_t data = 0;
  friend bool operator==(const Request&, const Request&) = default;
};

struct Record {
  std::uint32_t hs_sequence = 0;
  std::uint32_t ft_sequence = 0;
  std::uint32_t status = 0;
  std::array<std::int32_t, 6> counts{};  // Fx Fy Fz Tx Ty Tz
  friend bool operator==(const Record&, const Record&) = default;
};

enum class DecodeStatus : std::uint8_t {
  kOk,
  kWrongSize,       // datagram is not exactly kRequestSize / kRecordSize bytes
  kBadHeader,       // request header is not 0x1234
  kUnknownCommand,  // request command is none of Command
};
const char* to_string(DecodeStatus s) noexcept;

// ---- byte order ----------------------------------------------------------------------------
inline std::uint16_t load_be16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>((static_cast<unsigned>(p[0]) << 8) | p[1]);
}
inline std::uint32_t load_be32(const std::uint8_t* p) noexcept {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}
inline void store_be16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
inline void store_be32(std::uint8_t* p, std::uint32_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}

// ---- requests ------------------------------------------------------------------------------
void encode(const Request& r, std::span<std::uint8_t, kRequestSize> out) noexcept;
DecodeStatus decode(std::span<const std::uint8_t> bytes, Request& out) noexcept;

Request stop_request() noexcept;
Request start_request(std::uint32_t samples = kInfiniteSamples) noexcept;
Request bias_request(bool on) noexcept;
Request filter_request(Filter f) noexcept;
/// SetSpeed for a rate in Hz: period rounded to whole ms, at least 1 (so at most 1 kHz).
Request speed_request(double rate_hz) noexcept;

/// SetSpeed's data for a rate: round(1000 / rate_hz) clamped to >= 1; 0 for a rate <= 0.
std::uint32_t speed_data(double rate_hz) noexcept;
/// Rate in Hz that SetSpeed data selects (1000 / data); 0 for data 0 (invalid).
double rate_from_speed_data(std::uint32_t data) noexcept;

// ---- records -------------------------------------------------------------------------------
void encode(const Record& r, std::span<std::uint8_t, kRecordSize> out) noexcept;
DecodeStatus decode(std::span<const std::uint8_t> bytes, Record& out) noexcept;

/// Wrench [N, N m] from counts (no rounding: exact division).
Vec6 to_wrench(const std::array<std::int32_t, 6>& counts, double counts_per_force,
               double counts_per_torque) noexcept;
/// Counts for a wrench, rounded to nearest and saturated to the int32 range (NaN -> 0).
std::array<std::int32_t, 6> to_counts(const Vec6& wrench, double counts_per_force,
                                      double counts_per_torque) noexcept;

}  // namespace coweld::etherdaq
