#pragma once
// The shipped board configuration (data/controllers/paper-linux.yaml) with its F/T sensors'
// addresses moved from the cell's 192.168.1.x to loopback (127.0.0.x, where nothing answers):
// a test that runs the preflight's or the controller's sensor checks on it must never send a
// datagram out of this machine (tests run in the default network namespace).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace coweld::test {

inline void copy_with_loopback_sensors(const std::filesystem::path& from, const std::filesystem::path& to) {
  std::ifstream in(from);
  if (!in) throw std::runtime_error("cannot read " + from.string());
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const std::string cell_net = "192.168.1.";
  const std::string loopback = "127.0.0.";
  for (std::size_t at = text.find(cell_net); at != std::string::npos; at = text.find(cell_net, at)) {
    text.replace(at, cell_net.size(), loopback);
    at += loopback.size();
  }
  std::ofstream(to) << text;
}

}  // namespace coweld::test
