#include "firmware/link/link_messages.hpp"

#include "firmware/safety/safety_supervisor.hpp"
#include "firmware/safety/state_machine.hpp"

#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>

#include <algorithm>
#include <array>
#include <vector>

namespace coweld::fw {

namespace {
template <class V>
void put_rows(const std::array<V, kTelemetryRobots>& src, int rows,
              std::vector<std::vector<double>>& dst) {
  dst.resize(static_cast<std::size_t>(rows));
  for (int i = 0; i < rows; ++i) {
    auto& row = dst[static_cast<std::size_t>(i)];
    row.resize(6);
    for (int a = 0; a < 6; ++a) row[static_cast<std::size_t>(a)] = src[static_cast<std::size_t>(i)][static_cast<std::size_t>(a)];
  }
}

void put6(const Values6& v, double (&dst)[6]) {
  for (int a = 0; a < 6; ++a) dst[a] = v[static_cast<std::size_t>(a)];
}

std::int64_t i64(std::uint64_t v) { return static_cast<std::int64_t>(v); }
}  // namespace

void to_lcm(const ControllerStatus& s, const LinkCounters& link, coweld_lcm::status_t& out) {
  out.cycle = i64(s.cycle);
  out.t = s.t;
  out.state = static_cast<std::int8_t>(s.state);
  out.state_name = to_string(s.state);
  out.fault_kind = static_cast<std::int8_t>(s.fault.kind);
  out.fault_robot = s.fault.robot;
  out.fault_axis = s.fault.axis;
  out.fault_sensor = s.fault.sensor;
  out.fault_measured = s.fault.measured;
  out.fault_limit = s.fault.limit;
  out.fault_cycle = i64(s.fault.cycle);
  if (s.fault.present()) {
    std::array<char, 256> text{};
    format_fault(s.fault, text.data(), text.size());
    out.fault_text = text.data();
  } else {
    out.fault_text.clear();
  }
  out.last_command_id = s.last_command_id;
  out.last_command = static_cast<std::int8_t>(s.last_command);
  out.last_result = static_cast<std::int8_t>(s.last_result);
  out.active_slot = s.active_slot == 0xFF ? std::int16_t{-1} : std::int16_t{s.active_slot};
  out.job_samples = i64(s.job_samples);
  out.job_time = s.job_time;
  out.job_duration = s.job_duration;
  out.overruns = i64(s.overruns);
  out.skipped_cycles = i64(s.skipped_cycles);
  out.latency_p50_ns = s.latency_p50_ns;
  out.latency_p99_ns = s.latency_p99_ns;
  out.latency_max_ns = s.latency_max_ns;
  out.compute_max_ns = s.compute_max_ns;
  out.telemetry_dropped = i64(s.telemetry_dropped);
  out.commands_refused = i64(s.commands_refused);
  out.ik_failures = i64(s.ik_failures);
  out.limit_clamps = i64(s.limit_clamps);
  out.bus_count = static_cast<std::int8_t>(s.bus_count);
  for (std::size_t i = 0; i < s.bus_state.size(); ++i) out.bus_state[i] = static_cast<std::int8_t>(s.bus_state[i]);
  out.bus_offs = i64(s.bus_offs);
  out.bus_errors = i64(s.bus_errors);
  out.link_unsigned = i64(link.unsigned_messages);
  out.link_forged = i64(link.forged);
  out.link_replayed = i64(link.replayed);
  out.link_truncated = i64(link.truncated);
  out.link_bad_chunks = i64(link.bad_chunks);
  out.link_foreign_chunks = i64(link.foreign_chunks);
  out.link_digest_mismatch = i64(link.digest_mismatch);
  out.link_foreign_cell = i64(link.foreign_cell);
  out.request_nonce = 0;  // the comms thread's, when it answers a status request
}

void to_lcm(const TelemetrySample& s, std::int32_t decimation, coweld_lcm::telemetry_t& out) {
  const int rows = std::min<int>(s.robot_count, kTelemetryRobots);
  out.cycle = i64(s.cycle);
  out.t = s.t;
  out.job_time = s.job_time;
  out.state = static_cast<std::int8_t>(s.state);
  out.decimation = decimation;
  out.robot_count = static_cast<std::int8_t>(rows);
  out.transfer_count = static_cast<std::int8_t>(s.transfer_count);
  put_rows(s.q, rows, out.q);
  put_rows(s.q_cmd, rows, out.q_cmd);
  out.following_error.assign(s.following_error.begin(), s.following_error.begin() + rows);
  out.following_ratio.assign(s.following_ratio.begin(), s.following_ratio.begin() + rows);
  put_rows(s.wrench, rows, out.wrench);
  put_rows(s.internal_error, rows, out.internal_error);
  put6(s.external_error, out.external_error);
  put6(s.object_offset, out.object_offset);
  out.closed_chain = s.closed_chain ? 1 : 0;
  out.arc = s.arc ? 1 : 0;
  out.latency_ns = s.latency_ns;
}

}  // namespace coweld::fw
