#pragma once
// ControllerStatus and TelemetrySample (controller_api.hpp) as the LCM messages the comms
// thread publishes (common/lcm/status_t.lcm, telemetry_t.lcm). Comms thread only: filling a
// message allocates only while its strings and arrays grow, so reuse one message object. The
// answer stamp and signature are the AnswerSigner's (answer_signer.hpp), not filled here.

#include "common/link/controller_api.hpp"
#include "firmware/link/link_counters.hpp"

#include <cstdint>

namespace coweld_lcm {
class status_t;
class telemetry_t;
}  // namespace coweld_lcm

namespace coweld::fw {

/// Fault text from format_fault(), state name from to_string(State).
void to_lcm(const ControllerStatus& s, const LinkCounters& link, coweld_lcm::status_t& out);

/// Robot rows: s.robot_count (clamped to kTelemetryRobots).
void to_lcm(const TelemetrySample& s, std::int32_t decimation, coweld_lcm::telemetry_t& out);

}  // namespace coweld::fw
