// fuzz_eds: the EDS reader (firmware/app/eds_file.cpp, an INI file read with inih) and the
// check of the controller's object uses against it. The input is the EDS file. Bad files throw
// std::runtime_error (caught). Invariants: an object the reader lists is found by find() at its
// index and sub-index; check_against_eds never throws on a file that was read.
#include "firmware/app/eds_file.hpp"
#include "tests/fuzz/scratch_file.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <vector>

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_eds: invariant broken: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  const auto file = fuzz::write_scratch("drive.eds", data, size);
  fw::EdsFile eds;
  try {
    eds = fw::read_eds_file(file);
  } catch (const std::exception&) {
    return 0;
  }
  for (const auto& [key, o] : eds.objects) {
    const fw::EdsObject* f = eds.find(key.first, key.second);
    if (f != &o) broken("a listed object is not found at its index and sub-index");
  }
  static const std::vector<fw::EdsUse> uses = {
      {0x1000, 0, cia402::ObjType::kU32, false}, {0x1017, 0, cia402::ObjType::kU16, true},
      {0x6040, 0, cia402::ObjType::kU16, true},  {0x6041, 0, cia402::ObjType::kU16, false},
      {0x6060, 0, cia402::ObjType::kI8, true},   {0x6064, 0, cia402::ObjType::kI32, false},
      {0x607A, 0, cia402::ObjType::kI32, true},  {0x1018, 1, cia402::ObjType::kU32, false}};
  try {
    (void)fw::check_against_eds(eds, uses);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_eds: check_against_eds threw on a file that was read: %s\n", e.what());
    std::abort();
  }
  return 0;
}
