#pragma once
// The controller's signature on its answers (common/link/answer_signing.hpp): stamps an ack,
// status or telemetry message with this start's boot id, the next answer number and the wall
// clock, encodes it and signs the encoding with the controller's secret key. The link server
// publishes the signed bytes as they are.
//
// Comms thread only (never the RT cycle): signing is an Ed25519ph signature, tens of
// microseconds. Encoding reuses one buffer, so it allocates only while the largest message
// seen so far grows. Not thread-safe.

#include "common/link/answer_signing.hpp"
#include "common/link/signing.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace coweld::fw {

class AnswerSigner {
 public:
  /// `boot_id`: random, fresh at every start of the controller (answer numbers restart at 1).
  AnswerSigner(const SecretKey& key, std::uint64_t boot_id) noexcept;
  ~AnswerSigner();
  AnswerSigner(const AnswerSigner&) = delete;
  AnswerSigner& operator=(const AnswerSigner&) = delete;

  /// Stamps `m` (boot_id, answer_sequence, unix_time_ns), encodes and signs it; the signed bytes,
  /// valid until the next seal(). Empty when the message cannot be encoded.
  template <class M>
  std::span<const std::uint8_t> seal(M& m) {
    m.boot_id = static_cast<std::int64_t>(boot_id_);
    m.answer_sequence = static_cast<std::int64_t>(++sequence_);
    m.unix_time_ns = wall_clock_ns();
    const int n = m.getEncodedSize();
    if (n <= 0) return {};
    buffer_.resize(static_cast<std::size_t>(n));
    if (m.encode(buffer_.data(), 0, n) != n) return {};
    if (!sign(buffer_)) return {};
    return buffer_;
  }

  [[nodiscard]] std::uint64_t boot_id() const noexcept { return boot_id_; }
  /// Answers signed so far (the last answer_sequence).
  [[nodiscard]] std::uint64_t signed_answers() const noexcept { return sequence_; }
  /// Wall time spent in the signature itself, over every answer (s).
  [[nodiscard]] double sign_seconds() const noexcept { return sign_seconds_; }
  /// The public half of the key (what the host must pin).
  [[nodiscard]] PublicKey public_key() const noexcept { return public_key_of(key_); }

 private:
  bool sign(std::span<std::uint8_t> encoded) noexcept;
  static std::int64_t wall_clock_ns() noexcept;

  SecretKey key_{};
  std::uint64_t boot_id_ = 0;
  std::uint64_t sequence_ = 0;
  double sign_seconds_ = 0.0;
  std::vector<std::uint8_t> buffer_;
};

}  // namespace coweld::fw
