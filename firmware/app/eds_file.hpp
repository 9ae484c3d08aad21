#pragma once
// A drive's electronic data sheet (CiA 306 EDS, an INI file) as far as the controller's
// configuration needs it: which objects exist, their data type and access, and the identity
// the device info section gives. Read with Debian's libinih. Start-up code: throws
// std::runtime_error naming the file and line.
//
// Objects: "[1017]" is index 0x1017 (sub 0 of a VAR); "[1400sub2]" is sub 2 of a RECORD or
// ARRAY whose "[1400]" section has ObjectType 0x8/0x9; names are hexadecimal without 0x, in
// any case. Keys used: DataType (0x0005 UNSIGNED8 ... 0x0007 UNSIGNED32, 0x0002 INTEGER8 ...),
// AccessType (ro, wo, rw, rwr, rww, const), ParameterName; [DeviceInfo] VendorNumber,
// ProductNumber, RevisionNumber.

#include "common/fieldbus/drive_setup.hpp"

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace coweld::fw {

struct EdsObject {
  std::uint16_t data_type = 0;  // CiA 306 number, 0 = not given
  std::string access;           // lower case as written, "" = not given
  std::string name;
  int line = 0;                 // of its section header
  bool readable() const { return access == "ro" || access == "rw" || access == "rwr" || access == "rww" || access == "const"; }
  bool writable() const { return access == "rw" || access == "wo" || access == "rwr" || access == "rww"; }
};

struct EdsFile {
  std::filesystem::path file;
  std::map<std::pair<std::uint16_t, std::uint8_t>, EdsObject> objects;
  std::uint32_t vendor = 0;    // [DeviceInfo] VendorNumber, 0 = not given
  std::uint32_t product = 0;   // ProductNumber
  std::uint32_t revision = 0;  // RevisionNumber

  const EdsObject* find(std::uint16_t index, std::uint8_t sub) const;
};

EdsFile read_eds_file(const std::filesystem::path& file);

/// One object of the controller's: what it does with it (for the messages).
struct EdsUse {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  cia402::ObjType type = cia402::ObjType::kU32;
  bool write = false;
};

/// Every problem of `uses` against `eds`, one sentence each ("0x60C2:01 is not in drive.eds",
/// "0x6065:00 is ro in drive.eds (line 212): the controller writes it", "0x6060:00 is
/// UNSIGNED8 (0x0005) in drive.eds (line 301), the controller writes an i8"). Empty: agrees.
std::vector<std::string> check_against_eds(const EdsFile& eds, const std::vector<EdsUse>& uses);

}  // namespace coweld::fw
