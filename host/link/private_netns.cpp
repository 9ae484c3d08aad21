#include "host/link/private_netns.hpp"

#include <sched.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace coweld::link {

bool enter_private_netns(std::string& why) {
  if (::unshare(CLONE_NEWNET) != 0) {
    why = std::string("unshare(CLONE_NEWNET): ") + std::strerror(errno) + " (needs root or CAP_SYS_ADMIN)";
    return false;
  }
  // A fresh namespace: raise lo (its multicast route makes udpm stay on it). iproute2 is one
  // of the project's packages; netlink by hand would be a page of code for two settings.
  if (std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") != 0) {
    why = "in the private namespace: 'ip link set lo up && ip route add 224.0.0.0/4 dev lo' failed";
    return false;
  }
  // The namespace starts with the stock socket buffer limit; udpm's 256 KiB chunks need more.
  if (std::system("sysctl -q -w net.core.rmem_max=4194304 >/dev/null 2>&1") != 0) {
    // Not fatal: older kernels keep rmem_max global; the uploader then relies on retries.
  }
  return true;
}

}  // namespace coweld::link
