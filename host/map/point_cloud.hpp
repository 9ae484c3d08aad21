#pragma once
// Point clouds for the workspace map: readers and writers for PCD (ASCII and binary, fields
// x y z as float or double, other fields skipped), PLY (ASCII and binary little endian, vertex
// properties x y z, other properties skipped) and XYZ text (three numbers a line, '#' comments).
// Host side: errors throw std::runtime_error naming the file and the line (text) or byte
// offset (binary) where the problem is.

#include "common/math/se3.hpp"

#include <cstddef>
#include <filesystem>
#include <vector>

namespace coweld {

using PointCloud = std::vector<Vec3>;  // m, in the frame the scan was taken in

/// By extension: .pcd, .ply, .xyz (also .txt).
PointCloud read_point_cloud(const std::filesystem::path& file);
PointCloud read_pcd(const std::filesystem::path& file);
PointCloud read_ply(const std::filesystem::path& file);
PointCloud read_xyz(const std::filesystem::path& file);

/// Writers (float32 for the binary forms, 9 significant digits for text).
void write_pcd(const std::filesystem::path& file, const PointCloud& cloud, bool binary);
void write_ply(const std::filesystem::path& file, const PointCloud& cloud, bool binary);
void write_xyz(const std::filesystem::path& file, const PointCloud& cloud);

/// A synthetic scan of the axis-aligned box [lo, hi] from a sensor outside it: about n points
/// on a regular grid over the faces the sensor sees (in proportion to their areas), i.e. the
/// end points a depth sensor's rays would hit. For tests and benchmarks of the map.
PointCloud scan_box(const Vec3& lo, const Vec3& hi, const Vec3& sensor, std::size_t n);

}  // namespace coweld
