#pragma once
// The firmware's CAN port. The interface itself (CanBus, CanStatus, CanFrame) is declared in
// common/can_bus.hpp so that the board ports can implement it without including firmware
// code; the firmware includes this header. Implementations:
//   firmware/inproc_can_bus.hpp  in-process bus (simulation, tests)
//   firmware/udp_can_bus.hpp     CAN over UDP in cannelloni's format
//   board/linux/socketcan_bus.hpp SocketCAN (real interfaces, vcan)

#include "common/can_bus.hpp"  // IWYU pragma: export
#include "common/can_frame.hpp"  // IWYU pragma: export
