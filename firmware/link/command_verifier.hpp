#pragma once
// Checks a command_t from the host before the comms thread turns it into a Command for the RT
// thread (controller_api.hpp): the Ed25519 signature with the host key and the sequence number
// against the replay guard (shared with the job receiver: one host sequence). Stop and E-stop
// are obeyed even unsigned, forged or replayed, by design (stopping must never
// depend on a key); such commands are still counted, and a genuine one advances the guard.
//
// noexcept and allocation-free (comms thread). Not thread-safe.

#include "common/link/cell_id.hpp"
#include "common/link/signing.hpp"
#include "common/link/controller_api.hpp"
#include "firmware/link/link_counters.hpp"

#include <cstdint>

namespace coweld_lcm {
class command_t;
}  // namespace coweld_lcm

namespace coweld::fw {

enum class CommandVerdict : std::uint8_t {
  kAccepted,    // signed, verified, fresh
  kUnverified,  // stop / estop without a valid fresh signature: obeyed anyway
  kUnsigned,   // refused: no signature
  kForged,      // refused: the signature does not verify
  kReplayed,    // refused: sequence not above the last accepted
  kBadKind,    // refused: not a command kind (or a load without upload_id)
};
const char* to_string(CommandVerdict v) noexcept;

struct CommandCheck {
  CommandVerdict verdict = CommandVerdict::kBadKind;
  Command command{};            // kind, id = low 32 bits of the sequence; job_slot left 0
  std::uint64_t sequence = 0;   // as sent
  std::uint64_t upload_id = 0;  // load: the accepted upload to load (the caller maps it to a slot)

  /// True if the controller should act on it.
  [[nodiscard]] bool obey() const noexcept {
    return verdict == CommandVerdict::kAccepted || verdict == CommandVerdict::kUnverified;
  }
};

/// A command_t's fields.
struct CommandView {
  link::CellId cell;  // checked against the controller's by the link server, signed
  std::int8_t kind = 0;  // command_t KIND value
  std::uint64_t sequence = 0;
  std::uint64_t upload_id = 0;
  bool is_signed = false;
  Signature signature{};
};
CommandView to_command_view(const coweld_lcm::command_t& m) noexcept;

class CommandVerifier {
 public:
  /// `guard` is shared with the job receiver and must outlive the verifier.
  CommandVerifier(const PublicKey& host_key, ReplayGuard& guard) noexcept
      : key_(host_key), guard_(&guard) {}

  CommandCheck check(const CommandView& c) noexcept;

  [[nodiscard]] const LinkCounters& counters() const noexcept { return counters_; }

 private:
  PublicKey key_{};
  ReplayGuard* guard_ = nullptr;
  LinkCounters counters_;
};

}  // namespace coweld::fw
