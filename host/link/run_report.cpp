#include "host/link/run_report.hpp"

#include "common/link/link_protocol.hpp"
#include "common/link/cell_state.hpp"
#include "host/link/lcm_decode.hpp"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <limits>

#include "host/report/gnuplot.hpp"
#include "host/report/rms_max.hpp"
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace coweld::link {

namespace fs = std::filesystem;

RunLog read_run_log(const fs::path& file) {
  if (!fs::exists(file)) throw std::runtime_error(file.string() + ": no such log file");
  lcm::LogFile log(file.string(), "r");
  if (!log.good()) throw std::runtime_error(file.string() + ": cannot open as an LCM log file");
  RunLog out;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    if (e->channel == kTelemetryChannel) {
      coweld_lcm::telemetry_t t;
      if (e->datalen < 0 || !decode_message(e->data, static_cast<std::size_t>(e->datalen), t)) {
        throw std::runtime_error(file.string() + ": event " + std::to_string(e->eventnum) + " on " + e->channel +
                                 " does not decode as telemetry_t");
      }
      out.telemetry.push_back(std::move(t));
    } else if (e->channel == kStatusChannel) {
      coweld_lcm::status_t s;
      if (e->datalen < 0 || !decode_message(e->data, static_cast<std::size_t>(e->datalen), s)) {
        throw std::runtime_error(file.string() + ": event " + std::to_string(e->eventnum) + " on " + e->channel +
                                 " does not decode as status_t");
      }
      out.status.push_back(std::move(s));
    }
  }
  return out;
}

namespace {

double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

using Acc = report::RmsMax;

/// The sum of a log's counters (an untrusted file: they may be anything), saturating at the
/// range of long instead of overflowing.
long saturated_sum(std::initializer_list<std::int64_t> values) {
  long sum = 0;
  for (const std::int64_t v : values) {
    if (__builtin_add_overflow(sum, v, &sum)) return v > 0 ? std::numeric_limits<long>::max() : std::numeric_limits<long>::min();
  }
  return sum;
}

bool is_transfer_row(const coweld_lcm::telemetry_t& t, int r) {
  const auto& e = t.internal_error[static_cast<std::size_t>(r)];
  return std::any_of(e.begin(), e.end(), [](double v) { return v != 0.0; });
}

std::string name_of(const std::vector<std::string>& names, int r) {
  return static_cast<std::size_t>(r) < names.size() ? names[static_cast<std::size_t>(r)] : "robot" + std::to_string(r + 1);
}

}  // namespace

RunMetrics run_metrics(const RunLog& log, const std::vector<std::string>& names) {
  RunMetrics m;
  m.samples = static_cast<long>(log.telemetry.size());
  // Which rows are transfer robots: those with a non-zero internal error at any closed-chain sample.
  int nr = 0;
  std::vector<bool> transfer;
  for (const auto& t : log.telemetry) {
    nr = std::max(nr, static_cast<int>(t.robot_count));
    transfer.resize(static_cast<std::size_t>(nr), false);
    if (t.closed_chain) {
      for (int r = 0; r < t.robot_count; ++r) {
        if (is_transfer_row(t, r)) transfer[static_cast<std::size_t>(r)] = true;
      }
    }
  }
  for (int r = 0; r < nr; ++r) {
    if (transfer[static_cast<std::size_t>(r)]) {
      m.transfer_rows.push_back(r);
      m.transfer_names.push_back(name_of(names, r));
    }
  }
  const std::vector<int>& rows = m.transfer_rows;
  std::vector<Acc> acc(rows.size());
  Acc ext, obj;
  double weld_start = -1.0;
  const auto weld = static_cast<std::int8_t>(State::kWeld);
  for (const auto& t : log.telemetry) {
    m.job_time = t.job_time;
    if (is_moving(static_cast<State>(t.state))) {
      for (int r = 0; r < t.robot_count; ++r) {
        for (int a = 0; a < 6; ++a) {
          const double d = std::abs(t.q_cmd[static_cast<std::size_t>(r)][static_cast<std::size_t>(a)] -
                                    t.q[static_cast<std::size_t>(r)][static_cast<std::size_t>(a)]);
          m.joint_tracking_max = std::max(m.joint_tracking_max, d);
        }
      }
    }
    for (int r = 0; r < t.robot_count; ++r) {
      const double q = t.following_ratio[static_cast<std::size_t>(r)];
      if (!(q > 0.0)) continue;  // the check was not armed
      m.following_max = std::max(m.following_max, t.following_error[static_cast<std::size_t>(r)]);
      if (q > m.following_ratio_max) {
        m.following_ratio_max = q;
        std::ostringstream where;
        where << name_of(names, r) << " at " << std::fixed << std::setprecision(2) << t.job_time << " s";
        m.following_worst = where.str();
      }
    }
    if (t.state != weld || !t.closed_chain) continue;
    if (weld_start < 0.0) weld_start = t.job_time;
    obj.add(norm3(t.object_offset));
    if (t.job_time < weld_start + 1.0) continue;
    for (std::size_t i = 0; i < rows.size(); ++i) acc[i].add(norm3(t.internal_error[static_cast<std::size_t>(rows[i])].data()));
    ext.add(norm3(t.external_error));
    ++m.welding_samples;
  }
  for (const auto& a : acc) {
    m.internal_rms.push_back(a.rms());
    m.internal_max.push_back(a.max);
  }
  m.external_rms = ext.rms();
  m.external_max = ext.max;
  m.object_correction_max = obj.max;
  m.object_correction_rms = obj.rms();
  if (!log.status.empty()) {
    const auto& s = log.status.back();
    m.final_state = s.state_name;
    m.fault = s.fault_kind != 0 ? s.fault_text : "";
    m.cycles = static_cast<long>(s.cycle);
    m.overruns = static_cast<long>(s.overruns);
    m.latency_p50_us = s.latency_p50_ns * 1e-3;
    m.latency_p99_us = s.latency_p99_ns * 1e-3;
    m.latency_max_us = s.latency_max_ns * 1e-3;
    m.telemetry_dropped = static_cast<long>(s.telemetry_dropped);
    m.ik_failures = static_cast<long>(s.ik_failures);
    m.limit_clamps = static_cast<long>(s.limit_clamps);
    m.link_rejected = saturated_sum({s.link_unsigned, s.link_forged, s.link_replayed, s.link_truncated});
  }
  return m;
}

nlohmann::json to_json(const RunMetrics& m) {
  nlohmann::json irms = nlohmann::json::object(), imax = nlohmann::json::object();
  for (std::size_t a = 0; a < m.transfer_names.size(); ++a) {
    irms[m.transfer_names[a]] = m.internal_rms[a];
    imax[m.transfer_names[a]] = m.internal_max[a];
  }
  return {{"source", "telemetry"},
          {"final_state", m.final_state},
          {"fault", m.fault},
          {"internal_force_rms_N", irms},
          {"internal_force_max_N", imax},
          {"external_force_rms_N", m.external_rms},
          {"external_force_max_N", m.external_max},
          {"object_correction_max_m", m.object_correction_max},
          {"object_correction_rms_m", m.object_correction_rms},
          {"joint_tracking_max_rad", m.joint_tracking_max},
          {"following_error_max_rad", m.following_max},
          {"following_window_ratio_max", m.following_ratio_max},
          {"following_worst", m.following_worst},
          {"job_time_s", m.job_time},
          {"cycles", m.cycles},
          {"telemetry_samples", m.samples},
          {"overruns", m.overruns},
          {"latency_p50_us", m.latency_p50_us},
          {"latency_p99_us", m.latency_p99_us},
          {"latency_max_us", m.latency_max_us},
          {"telemetry_dropped", m.telemetry_dropped},
          {"ik_failures", m.ik_failures},
          {"limit_clamps", m.limit_clamps},
          {"link_rejected", m.link_rejected}};
}

std::string format_metrics(const RunMetrics& m) {
  std::ostringstream o;
  o << std::fixed;
  o << "final state " << m.final_state << (m.fault.empty() ? "" : " (" + m.fault + ")") << ", job time "
    << std::setprecision(2) << m.job_time << " s, " << m.cycles << " cycles, " << m.samples << " telemetry samples\n";
  o << "(the controller's view while welding; forces after its first second)\n";
  o << "  quantity                          rms          max\n";
  for (std::size_t a = 0; a < m.transfer_names.size(); ++a) {
    o << "  internal force error " << std::left << std::setw(9) << m.transfer_names[a] << std::right << std::setprecision(3)
      << std::setw(9) << m.internal_rms[a] << " N  " << std::setw(9) << m.internal_max[a] << " N\n";
  }
  o << "  external force error          " << std::setw(9) << m.external_rms << " N  " << std::setw(9) << m.external_max << " N\n";
  o << "  object correction (outer)     " << std::setw(9) << m.object_correction_rms * 1e3 << " mm " << std::setw(9)
    << m.object_correction_max * 1e3 << " mm\n";
  o << "  joint following (checked)     " << std::setw(9) << "" << "    " << std::setw(9) << m.following_max << " rad, "
    << std::setprecision(0) << 100.0 * m.following_ratio_max << " % of its window"
    << (m.following_worst.empty() ? "" : " (" + m.following_worst + ")") << "\n"
    << std::setprecision(3);
  o << "    (the target each measurement answers, sent 3 cycles earlier, against the window at its speed)\n";
  o << "  same-cycle |q_cmd - q|        " << std::setw(9) << "" << "    " << std::setw(9) << m.joint_tracking_max
    << " rad (includes the bus's 3-cycle delay; not the check)\n";
  o << "  cycle: wake-up latency p50 " << std::setprecision(1) << m.latency_p50_us << " us, p99 " << m.latency_p99_us
    << " us, max " << m.latency_max_us << " us; overruns " << m.overruns << "; telemetry dropped " << m.telemetry_dropped
    << "; IK failures " << m.ik_failures << "; link messages rejected " << m.link_rejected << "\n";
  return o.str();
}

std::vector<fs::path> write_run_report(const RunLog& log, const RunMetrics& m, const fs::path& dir) {
  fs::create_directories(dir);
  std::vector<fs::path> files;
  const fs::path csv = dir / "telemetry.csv";
  int nr_cols = 0;
  {
    std::ofstream f(csv);
    if (!f) throw std::runtime_error(csv.string() + ": cannot write");
    int nr = 0;
    for (const auto& t : log.telemetry) nr = std::max(nr, static_cast<int>(t.robot_count));
    f << "t,job_time,state,closed_chain,arc";
    for (int r = 0; r < nr; ++r) f << ",int_err_" << r + 1;
    f << ",ext_err,ext_x,ext_y,ext_z,obj_dx,obj_dy,obj_dz,obj_norm";
    for (int r = 0; r < nr; ++r) f << ",track_" << r + 1;
    for (int r = 0; r < nr; ++r) f << ",follow_ratio_" << r + 1;
    f << ",latency_us\n";
    f << std::setprecision(9);
    for (const auto& t : log.telemetry) {
      f << t.t << "," << t.job_time << "," << static_cast<int>(t.state) << "," << static_cast<int>(t.closed_chain) << ","
        << static_cast<int>(t.arc);
      for (int r = 0; r < nr; ++r) {
        f << "," << (r < t.robot_count ? norm3(t.internal_error[static_cast<std::size_t>(r)].data()) : 0.0);
      }
      f << "," << norm3(t.external_error) << "," << t.external_error[0] << "," << t.external_error[1] << ","
        << t.external_error[2] << "," << t.object_offset[0] << "," << t.object_offset[1] << "," << t.object_offset[2] << ","
        << norm3(t.object_offset);
      for (int r = 0; r < nr; ++r) {
        double e = 0.0;
        if (r < t.robot_count) {
          for (int a = 0; a < 6; ++a) {
            e = std::max(e, std::abs(t.q_cmd[static_cast<std::size_t>(r)][static_cast<std::size_t>(a)] -
                                     t.q[static_cast<std::size_t>(r)][static_cast<std::size_t>(a)]));
          }
        }
        f << "," << e;
      }
      for (int r = 0; r < nr; ++r) {
        // The largest |error| / window of the robot's axes (0: not armed).
        f << "," << (r < t.robot_count ? t.following_ratio[static_cast<std::size_t>(r)] : 0.0);
      }
      f << "," << t.latency_ns * 1e-3 << "\n";
    }
    nr_cols = nr;
  }
  files.push_back(csv);
  const int nr = nr_cols;
  const int ext = 6 + nr;   // ext_err column (1-based)
  const int obj = ext + 4;  // obj_dx
  const int track = obj + 4;
  std::ofstream gp(dir / "plots.gp");
  gp << "set datafile separator ','\nset terminal pngcairo size 1000,600 noenhanced\nset grid\nset key outside\n"
     << "set xlabel 'job time (s)'\n";
  auto png = [&](const std::string& name, const std::string& title) {
    files.push_back(dir / name);
    gp << "set output '" << (dir / name).string() << "'\nset title '" << title << "'\n";
  };
  png("internal_force_error.png", "Internal force error |f(h_Ir - h_Id)| per transfer robot, as the controller measures it");
  gp << "set ylabel 'N'\nplot ";
  bool first = true;
  for (std::size_t i = 0; i < m.transfer_rows.size(); ++i) {
    gp << (first ? "" : ", ") << "'" << csv.string() << "' every ::1 using 2:($4 > 0 ? $" << 6 + m.transfer_rows[i]
       << " : 1/0) with lines title '" << m.transfer_names[i] << "'";
    first = false;
  }
  if (first) gp << "0 title 'no closed chain'";
  gp << "\n";
  png("external_force_error.png", "External force error h_Er - h_Ed at the centre of mass");
  gp << "set ylabel 'N'\nplot '" << csv.string() << "' every ::1 using 2:($4 > 0 ? $" << ext + 1
     << " : 1/0) with lines title 'x', '' every ::1 using 2:($4 > 0 ? $" << ext + 2 << " : 1/0) with lines title 'y', '' every ::1 using 2:($4 > 0 ? $"
     << ext + 3 << " : 1/0) with lines title 'z'\n";
  png("object_correction.png", "Outer impedance loop: object correction from the plan");
  gp << "set ylabel 'mm'\nplot '" << csv.string() << "' every ::1 using 2:(1000*$" << obj << ") with lines title 'x', '' every ::1 using 2:(1000*$"
     << obj + 1 << ") with lines title 'y', '' every ::1 using 2:(1000*$" << obj + 2 << ") with lines title 'z'\n";
  png("joint_tracking.png", "Joint tracking: max same-cycle |q_cmd - q| per robot (includes the bus delay)");
  gp << "set ylabel 'rad'\nplot ";
  for (int r = 0; r < nr; ++r) {
    gp << (r ? ", " : "") << "'" << csv.string() << "' every ::1 using 2:" << track + r << " with lines title 'robot " << r + 1 << "'";
  }
  gp << "\n";
  png("following_ratio.png", "Joint following as the supervisor checks it: max |answered target - q| / window per robot");
  gp << "set ylabel 'fraction of the window (1 = trip)'\nplot ";
  for (int r = 0; r < nr; ++r) {
    gp << (r ? ", " : "") << "'" << csv.string() << "' every ::1 using 2:" << track + nr + r << " with lines title 'robot " << r + 1 << "'";
  }
  gp << ", 1 title 'trip' dt 2\n";
  gp.close();
  report::run_gnuplot(dir / "plots.gp", dir / "gnuplot.log");
  files.push_back(dir / "plots.gp");
  return files;
}

}  // namespace coweld::link
