#pragma once
// A valid job file of about a given size for the link tests and the upload benchmark: three
// robots (two transfer, one welding), smooth joint motion well inside the limits.

#include "host/job/job_codec.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace coweld::test {

inline Job make_link_test_job(std::size_t samples, std::uint64_t seed = 1) {
  Job job;
  job.header.cell_name = "link-test-cell";
  job.header.created_by = "coweld link test";
  job.header.period = 0.005;
  job.header.planner_seed = seed;
  for (int i = 0; i < 3; ++i) {
    JobRobot r;
    const bool welding = i == 2;
    r.name = "robot" + std::to_string(i + 1);
    r.role = welding ? JobRole::kWelding : JobRole::kTransfer;
    r.model = welding ? "ier8-720-mi" : "er16-1600";
    r.base.position = Vec3(1.0 * i, 0.5, 0.0);
    for (int a = 0; a < kAxes; ++a) {
      r.limits.lower(a) = -3.0;
      r.limits.upper(a) = 3.0;
      r.limits.max_velocity(a) = 3.0;
      r.limits.max_acceleration(a) = 20.0;
    }
    if (!welding) r.desired_internal << 0.0, 0.0, 15.0, 0.0, 0.0, 0.0;
    job.robots.push_back(r);
  }
  job.object.mass = 2.0;
  job.object.inertia = Mat3::Identity() * 0.01;
  job.control.m << 1, 1, 1, 0, 0, 0;
  job.control.b << 65, 65, 65, 0, 0, 0;
  job.control.m_i << 1, 1, 1, 0, 0, 0;
  job.control.b_i << 90, 90, 90, 0, 0, 0;
  const auto n = static_cast<std::uint32_t>(samples);
  job.events = {{0, JobEventKind::kSegmentStart, kJobNoRobot},
                {n - 1, JobEventKind::kSegmentEnd, kJobNoRobot}};
  job.samples.resize(samples);
  const double phase = 0.001 * static_cast<double>(seed % 1000);
  for (std::size_t k = 0; k < samples; ++k) {
    JobSample& s = job.samples[k];
    s.t = static_cast<double>(k) * job.header.period;
    s.theta = std::numeric_limits<double>::quiet_NaN();
    s.object.pose.position = Vec3(0.5, -0.75, 0.4 + 0.01 * std::sin(s.t));
    for (int i = 0; i < 3; ++i) {
      JobRobotSample rs;
      for (int a = 0; a < kAxes; ++a) {
        const double w = 0.5 + 0.1 * a + 0.05 * i;
        rs.q(a) = 0.5 * std::sin(w * s.t + phase + a);
        rs.qd(a) = 0.5 * w * std::cos(w * s.t + phase + a);
      }
      rs.tool.position = Vec3(0.8, 0.1 * i, 0.9 + 0.01 * std::cos(s.t));
      s.robots.push_back(rs);
    }
  }
  return job;
}

/// Encoded job of at least `bytes` bytes (one sample more than needed).
inline std::vector<std::uint8_t> make_link_test_job_bytes(std::size_t bytes,
                                                          std::uint64_t seed = 1) {
  const std::size_t fixed = job_layout::file_size(3, 0, 2);
  const std::size_t per = job_layout::sample_size(3);
  const std::size_t samples = bytes > fixed ? (bytes - fixed) / per + 1 : 2;
  return encode_job(make_link_test_job(samples < 2 ? 2 : samples, seed));
}

}  // namespace coweld::test
