#pragma once
// A CAN controller's state as its error frames report it (ISO 11898 fault confinement, with
// SocketCAN's "restarted" after restart-ms brought a bus-off controller back). The firmware's
// master tracks it per bus; the status message carries it to the host.

#include <cstdint>

namespace coweld {

enum class CanBusState : std::uint8_t { kErrorActive, kErrorWarning, kErrorPassive, kBusOff, kRestarted };

constexpr const char* to_string(CanBusState s) noexcept {
  switch (s) {
    case CanBusState::kErrorActive: return "error active";
    case CanBusState::kErrorWarning: return "error warning";
    case CanBusState::kErrorPassive: return "error passive";
    case CanBusState::kBusOff: return "bus off";
    case CanBusState::kRestarted: return "restarted";
  }
  return "unknown";
}

}  // namespace coweld
