#pragma once
// The CAN port: what the CANopen master needs from a bus, and what every bus implementation
// (in-process, UDP/cannelloni, SocketCAN) and the simulated drives' end of a bus provide.
// Part of the board port (board/port.hpp): the board implements it, the firmware's CANopen
// master and CiA 401 driver use it. Namespace coweld, like CanFrame
// (common/fieldbus/can_frame.hpp): the bus types are vocabulary every layer speaks.
//
// Real-time contract: send and receive are noexcept, never block, never allocate. A full
// transmit queue is kFull (the frame is not sent), an empty receive queue is kEmpty.

#include "common/fieldbus/can_frame.hpp"

#include <cstdint>

namespace coweld {

enum class CanStatus : std::uint8_t {
  kOk,
  kEmpty,        // receive: nothing pending
  kFull,         // send: queue / socket buffer full, frame not sent
  kInvalid,      // frame not sendable (id > 0x7FF, dlc > 8, error flag), or bad argument
  kNotOpen,      // bus not opened
  kIoError,      // the OS reported an error (see the implementation's last_errno())
  kUnsupported,  // the OS lacks the facility (e.g. no AF_CAN in this kernel)
};
const char* to_string(CanStatus s) noexcept;

class CanBus {
 public:
  virtual ~CanBus() = default;
  /// Queue one frame for transmission; never waits.
  virtual CanStatus send(const CanFrame& frame) noexcept = 0;
  /// Take the oldest received frame into `out`; kEmpty (out untouched) when none is pending.
  virtual CanStatus receive(CanFrame& out) noexcept = 0;

 protected:
  CanBus() = default;
  CanBus(const CanBus&) = default;
  CanBus& operator=(const CanBus&) = default;
};

}  // namespace coweld
