#include "firmware/link/answer_signer.hpp"

#include <sodium.h>

#include <chrono>
#include <ctime>

namespace coweld::fw {

AnswerSigner::AnswerSigner(const SecretKey& key, std::uint64_t boot_id) noexcept
    : key_(key), boot_id_(boot_id) {
  buffer_.reserve(4096);
}

AnswerSigner::~AnswerSigner() { sodium_memzero(key_.data(), key_.size()); }

bool AnswerSigner::sign(std::span<std::uint8_t> encoded) noexcept {
  const auto t0 = std::chrono::steady_clock::now();
  const bool ok = link::sign_answer(encoded, key_);
  sign_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ok;
}

std::int64_t AnswerSigner::wall_clock_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace coweld::fw
