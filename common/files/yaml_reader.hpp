#pragma once
// A small validating layer over yaml-cpp for the robot and cell files. Every value carries the
// file it came from, its position and its full key path, so that any error can say exactly
// where it is: `data/cells/paper.yaml:42:7: cell.robots[1].base.position: expected 3 numbers,
// got 2`. Host-side only (allocates, throws FileError).
//
// Conventions the readers enforce: keys ending in `_deg` hold degrees, everything else is SI;
// a number must be a plain (unquoted) finite YAML scalar; maps reject unknown and duplicate
// keys (allow_keys), so a typo never silently falls back to a default.

#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"

#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace coweld {

/// A problem in a data file. what() is "FILE:LINE:COLUMN: KEY: MESSAGE" (LINE and COLUMN
/// 1-based; left out when unknown, KEY left out when empty).
class FileError : public std::runtime_error {
 public:
  FileError(std::string file, int line, int column, std::string key, std::string message);

  const std::string& file() const noexcept { return file_; }
  int line() const noexcept { return line_; }      // 1-based, 0 when unknown
  int column() const noexcept { return column_; }  // 1-based, 0 when unknown
  const std::string& key() const noexcept { return key_; }
  const std::string& message() const noexcept { return message_; }

 private:
  std::string file_;
  int line_ = 0;
  int column_ = 0;
  std::string key_;
  std::string message_;
};

/// One node of a parsed file together with where it is. Cheap to copy (yaml-cpp nodes share).
class YamlValue {
 public:
  /// Parses a whole file; `root` names the top level in key paths ("cell", "robot").
  /// Unreadable files and malformed YAML throw FileError (with the parser's position).
  static YamlValue load_file(const std::filesystem::path& file, const std::string& root);
  /// The same for text in memory; `file` is only used in messages.
  static YamlValue parse(const std::string& text, const std::string& file, const std::string& root);

  const std::string& file() const noexcept { return file_; }
  const std::string& path() const noexcept { return path_; }
  const YAML::Node& node() const noexcept { return node_; }
  int line() const noexcept { return line_; }      // 1-based
  int column() const noexcept { return column_; }  // 1-based

  /// Throws FileError at this value.
  [[noreturn]] void fail(const std::string& message) const;

  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  bool is_scalar() const { return node_.IsScalar(); }
  bool is_null() const { return node_.IsNull() || !node_.IsDefined(); }

  // --- maps -------------------------------------------------------------------------------
  /// Requires a map whose keys are all in `keys` (and none repeated); names the offender.
  void allow_keys(std::initializer_list<std::string_view> keys) const;
  bool has(std::string_view key) const;
  /// A required key (its absence is reported at this map).
  YamlValue at(std::string_view key) const;
  /// An optional key; a key present with an empty value counts as present.
  std::optional<YamlValue> find(std::string_view key) const;

  // --- sequences --------------------------------------------------------------------------
  /// The items of a sequence; the count must lie in [min_count, max_count].
  std::vector<YamlValue> items(std::size_t min_count = 0,
                               std::size_t max_count = static_cast<std::size_t>(-1)) const;

  // --- scalars ----------------------------------------------------------------------------
  double number() const;                          // finite
  double number_in(double lo, double hi) const;   // lo <= x <= hi
  double positive() const;                        // x > 0
  double non_negative() const;                    // x >= 0
  long long integer() const;
  long long integer_in(long long lo, long long hi) const;
  bool boolean() const;
  std::string text() const;                       // any scalar, non-empty
  /// A text that must be one of `choices`.
  std::string choice(std::initializer_list<std::string_view> choices) const;
  /// A sequence of exactly n numbers.
  std::vector<double> numbers(std::size_t n) const;
  Vec3 vec3() const;
  Vec6 vec6() const;
  Joints joints() const;

 private:
  YamlValue(YAML::Node node, std::string file, std::string path, int line, int column);
  YamlValue child(const YAML::Node& node, std::string path, const YAML::Node& fallback,
                  bool key_fallback) const;
  void require_map() const;
  void require_sequence() const;
  void require_scalar(const char* what) const;

  YAML::Node node_;
  std::string file_;
  std::string path_;
  int line_ = 0;
  int column_ = 0;
};

// --- readers shared by the robot and cell files ---------------------------------------------

/// Angles under `<key>_deg` (degrees) or `<key>` (radians); exactly one of the two must be
/// present, n values. Returned in radians.
std::vector<double> read_angles(const YamlValue& map, std::string_view key, std::size_t n);
/// The same, but absent is allowed (returns nullopt).
std::optional<std::vector<double>> find_angles(const YamlValue& map, std::string_view key,
                                               std::size_t n);
/// One angle under `<key>_deg` or `<key>`, required. Radians.
double read_angle(const YamlValue& map, std::string_view key);
std::optional<double> find_angle(const YamlValue& map, std::string_view key);

/// A pose map {position: [x, y, z] (m), rpy_deg: [r, p, y] or rpy: [...] (rad)} and nothing
/// else; both keys optional (zero). R = Rz(yaw) Ry(pitch) Rx(roll), see rpy() in se3.hpp.
Pose read_pose(const YamlValue& map);
/// The same fields read from a map that also holds other keys (the caller checks the keys).
Pose read_pose_fields(const YamlValue& map);

/// The text of a required key that must be `expected` (file format tags).
void require_format(const YamlValue& root, std::string_view expected);

}  // namespace coweld
