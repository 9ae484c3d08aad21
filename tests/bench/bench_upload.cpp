// Job upload over LCM udpm: a 10 MB job (a real, valid one from encode_job) uploaded in
// 256 KiB chunks with 1 % of the chunks dropped, host and controller in one process on two LCM
// instances, inside a private network namespace made by this process (multicast never leaves
// its own lo; the default namespace sees nothing). Goal: <= 2 s per upload.
//
//   coweld_bench_upload [--runs N] [--mb SIZE] [--chunk KIB] [--window KIB] [--loss FRACTION]
//                       [--rcvbuf BYTES]
// --rcvbuf: LCM's recv_buf_size for the controller's socket (default 4 MiB; 0: the plain
// URL). A 256 KiB chunk does not fit a stock 208 KiB UDP receive buffer when the receiving
// thread is slow to run, so the controller needs a bigger one (net.core.rmem_max >= it).
#include "common/signing.hpp"
#include "firmware/command_verifier.hpp"
#include "firmware/job_receiver.hpp"
#include "firmware/link_server.hpp"
#include "host/link/job_uploader.hpp"
#include "tests/unit/link_test_job.hpp"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sched.h>
#include <string>
#include <thread>
#include <vector>

using namespace coweld;

int main(int argc, char** argv) {
  int runs = 5;
  double mb = 10.0;
  std::size_t chunk_kib = 256;
  double loss = 0.01;
  std::size_t window_kib = link::UploadOptions{}.window / 1024;
  long rcvbuf = 4l << 20;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--runs") runs = std::atoi(argv[i + 1]);
    else if (a == "--mb") mb = std::atof(argv[i + 1]);
    else if (a == "--chunk") chunk_kib = static_cast<std::size_t>(std::atol(argv[i + 1]));
    else if (a == "--loss") loss = std::atof(argv[i + 1]);
    else if (a == "--window") window_kib = static_cast<std::size_t>(std::atol(argv[i + 1]));
    else if (a == "--rcvbuf") rcvbuf = std::atol(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: %s [--runs N] [--mb SIZE] [--chunk KIB] [--window KIB] [--loss F] "
                           "[--rcvbuf BYTES]\n", argv[0]);
      return 2;
    }
  }

  const auto t_job = std::chrono::steady_clock::now();
  const std::vector<std::uint8_t> job =
      test::make_link_test_job_bytes(static_cast<std::size_t>(mb * 1e6));
  std::printf("job: %zu bytes (encode_job, %.2f s)\n", job.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_job).count());

  if (::unshare(CLONE_NEWNET) != 0) {
    std::printf("SKIP: cannot make a private network namespace (%s); nothing was sent\n",
                std::strerror(errno));
    return 0;
  }
  if (std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") != 0) {
    std::printf("SKIP: cannot set up lo in the private namespace\n");
    return 0;
  }
  const std::string url = "udpm://239.255.76.67:7667?ttl=0";
  const std::string controller_url =
      rcvbuf > 0 ? url + "&recv_buf_size=" + std::to_string(rcvbuf) : url;
  lcm::LCM host(url);
  lcm::LCM controller(controller_url);
  if (!host.good() || !controller.good()) {
    std::printf("SKIP: LCM udpm not usable in the namespace\n");
    return 0;
  }

  const KeyPair key = generate_key_pair();
  ReplayGuard guard;
  std::vector<std::uint8_t> buffer(32u << 20);  // fw_config's default job_capacity
  fw::JobReceiver rx(buffer, key.public_key, guard);
  fw::CommandVerifier verifier(key.public_key, guard);
  fw::LinkServer server(controller, rx, verifier);

  std::vector<double> times;
  bool all_ok = true;
  std::size_t dropped_total = 0;
  for (int run = 0; run < runs; ++run) {
    link::UploadOptions o;
    o.chunk_size = chunk_kib * 1024;
    o.window = window_kib * 1024;
    o.chunk_loss = loss;
    o.loss_seed = 1000 + static_cast<std::uint64_t>(run);
    o.ack_timeout = std::chrono::milliseconds(1000);
    link::JobUploader up(host, key.secret_key, o);
    // The controller's comms thread runs only during the upload, so that the buffer can be
    // checked and cleared between runs without racing it.
    rx.release();
    std::fill(buffer.begin(), buffer.end(), std::uint8_t{0});
    std::atomic<bool> stop{false};
    std::thread comms([&] {
      while (!stop.load()) server.handle(20);
    });
    const link::UploadResult r = up.upload(job, static_cast<std::uint64_t>(run) + 1);
    stop = true;
    comms.join();
    const bool same = rx.job().valid() &&
                      std::equal(job.begin(), job.end(), rx.job().bytes().begin(),
                                 rx.job().bytes().end());
    all_ok = all_ok && r.accepted() && same;
    dropped_total += r.chunks_dropped;
    times.push_back(r.seconds);
    std::printf("run %d: %s%s, %.3f s, %.1f MB/s, %zu chunks, %zu sent, %zu dropped, "
                "%zu resends, %d rounds, bytes %s\n",
                run + 1, link::to_string(r.outcome), r.accepted() ? "" : (" (" + r.reason + ")").c_str(),
                r.seconds, static_cast<double>(r.bytes) / 1e6 / r.seconds, r.chunk_count,
                r.chunks_sent, r.chunks_dropped, r.resends, r.rounds,
                same ? "identical" : "DIFFER");
  }
  std::sort(times.begin(), times.end());
  const double median = times[times.size() / 2];
  long rmem_max = 0;
  if (std::FILE* f = std::fopen("/proc/sys/net/core/rmem_max", "r")) {
    if (std::fscanf(f, "%ld", &rmem_max) != 1) rmem_max = 0;
    std::fclose(f);
  }
  std::printf("controller URL %s (net.core.rmem_max %ld)\n", controller_url.c_str(), rmem_max);
  std::printf("upload %.1f MB, %zu KiB chunks, %zu KiB window, %.1f %% chunk loss (%zu dropped in all): "
              "median %.3f s, min %.3f s, max %.3f s (goal <= 2 s): %s\n",
              static_cast<double>(job.size()) / 1e6, chunk_kib, window_kib, 100.0 * loss, dropped_total,
              median, times.front(), times.back(),
              all_ok && median <= 2.0 ? "PASS" : (all_ok ? "SLOW" : "FAIL"));
  return all_ok ? 0 : 1;
}
