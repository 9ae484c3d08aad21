// coweld-fw --commission on the simulated board: every drive of the paper cell brought up
// from its factory state and reported (never enabled), and each kind of misbehaving drive
// refused naming robot, axis, node and object.
#include "board/sim/sim_cia402_drive.hpp"
#include "common/files/data_paths.hpp"
#include "firmware/app/commission.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sstream>
#include <stdexcept>
#include <string>

namespace coweld::fw {
namespace {

struct CommissionRun {
  int rc = -1;
  nlohmann::json report;
  std::string err;
};

CommissionRun commission(const std::vector<std::string>& faults) {
  const FwConfig config = read_fw_config(data_dir() / "controllers" / "paper-sim.yaml");
  CommissionOptions o;
  o.json = true;
  for (const std::string& f : faults) o.sim_drive_faults.push_back(parse_sim_drive_fault_spec(f));
  std::ostringstream out, err;
  CommissionRun r;
  r.rc = commission_main(config, o, out, err);
  r.err = err.str();
  if (!out.str().empty()) r.report = nlohmann::json::parse(out.str());
  return r;
}

TEST(Commission, EveryFactoryDriveOfThePaperCellAgrees) {
  const CommissionRun r = commission({});
  ASSERT_EQ(r.rc, 0) << r.report.dump(2) << r.err;
  EXPECT_TRUE(r.report["ok"].get<bool>());
  ASSERT_EQ(r.report["nodes"].size(), 18u);
  for (const auto& n : r.report["nodes"]) {
    EXPECT_EQ(n["stage"], "running");
    EXPECT_EQ(n["mode_display"], 8);
    EXPECT_EQ(n["identity"]["vendor"], sim::kSimDriveVendor);
    EXPECT_EQ(n["identity"]["device_type"], sim::kSimDriveDeviceType);
    EXPECT_GT(n["objects_written"].get<int>(), 20);
    EXPECT_EQ(n["objects_verified"].get<int>() + 4, n["objects_written"].get<int>());  // PDO COB-IDs and counts twice
    EXPECT_NEAR(n["heartbeat_ms"].get<double>(), 50.0, 5.1);  // 0.2 s timeout / 4, on 5 ms cycles
    EXPECT_NEAR(n["factor"]["feed"][0].get<double>() / n["factor"]["feed"][1].get<double>(),
                n["factor"]["counts_per_rad"].get<double>() * 2 * 3.14159265358979, 0.5);
    EXPECT_TRUE(n["errors"].empty());
  }
}

class CommissionRefuses : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(CommissionRefuses, TheMisbehavingDriveByName) {
  const auto [kind, what] = GetParam();
  const CommissionRun r = commission({std::string("robot2:3:") + kind});
  ASSERT_EQ(r.rc, 1) << r.err;
  EXPECT_FALSE(r.report["ok"].get<bool>());
  int failing = 0;
  for (const auto& n : r.report["nodes"]) {
    if (n["errors"].empty()) continue;
    ++failing;
    EXPECT_EQ(n["robot"], "robot2");
    EXPECT_EQ(n["axis"], 3);
    EXPECT_EQ(n["node"], 3);
    const std::string e = n["errors"][0];
    EXPECT_NE(e.find(what), std::string::npos) << e;
  }
  EXPECT_EQ(failing, 1);
}

INSTANTIATE_TEST_SUITE_P(Kinds, CommissionRefuses,
                         ::testing::Values(std::make_pair("wrong-identity", "object 0x1018:02: wrong identity"),
                                           std::make_pair("abort-writes", "object 0x1400:01: SDO abort"),
                                           std::make_pair("no-bootup", "no boot-up message"),
                                           std::make_pair("no-csp", "object 0x6502:00: cyclic synchronous")));

TEST(Commission, BadFaultSpecsAreRefusedSayingWhy) {
  EXPECT_THROW(parse_sim_drive_fault_spec("robot2:9:no-csp"), std::runtime_error);
  EXPECT_THROW(parse_sim_drive_fault_spec("robot2:3:bogus"), std::runtime_error);
  EXPECT_THROW(parse_sim_drive_fault_spec("robot2-3"), std::runtime_error);
  const FwConfig config = read_fw_config(data_dir() / "controllers" / "paper-sim.yaml");
  CommissionOptions o;
  o.sim_drive_faults.push_back(parse_sim_drive_fault_spec("robot9:3:no-csp"));
  std::ostringstream out, err;
  EXPECT_EQ(commission_main(config, o, out, err), 2);
  EXPECT_NE(err.str().find("no robot 'robot9'"), std::string::npos) << err.str();
}

}  // namespace
}  // namespace coweld::fw
