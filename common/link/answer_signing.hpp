#pragma once
// The controller's answers (job_ack_t, status_t, telemetry_t) are signed with the controller's
// own Ed25519 key, so that nobody else on the link can answer for it: the host pins the
// controller's public key (`coweld ... --controller-key board.pub`) and ignores, and counts,
// every answer that does not verify.
//
// What is signed is the answer's LCM encoding itself. Each answer type ends with a
// `byte signature[64]` field, and LCM writes fields in order, so the encoded message is
// `prefix || signature`: the signature covers "coweld/answer/v1" || prefix (the 8-byte type
// fingerprint first, so an answer of one type is never taken for another). It is Ed25519ph
// (libsodium's multi-part crypto_sign_init/update/final), so the tag and the prefix need not
// be copied together. The host verifies the bytes before it decodes them.
//
// An ack is bound to the request it answers by request_digest(): BLAKE2b-256 of
// "coweld/request/v1" || the request's LCM bytes (a begin or a commit, signature included), as
// the host sent them and the controller received them.
//
// Pure functions: noexcept, allocation-free (the controller's comms thread calls them for every
// answer it publishes).

#include "common/link/signing.hpp"

#include <cstdint>
#include <span>
#include <string_view>

namespace coweld::link {

inline constexpr std::string_view kAnswerTag = "coweld/answer/v1";
inline constexpr std::string_view kRequestTag = "coweld/request/v1";

/// The shortest encoded answer: an LCM fingerprint and the trailing signature.
inline constexpr std::size_t kMinAnswerSize = 8 + kSignatureSize;

/// Signs an encoded answer in place: its last kSignatureSize bytes (the message's trailing
/// `signature` field, any content) become the signature over kAnswerTag and the bytes before
/// them. False (nothing written) when `encoded` is shorter than kMinAnswerSize.
bool sign_answer(std::span<std::uint8_t> encoded, const SecretKey& key) noexcept;

/// True when the last kSignatureSize bytes of `encoded` are `key`'s signature (sign_answer)
/// of the rest. False for anything shorter than kMinAnswerSize.
[[nodiscard]] bool verify_answer(std::span<const std::uint8_t> encoded, const PublicKey& key) noexcept;

/// BLAKE2b-256 of kRequestTag and `encoded` (the request's LCM bytes): job_ack_t.request_digest.
Digest request_digest(std::span<const std::uint8_t> encoded) noexcept;

}  // namespace coweld::link
