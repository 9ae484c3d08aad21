#pragma once
// A private network namespace for this process (Linux, needs CAP_SYS_ADMIN, e.g. root): after
// enter_private_netns() the process has its own loopback, up, with the multicast route on it,
// and no other interface. LCM's udpm traffic then never leaves the process's namespace, which
// is how `coweld demo` and the two-process tests run udpm on shared machines (DEVELOPERS:
// never send multicast from the default namespace). Call it before any thread is started
// (unshare applies to the calling thread; threads made afterwards inherit it).

#include <string>

namespace coweld::link {

/// True when the process is now in a fresh namespace with lo up and 224.0.0.0/4 routed to
/// it; false with the reason in `why` (nothing changed if unshare itself failed).
bool enter_private_netns(std::string& why);

/// The udpm URL used inside such a namespace (TTL 0, 4 MiB receive buffer).
inline constexpr const char* kPrivateUdpmUrl = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";

}  // namespace coweld::link
