#pragma once
// The readers of files take a path: the fuzz input is written to a scratch file of this
// process (under the temporary directory, one folder per process so that parallel jobs do not
// share it), named as the reader expects, and read from there.

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace coweld::fuzz {

inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("coweld-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

/// `data` written to scratch_dir()/relative (folders made as needed); its path.
inline std::filesystem::path write_scratch(const std::string& relative, const std::uint8_t* data, std::size_t size) {
  const auto p = scratch_dir() / relative;
  std::filesystem::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", p.c_str());
    std::abort();
  }
  return p;
}

}  // namespace coweld::fuzz
