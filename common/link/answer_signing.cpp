#include "common/link/answer_signing.hpp"

#include <sodium.h>

namespace coweld::link {

namespace {
const unsigned char* tag_bytes(std::string_view tag) noexcept {
  return reinterpret_cast<const unsigned char*>(tag.data());
}
}  // namespace

bool sign_answer(std::span<std::uint8_t> encoded, const SecretKey& key) noexcept {
  if (encoded.size() < kMinAnswerSize) return false;
  const std::size_t body = encoded.size() - kSignatureSize;
  crypto_sign_state st;
  crypto_sign_init(&st);
  crypto_sign_update(&st, tag_bytes(kAnswerTag), kAnswerTag.size());
  crypto_sign_update(&st, encoded.data(), body);
  crypto_sign_final_create(&st, encoded.data() + body, nullptr, key.data());
  return true;
}

bool verify_answer(std::span<const std::uint8_t> encoded, const PublicKey& key) noexcept {
  if (encoded.size() < kMinAnswerSize) return false;
  const std::size_t body = encoded.size() - kSignatureSize;
  // crypto_sign_final_verify takes a non-const signature pointer; it only reads it.
  Signature sig{};
  for (std::size_t i = 0; i < kSignatureSize; ++i) sig[i] = encoded[body + i];
  crypto_sign_state st;
  crypto_sign_init(&st);
  crypto_sign_update(&st, tag_bytes(kAnswerTag), kAnswerTag.size());
  crypto_sign_update(&st, encoded.data(), body);
  return crypto_sign_final_verify(&st, sig.data(), key.data()) == 0;
}

Digest request_digest(std::span<const std::uint8_t> encoded) noexcept {
  Digest d{};
  crypto_generichash_state st;
  crypto_generichash_init(&st, nullptr, 0, d.size());
  crypto_generichash_update(&st, tag_bytes(kRequestTag), kRequestTag.size());
  crypto_generichash_update(&st, encoded.data(), encoded.size());
  crypto_generichash_final(&st, d.data(), d.size());
  return d;
}

}  // namespace coweld::link
