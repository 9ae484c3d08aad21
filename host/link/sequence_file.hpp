#pragma once
// Host: the persistent signing sequence number. Every signed commit or command must carry a
// number above the last one the controller accepted, across runs of the CLI, so the last
// number used is kept in a file (by convention beside the secret key: beside(key_file)).
// next() writes the new number durably (temporary file, fsync, rename) before returning it,
// under an exclusive lock, so two CLI runs never sign with the same number.

#include <cstdint>
#include <filesystem>

namespace coweld::link {

class SequenceFile {
 public:
  explicit SequenceFile(std::filesystem::path path) : path_(std::move(path)) {}

  /// "<secret key file>.seq".
  static std::filesystem::path beside(const std::filesystem::path& key_file);

  /// The last number handed out (0 if the file does not exist yet). Throws on a damaged file.
  [[nodiscard]] std::uint64_t last() const;

  /// last() + 1, stored before it is returned. Throws std::runtime_error naming the file.
  std::uint64_t next();

  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace coweld::link
