#include "host/cli/cli_util.hpp"

#include <cmath>
#include <cstdio>

namespace coweld::cli {

void require_finite(const std::string& option, const std::vector<double>& values, std::size_t n) {
  if (values.size() != n) {
    throw UsageError(option + ": expected " + std::to_string(n) + " comma-separated numbers, got " +
                     std::to_string(values.size()));
  }
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      throw UsageError(option + ": value " + std::to_string(i + 1) + " is not a finite number");
    }
  }
}

nlohmann::json json_array(std::span<const double> values) {
  nlohmann::json a = nlohmann::json::array();
  for (const double v : values) a.push_back(v);
  return a;
}

nlohmann::json json_vec(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

nlohmann::json json_quat_wxyz(const Quat& q) {
  return nlohmann::json::array({q.w(), q.x(), q.y(), q.z()});
}

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace coweld::cli
