// fuzz_point_cloud: the point-cloud readers of the workspace map (host/map/point_cloud.cpp):
// PCD (ASCII and binary), PLY (ASCII and binary little endian) and XYZ text. The first byte
// picks the format, the rest is the file. Readers throw std::runtime_error on a bad file
// (fine: caught); anything else is a bug. Invariant: a cloud that was read, when its points are
// finite, is written as binary PCD and PLY and as XYZ and read back as the same points (to
// float32 for the binary forms, 9 significant digits for XYZ).
#include "host/map/point_cloud.hpp"
#include "tests/fuzz/scratch_file.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_point_cloud: invariant broken: %s\n", what);
  std::abort();
}

bool same(const coweld::PointCloud& a, const coweld::PointCloud& b, double rel) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int j = 0; j < 3; ++j) {
      const double x = a[i](j), y = b[i](j);
      if (std::abs(x - y) > rel * std::max(std::abs(x), 1e-30)) return false;
    }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  if (size < 1) return 0;
  static const char* const kNames[] = {"in.pcd", "in.ply", "in.xyz"};
  const auto file = fuzz::write_scratch(kNames[data[0] % 3], data + 1, size - 1);
  PointCloud cloud;
  try {
    cloud = read_point_cloud(file);
  } catch (const std::exception&) {
    return 0;
  }
  if (cloud.empty()) return 0;
  for (const Vec3& p : cloud)
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > 1e30) return 0;
  PointCloud as_float = cloud;
  for (Vec3& p : as_float)
    for (int j = 0; j < 3; ++j) p(j) = static_cast<double>(static_cast<float>(p(j)));
  try {
    const auto pcd = fuzz::scratch_dir() / "out.pcd";
    write_pcd(pcd, cloud, true);
    if (!same(read_pcd(pcd), as_float, 0)) broken("binary PCD round trip changed the points");
    const auto ply = fuzz::scratch_dir() / "out.ply";
    write_ply(ply, cloud, true);
    if (!same(read_ply(ply), as_float, 0)) broken("binary PLY round trip changed the points");
    const auto xyz = fuzz::scratch_dir() / "out.xyz";
    write_xyz(xyz, cloud);
    if (!same(read_xyz(xyz), cloud, 1e-8)) broken("XYZ round trip changed the points");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_point_cloud: a cloud read could not be written and read again: %s\n", e.what());
    std::abort();
  }
  return 0;
}
