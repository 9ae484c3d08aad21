// fuzz_lcm_log: LCM log files as `coweld report` and `coweld calibrate` read them
// (host/link/run_report.cpp: read_run_log, then run_metrics over what was read, and the
// calibration's chain_records, host/calib/chain_record.cpp). The input is
// the log file. A bad log throws std::runtime_error (caught); a crash, a sanitizer report or
// another exception is a bug. Invariant: every event read decodes whole again (its re-encoding
// decodes with link::decode_message), run_metrics of a log read never throws anything but
// std::exception, and chain_records gives one record per telemetry event with one row per
// robot of it.
#include "host/calib/chain_record.hpp"
#include "host/link/lcm_decode.hpp"
#include "host/link/run_report.hpp"
#include "tests/fuzz/scratch_file.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <vector>

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_lcm_log: invariant broken: %s\n", what);
  std::abort();
}

template <class T>
void redecode(const T& m) {
  std::vector<std::uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
  // Not always getEncodedSize() bytes: lcm-gen encodes a string only up to an embedded NUL.
  const int n = m.encode(b.data(), 0, static_cast<int>(b.size()));
  if (n <= 0) broken("an event read does not encode");
  b.resize(static_cast<std::size_t>(n));
  T again;
  if (!coweld::link::decode_message(b.data(), b.size(), again)) broken("an event read does not decode again");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  const auto file = fuzz::write_scratch("run.lcmlog", data, size);
  link::RunLog log;
  try {
    log = link::read_run_log(file);
  } catch (const std::exception&) {
    return 0;
  }
  for (const auto& t : log.telemetry) redecode(t);
  for (const auto& s : log.status) redecode(s);
  const auto records = calib::chain_records(log);
  if (records.size() != log.telemetry.size()) broken("not one chain record per telemetry event");
  for (std::size_t k = 0; k < records.size(); ++k) {
    const auto rows = static_cast<std::size_t>(std::max<int>(0, log.telemetry[k].robot_count));
    if (records[k].q.size() != rows || records[k].wrench.size() != rows) broken("a chain record's rows are not its robots");
  }
  try {
    (void)link::run_metrics(log);
  } catch (const std::exception&) {
  }
  return 0;
}
