#include "board/sim/sim_ft_server.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

namespace coweld::sim {

namespace {
constexpr double kTimeEpsilon = 1e-9;  // sample times are sums of inexact periods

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

SimFtServer::SimFtServer(board::Datagram& link, const SimFtServerConfig& config) : link_(link), config_(config) {
  if (!(config.counts_per_force > 0.0) || !(config.counts_per_torque > 0.0)) {
    throw std::runtime_error("SimFtServer: counts per force and per torque must be > 0");
  }
  period_ms_ = etherdaq::speed_data(config.rate_hz);
  if (period_ms_ == 0) throw std::runtime_error("SimFtServer: rate_hz must be > 0");
  rng_state_ = config.seed;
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

void SimFtServer::set_faults(const SimFtFaults& faults) {
  if (!(faults.scale > 0.0) || !std::isfinite(faults.scale)) {
    throw std::runtime_error("SimFtServer: fault scale must be > 0");
  }
  if (!(faults.max_rate_hz >= 0.0 && faults.max_rate_hz <= etherdaq::kMaxRateHz)) {
    throw std::runtime_error("SimFtServer: fault rate must be in (0, 1000] Hz (0: none)");
  }
  if (streaming_) {
    // Keep the next due time, continue at the new period from there (as SetSpeed does).
    t0_ += static_cast<double>(k_) * static_cast<double>(effective_period_ms()) * 1e-3;
    k_ = 0;
  }
  faults_ = faults;
}

std::uint32_t SimFtServer::effective_period_ms() const noexcept {
  if (!(faults_.max_rate_hz > 0.0)) return period_ms_;
  // At most max_rate_hz: the period is at least ceil(1000 / max_rate_hz) ms.
  const auto slowest = static_cast<std::uint32_t>(std::ceil(1000.0 / faults_.max_rate_hz - 1e-9));
  return std::max(period_ms_, slowest);
}

Vec6 SimFtServer::wrench_at(double t) const { return source_ ? source_(t) : wrench_; }

std::array<std::int32_t, 6> SimFtServer::counts_at(double t) const {
  Vec6 w = wrench_at(t);
  if (faults_.rotate_deg != 0.0) {
    // The sensor's axes are the TCP's turned by R_z(angle): it reports R_z^T w on them.
    const Mat3 rt = Eigen::AngleAxisd(deg2rad(faults_.rotate_deg), Vec3::UnitZ()).toRotationMatrix().transpose();
    w.head<3>() = rt * w.head<3>().eval();
    w.tail<3>() = rt * w.tail<3>().eval();
  }
  const auto raw = etherdaq::to_counts(w, config_.counts_per_force * faults_.scale,
                                       config_.counts_per_torque * faults_.scale);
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
    case Command::kStop:
      streaming_ = false;
      break;
    case Command::kStartStreaming:
      streaming_ = true;
      limited_ = request.data != etherdaq::kInfiniteSamples;
      remaining_ = request.data;
      t0_ = now;
      k_ = 0;
      sequence_ = 0;
      break;
    case Command::kBias:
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
    case Command::kSetFilter:
      if (request.data > etherdaq::kMaxFilter) {
        ++counters_.bad_requests;
        return;
      }
      filter_ = request.data;
      break;
    case Command::kSetSpeed:
      if (request.data == 0) {
        ++counters_.bad_requests;
        return;
      }
      if (streaming_) {
        // Keep the next due time, continue at the new period from there.
        t0_ += static_cast<double>(k_) * static_cast<double>(effective_period_ms()) * 1e-3;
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
  rec.status = faults_.status;
  rec.counts = counts_at(t);
  if (frozen_) {
    if (!have_frozen_counts_) {
      frozen_counts_ = rec.counts;
      have_frozen_counts_ = true;
    }
    rec.counts = frozen_counts_;
  }

  std::size_t length = etherdaq::kRecordSize;
  if (corrupt_pending_) {
    corrupt_pending_ = false;
    ++counters_.corrupted;
    switch (corruption_) {
      case FtCorruption::kTruncated: length = 20; break;
      case FtCorruption::kOversized: length = etherdaq::kRecordSize + 4; break;
      case FtCorruption::kStatusFault: rec.status = 0x80000000u; break;
      case FtCorruption::kSaturated: rec.counts[0] = std::numeric_limits<std::int32_t>::max(); break;
    }
  }
  std::array<std::uint8_t, etherdaq::kRecordSize + 4> bytes{};
  etherdaq::encode(rec, std::span<std::uint8_t, etherdaq::kRecordSize>(bytes.data(),
                                                                        etherdaq::kRecordSize));
  bytes[36] = 0xDE;
  bytes[37] = 0xAD;
  bytes[38] = 0xBE;
  bytes[39] = 0xEF;

  if (link_.send({bytes.data(), length}) == board::DatagramStatus::kOk) {
    ++counters_.sent;
  } else {
    ++counters_.send_errors;
  }
}

std::uint64_t SimFtServer::pump(double now) {
  // 1. Requests, in arrival order, all taking effect at `now`.
  std::array<std::uint8_t, 64> in{};
  for (;;) {
    std::size_t size = 0;
    const board::DatagramStatus st = link_.receive(in, size);
    if (st == board::DatagramStatus::kEmpty || st == board::DatagramStatus::kNotOpen) break;
    if (st == board::DatagramStatus::kRefused || st == board::DatagramStatus::kError) {
      break;  // an ICMP error for an earlier record: nothing more to read now
    }
    etherdaq::Request request;
    if (st == board::DatagramStatus::kTruncated ||
        etherdaq::decode(std::span<const std::uint8_t>(in.data(), size), request) !=
            etherdaq::DecodeStatus::kOk) {
      ++counters_.bad_requests;
      continue;
    }
    // The sensor streams to its peer once it has asked for anything.
    have_client_ = true;
    apply(request, now);
  }

  // 2. Records due up to `now`.
  std::uint64_t generated = 0;
  const double period = static_cast<double>(effective_period_ms()) * 1e-3;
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

bool parse_sim_ft_fault(const std::string& text, SimFtFaults& faults, std::string& why) {
  const auto eq = text.find('=');
  const std::string kind = text.substr(0, eq);
  const std::string value = eq == std::string::npos ? std::string() : text.substr(eq + 1);
  const auto number = [&](double& out) {
    char* end = nullptr;
    out = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(out)) {
      why = "'" + text + "': '" + value + "' is not a number";
      return false;
    }
    return true;
  };
  double v = 0.0;
  if (kind == "scale") {
    if (!number(v)) return false;
    if (!(v > 0.0)) {
      why = "'" + text + "': the scale must be > 0";
      return false;
    }
    faults.scale = v;
  } else if (kind == "rotate") {
    if (!number(v)) return false;
    faults.rotate_deg = v;
  } else if (kind == "rate") {
    if (!number(v)) return false;
    if (!(v > 0.0 && v <= etherdaq::kMaxRateHz)) {
      why = "'" + text + "': the rate must be in (0, 1000] Hz";
      return false;
    }
    faults.max_rate_hz = v;
  } else if (kind == "status") {
    if (value.empty()) {
      faults.status = kSimFtErrorStatus;
    } else {
      char* end = nullptr;
      const unsigned long long w = std::strtoull(value.c_str(), &end, 0);
      if (end != value.c_str() + value.size() || w == 0 || w > 0xFFFFFFFFull) {
        why = "'" + text + "': the status word must be a non-zero 32-bit number (decimal or 0x hex)";
        return false;
      }
      faults.status = static_cast<std::uint32_t>(w);
    }
  } else {
    why = "'" + text + "': unknown fault '" + kind + "' (scale=F, rotate=DEG, rate=HZ, status[=WORD])";
    return false;
  }
  return true;
}

}  // namespace coweld::sim
