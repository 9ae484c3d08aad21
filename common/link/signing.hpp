#pragma once
// Ed25519 signatures (libsodium) for jobs and commands (stop/E-stop need none): the host signs with
// its secret key, the controller verifies with the host's public key, installed when the board
// is flashed, and a ReplayGuard refuses any sequence number it has seen the like of before.
//
// Key files are one line of lowercase hex: 64 characters (32-byte public key) or 128 (the
// 64-byte libsodium secret key: seed then public key). The secret file is written mode 0600
// and refused on reading when group or others may read it (as ssh does).
//
// Host side (key generation, files, hex) may throw std::runtime_error naming the file.
// sign, verify, job_digest and ReplayGuard are noexcept and allocation-free: the controller's
// comms thread uses them on every message.

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace coweld {

inline constexpr std::size_t kPublicKeySize = 32;
inline constexpr std::size_t kSecretKeySize = 64;
inline constexpr std::size_t kSignatureSize = 64;
inline constexpr std::size_t kDigestSize = 32;  // BLAKE2b-256

using PublicKey = std::array<std::uint8_t, kPublicKeySize>;
using SecretKey = std::array<std::uint8_t, kSecretKeySize>;
using Signature = std::array<std::uint8_t, kSignatureSize>;
using Digest = std::array<std::uint8_t, kDigestSize>;

struct KeyPair {
  PublicKey public_key{};
  SecretKey secret_key{};
};

/// Initialises libsodium (idempotent, thread-safe). Throws std::runtime_error if it cannot.
/// Every function below calls it; call it once at start-up so that no later call has to.
void init_sodium();

/// A fresh key pair from the system's random source.
KeyPair generate_key_pair();

/// The public half of a secret key (libsodium keeps it in the secret key's last 32 bytes).
PublicKey public_key_of(const SecretKey& secret) noexcept;

/// Detached Ed25519 signature of `message`.
Signature sign(std::span<const std::uint8_t> message, const SecretKey& secret) noexcept;

/// True if `signature` is `public_key`'s signature of `message`.
[[nodiscard]] bool verify(std::span<const std::uint8_t> message, const Signature& signature,
                          const PublicKey& public_key) noexcept;

/// BLAKE2b-256 of `bytes` (what a job commit signs instead of the whole file).
Digest job_digest(std::span<const std::uint8_t> bytes) noexcept;

/// Random 64-bit value from the system's random source (upload ids).
std::uint64_t random_u64();

// Hex ------------------------------------------------------------------------------------

std::string to_hex(std::span<const std::uint8_t> bytes);

/// Parses exactly out.size() bytes of hex (either case) from `text`. False on a wrong length
/// or a non-hex character; `out` is then unspecified.
[[nodiscard]] bool from_hex(std::string_view text, std::span<std::uint8_t> out) noexcept;

/// As from_hex, throws std::runtime_error("<what>: ...") on failure.
PublicKey parse_public_key(std::string_view hex, std::string_view what = "public key");

// Key files ------------------------------------------------------------------------------

/// Writes the key as one hex line. The secret key file is created mode 0600 (an existing
/// file is replaced, also 0600). Throws naming the path.
void write_public_key_file(const std::filesystem::path& path, const PublicKey& key);
void write_secret_key_file(const std::filesystem::path& path, const SecretKey& key);

/// The bytes of a key written as hex: exactly 2 * expected_bytes hex digits (either case),
/// white space at either end ignored. Throws std::runtime_error saying what is wrong, without a
/// file name ("expected 64 hex characters (a 32-byte key), found 62 characters", "character 63
/// ('z') is not a hex digit").
std::vector<std::uint8_t> parse_key_hex(std::string_view text, std::size_t expected_bytes);

/// The one reader of key files, the host's and the controller's (firmware/app/fw_config.cpp):
/// the file as the project's writers make it (write_*_key_file, `coweld key gen`; tools/flash
/// copies it unchanged), one line of hex, parsed by parse_key_hex. Raw binary keys are not
/// accepted: nothing here writes them. Throws std::runtime_error
/// "key file '<path>': <what is wrong>" (cannot open, wrong length, not hex).
std::vector<std::uint8_t> read_key_file(const std::filesystem::path& path, std::size_t expected_bytes);

/// Reads a key file (read_key_file). The secret key file must not be readable by group or
/// others, and its public half must be consistent.
PublicKey read_public_key_file(const std::filesystem::path& path);
SecretKey read_secret_key_file(const std::filesystem::path& path);

// Replay guard ---------------------------------------------------------------------------

/// Accepts a sequence number only if it is greater than the last one it accepted. One guard
/// per key: commits and commands share the host's sequence.
class ReplayGuard {
 public:
  /// `last`: the last sequence number accepted before (0: none; the host starts at 1).
  explicit ReplayGuard(std::uint64_t last = 0) noexcept : last_(last) {}

  /// True (and remembered) if seq > last(); otherwise false and counted.
  [[nodiscard]] bool accept(std::uint64_t seq) noexcept {
    if (seq <= last_) {
      ++rejected_;
      return false;
    }
    last_ = seq;
    return true;
  }
  [[nodiscard]] bool would_accept(std::uint64_t seq) const noexcept { return seq > last_; }
  [[nodiscard]] std::uint64_t last() const noexcept { return last_; }
  [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_; }

 private:
  std::uint64_t last_ = 0;
  std::uint64_t rejected_ = 0;
};

}  // namespace coweld
