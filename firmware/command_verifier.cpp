#include "firmware/command_verifier.hpp"

#include "common/link_protocol.hpp"

#include <coweld_lcm/command_t.hpp>

#include <cstring>

namespace coweld::fw {

const char* to_string(CommandVerdict v) noexcept {
  switch (v) {
    case CommandVerdict::accepted: return "accepted";
    case CommandVerdict::unverified: return "unverified (stop/estop obeyed)";
    case CommandVerdict::unsigned_: return "unsigned";
    case CommandVerdict::forged: return "forged";
    case CommandVerdict::replayed: return "replayed";
    case CommandVerdict::bad_kind: return "bad kind";
  }
  return "?";
}

CommandView to_command_view(const coweld_lcm::command_t& m) noexcept {
  CommandView c;
  c.kind = m.kind;
  c.sequence = static_cast<std::uint64_t>(m.sequence);
  c.upload_id = static_cast<std::uint64_t>(m.upload_id);
  c.is_signed = m.is_signed;
  std::memcpy(c.signature.data(), m.signature, c.signature.size());
  return c;
}

CommandCheck CommandVerifier::check(const CommandView& c) noexcept {
  CommandCheck r;
  r.sequence = c.sequence;
  r.upload_id = c.upload_id;
  if (c.kind < 0 || c.kind > static_cast<std::int8_t>(CommandKind::estop)) {
    ++counters_.truncated;  // not a message this build understands
    return r;
  }
  const auto kind = static_cast<CommandKind>(c.kind);
  r.command.kind = kind;
  r.command.id = static_cast<std::uint32_t>(c.sequence);
  const bool always = kind == CommandKind::stop || kind == CommandKind::estop;
  const auto refuse = [&](CommandVerdict v) {
    r.verdict = always ? CommandVerdict::unverified : v;
    return r;
  };
  if (!c.is_signed) {
    ++counters_.unsigned_messages;
    return refuse(CommandVerdict::unsigned_);
  }
  const link::CommandMessage m =
      link::command_message(static_cast<std::uint8_t>(c.kind), c.sequence, c.upload_id);
  if (!verify(m, c.signature, key_)) {
    ++counters_.forged;
    return refuse(CommandVerdict::forged);
  }
  if (!guard_->accept(c.sequence)) {
    ++counters_.replayed;
    return refuse(CommandVerdict::replayed);
  }
  if (kind == CommandKind::load && c.upload_id == 0) return r;  // bad_kind
  r.verdict = CommandVerdict::accepted;
  return r;
}

}  // namespace coweld::fw
