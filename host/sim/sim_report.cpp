// CSV time series and gnuplot plots of a simulated run (paper Figs. 11, 12, 16/17, 19, 20).
#include "host/sim/sim_runner.hpp"

#include <cstdlib>
#include <fstream>

#include "host/report/gnuplot.hpp"
#include <iomanip>
#include <limits>
#include <stdexcept>

namespace coweld::sim {
namespace fs = std::filesystem;

namespace {

void write_series(const SimResult& r, const fs::path& file) {
  std::ofstream o(file);
  if (!o) throw std::runtime_error("cannot write " + file.string());
  o << std::setprecision(10);
  const auto& names = r.metrics.transfer_names;
  o << "t,theta,welding,closed_chain";
  for (const auto& n : names) o << "," << n << "_fint_x," << n << "_fint_y," << n << "_fint_z," << n << "_fint_des_z," << n << "_fint_err";
  o << ",fext_err_x,fext_err_y,fext_err_z";
  o << ",com_plan_x,com_plan_y,com_plan_z,com_true_x,com_true_y,com_true_z,com_corr_x,com_corr_y,com_corr_z";
  for (const auto& n : names) o << "," << n << "_dev_x," << n << "_dev_y," << n << "_dev_z";
  o << ",torch_err_x,torch_err_y,torch_err_z,torch_err,torch_angle_err_deg,dist_x,dist_y\n";
  for (const auto& s : r.series) {
    o << s.t << "," << s.theta << "," << s.welding << "," << s.closed_chain;
    for (std::size_t a = 0; a < names.size(); ++a) {
      if (a < s.internal_true.size()) {
        o << "," << s.internal_true[a].x() << "," << s.internal_true[a].y() << "," << s.internal_true[a].z() << ","
          << s.internal_desired[a].z() << "," << s.internal_error[a].norm();
      } else {
        o << ",nan,nan,nan,nan,nan";
      }
    }
    o << "," << s.external_error.x() << "," << s.external_error.y() << "," << s.external_error.z();
    for (const Vec3* v : {&s.com_planned, &s.com_true, &s.com_corrected}) o << "," << v->x() << "," << v->y() << "," << v->z();
    for (std::size_t a = 0; a < names.size(); ++a) {
      const Vec3 d = a < s.tcp_deviation.size() ? s.tcp_deviation[a] : Vec3::Zero();
      o << "," << d.x() << "," << d.y() << "," << d.z();
    }
    o << "," << s.torch_error.x() << "," << s.torch_error.y() << "," << s.torch_error.z() << "," << s.torch_error.norm()
      << "," << rad2deg(s.torch_angle_error) << "," << s.disturbance.x() << "," << s.disturbance.y() << "\n";
  }
}

}  // namespace

std::vector<fs::path> write_sim_report(const SimResult& r, const fs::path& dir) {
  fs::create_directories(dir);
  std::vector<fs::path> files;
  const fs::path csv = dir / "series.csv";
  write_series(r, csv);
  files.push_back(csv);
  const auto& names = r.metrics.transfer_names;
  const std::size_t n = names.size();
  // Column numbers (1-based) of the CSV above.
  const std::size_t base_int = 5;  // first internal column
  const std::size_t ext = base_int + 5 * n;
  const std::size_t com = ext + 3;
  const std::size_t dev = com + 9;
  const std::size_t torch = dev + 3 * n;
  const std::size_t dist = torch + 5;
  const std::string c = r.metrics.controller == Controller::kAdaptive ? "adaptive"
                        : r.metrics.controller == Controller::kConstant ? "constant" : "none";
  std::ofstream gp(dir / "plots.gp");
  gp << "set datafile separator ','\nset terminal pngcairo size 1000,600 noenhanced\nset grid\nset key outside\n"
     << "set xlabel 't (s)'\n";
  auto png = [&](const std::string& name, const std::string& title) {
    files.push_back(dir / name);
    gp << "set output '" << (dir / name).string() << "'\nset title '" << title << " (" << c << ")'\n";
  };
  png("fig09_disturbance.png", "Fig. 9: external disturbance on the object");
  gp << "set ylabel 'N'\nplot '" << csv.string() << "' every ::1 using 1:" << dist << " with lines title 'x', '' every ::1 using 1:"
     << dist + 1 << " with lines title 'y'\n";
  png("fig11_object_trajectory.png", "Fig. 11: desired and actual object trajectory (centre of mass)");
  gp << "set ylabel 'm'\nplot '" << csv.string() << "' every ::1 using 1:" << com << " with lines title 'planned x', '' every ::1 using 1:"
     << com + 3 << " with lines title 'actual x', '' every ::1 using 1:" << com + 1 << " with lines title 'planned y', '' every ::1 using 1:"
     << com + 4 << " with lines title 'actual y'\n";
  png("fig12_internal_force.png", "Figs. 12/16/17: internal force along z, measured and desired");
  gp << "set ylabel 'N'\nplot ";
  for (std::size_t a = 0; a < n; ++a) {
    gp << (a ? ", " : "") << "'" << csv.string() << "' every ::1 using 1:" << base_int + 5 * a + 2 << " with lines title '" << names[a]
       << " z', '' every ::1 using 1:" << base_int + 5 * a + 3 << " with lines dt 2 title '" << names[a] << " desired z'";
  }
  gp << "\n";
  png("fig17_internal_force_error.png", "Fig. 17: internal force error |h_I - h_Id|");
  gp << "set ylabel 'N'\nplot ";
  for (std::size_t a = 0; a < n; ++a) {
    gp << (a ? ", " : "") << "'" << csv.string() << "' every ::1 using 1:" << base_int + 5 * a + 4 << " with lines title '" << names[a] << "'";
  }
  gp << "\n";
  png("fig19_transfer_deviation.png", "Fig. 19: trajectory deviation of the transfer robot TCPs");
  gp << "set ylabel 'm'\nplot ";
  for (std::size_t a = 0; a < n; ++a) {
    for (int k = 0; k < 3; ++k) {
      gp << ((a || k) ? ", " : "") << "'" << csv.string() << "' every ::1 using 1:" << dev + 3 * a + static_cast<std::size_t>(k)
         << " with lines title '" << names[a] << " " << "xyz"[k] << "'";
    }
  }
  gp << "\n";
  png("fig20_torch_error.png", "Fig. 20: torch tip to real seam error while welding");
  gp << "set ylabel 'mm'\nplot '" << csv.string() << "' every ::1 using 1:($3 > 0 ? 1000*$" << torch + 3
     << " : 1/0) with lines title '|e|', '' every ::1 using 1:($3 > 0 ? 1000*$" << torch << " : 1/0) with lines title 'x', '' every ::1 using 1:($3 > 0 ? 1000*$"
     << torch + 1 << " : 1/0) with lines title 'y', '' every ::1 using 1:($3 > 0 ? 1000*$" << torch + 2 << " : 1/0) with lines title 'z'\n";
  gp.close();
  report::run_gnuplot(dir / "plots.gp", dir / "gnuplot.log");
  files.push_back(dir / "plots.gp");
  return files;
}

}  // namespace coweld::sim
