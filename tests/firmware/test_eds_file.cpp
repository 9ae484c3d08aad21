// The drives' EDS (CiA 306) against what the controller writes and reads at bring-up: an EDS
// written from the simulated drive's own object dictionary agrees with the paper cell's
// configuration; one with an object missing, read-only or of another type is refused at load
// naming the config key, the object and the EDS line; the EDS gives the expected identity.
#include "board/sim/sim_cia402_drive.hpp"
#include "common/files/data_paths.hpp"
#include "firmware/app/eds_file.hpp"
#include "firmware/app/fw_config.hpp"
#include "support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace coweld::fw {
namespace {

namespace fs = std::filesystem;

const char* access_text(sim::ObjAccess a) {
  switch (a) {
    case sim::ObjAccess::kRo: return "ro";
    case sim::ObjAccess::kRw: return "rw";
    case sim::ObjAccess::kWo: return "wo";
    case sim::ObjAccess::kConst: return "const";
  }
  return "?";
}

/// An EDS as a vendor's tool would write it, of the simulated servo's dictionary; `edit` may
/// change an object's lines (key "1234sub1") before writing.
std::string sim_drive_eds(const std::string& skip = "", const std::string& access_override = "",
                          const std::string& type_override = "") {
  const sim::SimCia402Drive drive{sim::SimDriveConfig{}};
  const sim::SimObjectDictionary& od = drive.dictionary();
  std::ostringstream o;
  o << "[FileInfo]\nFileName=sim.eds\nFileVersion=1\n\n[DeviceInfo]\nVendorName=coweld\nVendorNumber=0x"
    << std::hex << sim::kSimDriveVendor << "\nProductNumber=0x" << sim::kSimDriveProduct << std::dec
    << "\n\n; a comment\n";
  std::uint16_t last_index = 0;
  for (std::size_t i = 0; i < od.size(); ++i) {
    const sim::OdEntry& e = od.entry(i);
    char name[24];
    const bool has_subs = od.find(e.index, 1) != nullptr || (e.sub == 0 && od.find(e.index, 2) != nullptr);
    if (has_subs) {
      if (e.index != last_index) {
        std::snprintf(name, sizeof name, "%04X", e.index);
        o << "[" << name << "]\nParameterName=object " << name << "\nObjectType=0x9\n\n";
      }
      std::snprintf(name, sizeof name, "%04Xsub%X", e.index, e.sub);
    } else {
      std::snprintf(name, sizeof name, "%04X", e.index);
    }
    last_index = e.index;
    if (name == skip) continue;
    char type[8];
    std::snprintf(type, sizeof type, "0x%04X", cia402::cia306_type(e.type));
    o << "[" << name << "]\nParameterName=p\nObjectType=0x7\nDataType="
      << (name == type_override ? "0x0007" : type) << "\nAccessType="
      << (name == access_override ? "ro" : access_text(e.access)) << "\nDefaultValue=0\nPDOMapping=0\n\n";
  }
  return o.str();
}

struct EdsCase : ::testing::Test {
  test::TempDir dir{"coweld-eds"};

  /// paper-sim.yaml in a temporary folder with robot2's drives described by `eds_text`.
  fs::path config_with(const std::string& eds_text) {
    std::ofstream(dir.path() / "sim.eds") << eds_text;
    std::ifstream in(data_dir() / "controllers" / "paper-sim.yaml");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string s = ss.str();
    const std::string cell = "cell: paper.yaml";
    s.replace(s.find(cell), cell.size(), "cell: " + (data_dir() / "cells" / "paper.yaml").string());
    // robot2's identity line becomes its EDS (the second drives section).
    const std::string id = "identity: {vendor: 0x000C0E1D, product: 0x00000402}";
    const auto first = s.find(id);
    const auto second = s.find(id, first + 1);
    s.replace(second, id.size(), "eds: sim.eds");
    const fs::path p = dir.path() / "controller.yaml";
    std::ofstream(p) << s;
    return p;
  }
};

TEST_F(EdsCase, TheSimulatedDrivesEdsAgreesAndGivesTheIdentity) {
  const FwConfig c = read_fw_config(config_with(sim_drive_eds()));
  ASSERT_TRUE(c.robots[1].drives.eds);
  EXPECT_EQ(c.robots[1].drives.identity.vendor, sim::kSimDriveVendor);
  EXPECT_EQ(c.robots[1].drives.identity.product, sim::kSimDriveProduct);
  const EdsFile eds = read_eds_file(dir.path() / "sim.eds");
  ASSERT_NE(eds.find(0x60C2, 1), nullptr);
  EXPECT_TRUE(eds.find(0x60C2, 1)->writable());
  EXPECT_EQ(eds.find(0x6041, 0)->access, "ro");
  EXPECT_EQ(eds.find(0x1400, 0)->data_type, cia402::cia306_type(cia402::ObjType::kU8));  // [1400sub0]
}

std::string refusal(EdsCase& t, const std::string& eds) {
  try {
    (void)read_fw_config(t.config_with(eds));
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST_F(EdsCase, AMissingObjectIsRefusedByName) {
  const std::string e = refusal(*this, sim_drive_eds("60C2sub1"));
  EXPECT_NE(e.find("robots[1].drives.eds"), std::string::npos) << e;
  EXPECT_NE(e.find("0x60C2:01 is not in sim.eds: the controller writes it"), std::string::npos) << e;
}

TEST_F(EdsCase, AReadOnlyObjectTheControllerWritesIsRefused) {
  const std::string e = refusal(*this, sim_drive_eds("", "6065"));
  EXPECT_NE(e.find("0x6065:00 is ro in sim.eds (line "), std::string::npos) << e;
  EXPECT_NE(e.find("the controller writes it"), std::string::npos) << e;
}

TEST_F(EdsCase, AnotherDataTypeIsRefused) {
  const std::string e = refusal(*this, sim_drive_eds("", "", "6060"));
  EXPECT_NE(e.find("0x6060:00 is UNSIGNED32 in sim.eds"), std::string::npos) << e;
  EXPECT_NE(e.find("a INTEGER8"), std::string::npos) << e;
}

TEST_F(EdsCase, AFileThatIsNotAnEdsIsRefused) {
  EXPECT_NE(refusal(*this, "[FileInfo]\nFileName=x\n").find("not an EDS"), std::string::npos);
  EXPECT_NE(refusal(*this, "[1000]\nDataType=0x0007\nthis line is not ini\n").find("sim.eds:3"), std::string::npos);
  EXPECT_NE(refusal(*this, "[1000]\nDataType=seven\n").find("DataType 'seven' is not a number"), std::string::npos);
}

}  // namespace
}  // namespace coweld::fw
