#include "host/calib/chain_record.hpp"

#include "common/math/opw_kinematics.hpp"

#include <stdexcept>
#include <string>

namespace coweld::calib {

std::vector<ChainRecord> chain_records(const link::RunLog& log) {
  std::vector<ChainRecord> out;
  out.reserve(log.telemetry.size());
  for (const auto& m : log.telemetry) {
    ChainRecord r;
    r.t = m.job_time;
    r.closed_chain = m.closed_chain != 0;
    for (int i = 0; i < m.robot_count; ++i) {
      Joints q;
      Vec6 w;
      for (int j = 0; j < 6; ++j) {
        q[j] = m.q[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
        w[j] = m.wrench[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      }
      r.q.push_back(q);
      r.wrench.push_back(w);
    }
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<ChainRecord> chain_records(const sim::SimResult& result) {
  std::vector<ChainRecord> out;
  out.reserve(result.series.size());
  for (const auto& s : result.series) out.push_back({s.t, s.closed_chain, s.q_measured, s.wrench_measured});
  return out;
}

std::vector<ChainSample> chain_samples(std::span<const ChainRecord> records, const PipelineConfig& config, int reference,
                                       int other, double settle) {
  const auto valid = [&](int i) { return i >= 0 && i < config.robot_count && config.robots[static_cast<std::size_t>(i)].model; };
  if (!valid(reference) || !valid(other) || reference == other) {
    throw std::invalid_argument("chain samples: robots " + std::to_string(reference) + " and " + std::to_string(other) +
                                " are not two robots of the configuration");
  }
  const PipelineRobot& a = config.robots[static_cast<std::size_t>(reference)];
  const PipelineRobot& b = config.robots[static_cast<std::size_t>(other)];
  std::vector<ChainSample> out;
  double closed_since = 0.0;
  bool was_closed = false;
  for (std::size_t k = 0; k < records.size(); ++k) {
    const ChainRecord& r = records[k];
    if (r.q.size() < static_cast<std::size_t>(config.robot_count) || r.wrench.size() < r.q.size()) {
      throw std::invalid_argument("chain samples: record " + std::to_string(k) + " has " + std::to_string(r.q.size()) +
                                  " robots, the job " + std::to_string(config.robot_count));
    }
    if (r.closed_chain && !was_closed) closed_since = r.t;
    was_closed = r.closed_chain;
    if (!r.closed_chain || r.t - closed_since < settle) continue;
    const auto ra = static_cast<std::size_t>(reference);
    const auto rb = static_cast<std::size_t>(other);
    out.push_back({a.base * tool_pose(*a.model, r.q[ra]), r.wrench[ra], b.base * tool_pose(*b.model, r.q[rb]), r.wrench[rb]});
  }
  return out;
}

}  // namespace coweld::calib
