#include "board/sim/sim_ft_server.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <netinet/in.h>
#include <stdexcept>
#include <string>
#include <sys/socket.h>
#include <unistd.h>

namespace coweld::sim {

namespace {
constexpr double kTimeEpsilon = 1e-9;  // sample times are sums of inexact periods

std::string errno_text(const char* what) {
  return std::string("SimFtServer: ") + what + ": " + std::strerror(errno);
}

std::int32_t saturate(std::int64_t v) noexcept {
  if (v > std::numeric_limits<std::int32_t>::max()) return std::numeric_limits<std::int32_t>::max();
  if (v < std::numeric_limits<std::int32_t>::min()) return std::numeric_limits<std::int32_t>::min();
  return static_cast<std::int32_t>(v);
}

// splitmix64: tiny, seedable, identical on every platform (std distributions are not).
std::uint64_t splitmix64(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
}  // namespace

SimFtServer::SimFtServer(const SimFtServerConfig& config) : config_(config) {
  if (!(config.counts_per_force > 0.0) || !(config.counts_per_torque > 0.0)) {
    throw std::runtime_error("SimFtServer: counts per force and per torque must be > 0");
  }
  period_ms_ = etherdaq::speed_data(config.rate_hz);
  if (period_ms_ == 0) throw std::runtime_error("SimFtServer: rate_hz must be > 0");
  rng_state_ = config.seed;

  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, IPPROTO_UDP);
  if (fd_ < 0) throw std::runtime_error(errno_text("socket"));
  // Loopback only, port 0: the kernel picks a free port, so parallel tests never clash.
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0 ||
      ::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const std::string msg = errno_text("bind 127.0.0.1:0");
    ::close(fd_);
    throw std::runtime_error(msg);
  }
  port_ = ntohs(addr.sin_port);
}

SimFtServer::~SimFtServer() {
  if (fd_ >= 0) ::close(fd_);
}

void SimFtServer::set_wrench(const Vec6& wrench) {
  wrench_ = wrench;
  source_ = nullptr;
}

void SimFtServer::set_wrench_source(WrenchSource source) { source_ = std::move(source); }

void SimFtServer::set_drop_probability(double p) {
  if (!(p >= 0.0 && p <= 1.0)) {
    throw std::runtime_error("SimFtServer: drop probability must be in [0, 1]");
  }
  drop_probability_ = p;
}

void SimFtServer::corrupt_next(FtCorruption kind) noexcept {
  corrupt_pending_ = true;
  corruption_ = kind;
}

Vec6 SimFtServer::wrench_at(double t) const { return source_ ? source_(t) : wrench_; }

std::array<std::int32_t, 6> SimFtServer::counts_at(double t) const {
  const auto raw = etherdaq::to_counts(wrench_at(t), config_.counts_per_force,
                                       config_.counts_per_torque);
  std::array<std::int32_t, 6> out{};
  for (std::size_t i = 0; i < 6; ++i) {
    out[i] = saturate(static_cast<std::int64_t>(raw[i]) - (biased_ ? bias_counts_[i] : 0));
  }
  return out;
}

bool SimFtServer::draw_drop() {
  if (drop_probability_ <= 0.0) return false;
  const double u = static_cast<double>(splitmix64(rng_state_) >> 11) * 0x1.0p-53;
  return u < drop_probability_;
}

void SimFtServer::apply(const etherdaq::Request& request, double now) {
  using etherdaq::Command;
  switch (request.command) {
    case Command::Stop:
      streaming_ = false;
      break;
    case Command::StartStreaming:
      streaming_ = true;
      limited_ = request.data != etherdaq::kInfiniteSamples;
      remaining_ = request.data;
      t0_ = now;
      k_ = 0;
      sequence_ = 0;
      break;
    case Command::Bias:
      if (request.data == etherdaq::kBiasOn) {
        biased_ = false;
        const auto c = counts_at(now);
        for (std::size_t i = 0; i < 6; ++i) bias_counts_[i] = c[i];
        biased_ = true;
      } else if (request.data == etherdaq::kBiasOff) {
        biased_ = false;
      } else {
        ++counters_.bad_requests;
        return;
      }
      break;
    case Command::SetFilter:
      if (request.data > etherdaq::kMaxFilter) {
        ++counters_.bad_requests;
        return;
      }
      filter_ = request.data;
      break;
    case Command::SetSpeed:
      if (request.data == 0) {
        ++counters_.bad_requests;
        return;
      }
      if (streaming_) {
        // Keep the next due time, continue at the new period from there.
        t0_ += static_cast<double>(k_) * static_cast<double>(period_ms_) * 1e-3;
        k_ = 0;
      }
      period_ms_ = request.data;
      break;
  }
  ++counters_.requests;
}

void SimFtServer::emit(double t) {
  ++sequence_;
  ++ft_sequence_;
  if (halted_) {
    ++counters_.suppressed;
    return;
  }
  if (draw_drop()) {
    ++counters_.dropped;
    return;
  }
  etherdaq::Record rec;
  rec.hs_sequence = sequence_;
  rec.ft_sequence = ft_sequence_;
  rec.status = 0;
  rec.counts = counts_at(t);

  std::size_t length = etherdaq::kRecordSize;
  if (corrupt_pending_) {
    corrupt_pending_ = false;
    ++counters_.corrupted;
    switch (corruption_) {
      case FtCorruption::Truncated: length = 20; break;
      case FtCorruption::Oversized: length = etherdaq::kRecordSize + 4; break;
      case FtCorruption::StatusFault: rec.status = 0x80000000u; break;
      case FtCorruption::Saturated: rec.counts[0] = std::numeric_limits<std::int32_t>::max(); break;
    }
  }
  std::array<std::uint8_t, etherdaq::kRecordSize + 4> bytes{};
  etherdaq::encode(rec, std::span<std::uint8_t, etherdaq::kRecordSize>(bytes.data(),
                                                                        etherdaq::kRecordSize));
  bytes[36] = 0xDE;
  bytes[37] = 0xAD;
  bytes[38] = 0xBE;
  bytes[39] = 0xEF;

  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_addr.s_addr = client_addr_;
  to.sin_port = client_port_;
  for (;;) {
    const ssize_t n = ::sendto(fd_, bytes.data(), length, MSG_DONTWAIT | MSG_NOSIGNAL,
                               reinterpret_cast<const sockaddr*>(&to), sizeof to);
    if (n < 0 && errno == EINTR) continue;
    if (n == static_cast<ssize_t>(length)) {
      ++counters_.sent;
    } else {
      ++counters_.send_errors;
    }
    return;
  }
}

std::uint64_t SimFtServer::pump(double now) {
  // 1. Requests, in arrival order, all taking effect at `now`.
  std::array<std::uint8_t, 64> in{};
  for (;;) {
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n = ::recvfrom(fd_, in.data(), in.size(), MSG_DONTWAIT | MSG_TRUNC,
                                 reinterpret_cast<sockaddr*>(&from), &len);
    if (n < 0) {
      if (errno == EINTR) continue;
      break;  // EAGAIN, or an ICMP error for an earlier record: nothing more to read now
    }
    etherdaq::Request request;
    const auto size = static_cast<std::size_t>(n);
    if (size > in.size() ||
        etherdaq::decode(std::span<const std::uint8_t>(in.data(), size), request) !=
            etherdaq::DecodeStatus::Ok) {
      ++counters_.bad_requests;
      continue;
    }
    // The sensor streams to whoever asked last.
    have_client_ = true;
    client_addr_ = from.sin_addr.s_addr;
    client_port_ = from.sin_port;
    apply(request, now);
  }

  // 2. Records due up to `now`.
  std::uint64_t generated = 0;
  const double period = static_cast<double>(period_ms_) * 1e-3;
  while (streaming_ && have_client_) {
    const double t = t0_ + static_cast<double>(k_) * period;
    if (t > now + kTimeEpsilon) break;
    emit(t);
    ++k_;
    ++generated;
    if (limited_ && --remaining_ == 0) streaming_ = false;
  }
  return generated;
}

}  // namespace coweld::sim
