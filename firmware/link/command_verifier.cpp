#include "firmware/link/command_verifier.hpp"

#include "common/link/link_protocol.hpp"

#include <coweld_lcm/command_t.hpp>

#include <cstring>

namespace coweld::fw {

const char* to_string(CommandVerdict v) noexcept {
  switch (v) {
    case CommandVerdict::kAccepted: return "accepted";
    case CommandVerdict::kUnverified: return "unverified (stop/estop obeyed)";
    case CommandVerdict::kUnsigned: return "unsigned";
    case CommandVerdict::kForged: return "forged";
    case CommandVerdict::kReplayed: return "replayed";
    case CommandVerdict::kBadKind: return "bad kind";
  }
  return "?";
}

CommandView to_command_view(const coweld_lcm::command_t& m) noexcept {
  CommandView c;
  c.cell = link::CellId::from_wire(m.cell_id);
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
  if (c.kind < 0 || c.kind > static_cast<std::int8_t>(CommandKind::kEstop)) {
    ++counters_.truncated;  // not a message this build understands
    return r;
  }
  const auto kind = static_cast<CommandKind>(c.kind);
  r.command.kind = kind;
  r.command.id = static_cast<std::uint32_t>(c.sequence);
  const bool always = kind == CommandKind::kStop || kind == CommandKind::kEstop;
  const auto refuse = [&](CommandVerdict v) {
    r.verdict = always ? CommandVerdict::kUnverified : v;
    return r;
  };
  if (!c.is_signed) {
    ++counters_.unsigned_messages;
    return refuse(CommandVerdict::kUnsigned);
  }
  const link::CommandMessage m =
      link::command_message(c.cell, static_cast<std::uint8_t>(c.kind), c.sequence, c.upload_id);
  if (!verify(m, c.signature, key_)) {
    ++counters_.forged;
    return refuse(CommandVerdict::kForged);
  }
  if (!guard_->accept(c.sequence)) {
    ++counters_.replayed;
    return refuse(CommandVerdict::kReplayed);
  }
  if (kind == CommandKind::kLoad && c.upload_id == 0) return r;  // bad_kind
  r.verdict = CommandVerdict::kAccepted;
  return r;
}

}  // namespace coweld::fw
