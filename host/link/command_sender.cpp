#include "host/link/command_sender.hpp"

#include "common/link/link_protocol.hpp"
#include "host/link/signed_messages.hpp"

#include <lcm/lcm-cpp.hpp>

#include <stdexcept>
#include <string>

namespace coweld::link {

CommandSender::CommandSender(lcm::LCM& lcm, const CellId& cell, std::optional<SecretKey> key)
    : lcm_(&lcm), cell_(cell), key_(key) {
  if (cell_.empty()) throw std::invalid_argument("command: no cell id");
  if (!lcm_->good()) throw std::runtime_error("command: the LCM instance is not usable");
}

void CommandSender::send(CommandKind kind, std::uint64_t sequence, std::uint64_t upload_id) {
  const coweld_lcm::command_t m =
      make_command(cell_, kind, sequence, upload_id, key_ ? &*key_ : nullptr);
  if (lcm_->publish(kCommandChannel, &m) != 0)
    throw std::runtime_error(std::string("command ") + coweld::to_string(kind) +
                             ": LCM publish failed");
}

}  // namespace coweld::link
