#pragma once
// Host: sends controller commands (command_t on COWELD_COMMAND), signed with the host key.
// Fire and forget: the controller's answer shows in status_t (last_command_id = low 32 bits
// of the sequence number, last_command, last_result).

#include "common/link/cell_id.hpp"
#include "common/link/signing.hpp"
#include "common/link/controller_api.hpp"

#include <cstdint>
#include <optional>

namespace lcm {
class LCM;
}  // namespace lcm

namespace coweld::link {

class CommandSender {
 public:
  /// `key` std::nullopt: commands go out unsigned (the controller obeys only stop and estop).
  /// Commands for the cell `cell` (carried and signed; only that cell's controller obeys).
  CommandSender(lcm::LCM& lcm, const CellId& cell, std::optional<SecretKey> key);

  /// `upload_id`: for load, the accepted upload (UploadResult::upload_id); 0 otherwise.
  /// Throws std::runtime_error if LCM cannot publish.
  void send(CommandKind kind, std::uint64_t sequence, std::uint64_t upload_id = 0);

 private:
  lcm::LCM* lcm_;
  CellId cell_;
  std::optional<SecretKey> key_;
};

}  // namespace coweld::link
