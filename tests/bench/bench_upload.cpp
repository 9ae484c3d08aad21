// Job upload over LCM udpm: a 10 MB job (a real, valid one from encode_job) uploaded in
// 256 KiB chunks with 1 % of the chunks dropped, host and controller in one process on two LCM
// instances, inside a private network namespace made by this process (multicast never leaves
// its own lo; the default namespace sees nothing). Goal: <= 2 s per upload.
// First, without any network: the cost of the signed begin for a paper-size job (8.8 MB in
// 64 KiB chunks): the host building it (a digest per chunk + signing), the controller
// checking it (table hash + Ed25519 verify), and the per-chunk digest check every chunk then
// goes through, in MB/s (CRC-32 and the commit's whole-file BLAKE2b-256 beside it).
//
//   coweld_bench_upload [--runs N] [--mb SIZE] [--chunk KIB] [--window KIB] [--loss FRACTION]
//                       [--rcvbuf BYTES] [--begin-mb SIZE] [--begin-chunk KIB]
// --rcvbuf: LCM's recv_buf_size for the controller's socket (default 4 MiB; 0: the plain
// URL). A 256 KiB chunk does not fit a stock 208 KiB UDP receive buffer when the receiving
// thread is slow to run, so the controller needs a bigger one (net.core.rmem_max >= it).
#include "common/rt/crc32.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "firmware/link/answer_signer.hpp"
#include "firmware/link/command_verifier.hpp"
#include "firmware/link/job_receiver.hpp"
#include "firmware/link/link_server.hpp"
#include "host/link/job_uploader.hpp"
#include "host/link/signed_messages.hpp"
#include "tests/support/link_test_job.hpp"
#include "tests/support/test_cell.hpp"
#include "host/job/job_codec.hpp"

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

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Median of `reps` timings of f().
template <class F>
double median_seconds(int reps, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(seconds_since(t0));
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// The begin's cost, host and controller side, and the per-chunk checks' throughput.
bool begin_cost(double mb, std::size_t chunk_kib) {
  const std::vector<std::uint8_t> job = test::make_link_test_job_bytes(static_cast<std::size_t>(mb * 1e6));
  const std::size_t chunk = chunk_kib * 1024;
  const std::size_t count = (job.size() + chunk - 1) / chunk;
  const KeyPair key = generate_key_pair();
  const auto chunk_of = [&](std::size_t i) {
    return std::span<const std::uint8_t>(job).subspan(i * chunk,
                                                      std::min(chunk, job.size() - i * chunk));
  };
  constexpr int reps = 15;
  coweld_lcm::job_begin_t msg;
  const double t_make = median_seconds(reps, [&] { msg = link::make_begin(test::test_cell(), job, 7, chunk, 1, key.secret_key); });

  ReplayGuard guard;
  std::vector<std::uint8_t> buffer(job.size());
  fw::JobReceiver rx(buffer, key.public_key, guard);
  link::BeginView v;
  v.cell = test::test_cell();
  v.upload_id = 7;
  v.total_size = job.size();
  v.chunk_size = static_cast<std::uint32_t>(chunk);
  v.count = static_cast<std::uint32_t>(count);
  v.digests = msg.digests;
  std::memcpy(v.signature.data(), msg.signature, v.signature.size());
  fw::UploadAck ack;
  std::uint64_t seq = 0;
  bool ok = true;
  // The same begin with the next sequence number, signed as the host would.
  const auto next_begin = [&] {
    ++seq;
    v.sequence = seq;
    const Signature s = sign(link::begin_message(test::test_cell(), 7, job.size(), v.chunk_size, v.count, seq,
                                                 link::table_digest(msg.digests)),
                             key.secret_key);
    std::memcpy(v.signature.data(), s.data(), s.size());
  };
  // on_begin alone (the signing is the host's, outside the timing), a fresh sequence each.
  std::vector<double> only;
  for (int i = 0; i < reps; ++i) {
    next_begin();
    rx.release();
    const auto t0 = std::chrono::steady_clock::now();
    ok = ok && rx.on_begin(v, ack) == fw::BeginStatus::kStarted;
    only.push_back(seconds_since(t0));
  }
  std::sort(only.begin(), only.end());
  const link::BeginMessage vm = link::begin_message(test::test_cell(), 7, 1, 1, 1, 1, Digest{});
  const Signature vs = sign(vm, key.secret_key);
  bool verified = true;
  const double t_verify = median_seconds(reps, [&] { verified = verified && verify(vm, vs, key.public_key); });
  ok = ok && verified;

  std::uint8_t sink = 0;
  const double t_digest = median_seconds(reps, [&] {
    for (std::size_t i = 0; i < count; ++i) sink ^= link::chunk_digest(chunk_of(i))[0];
  });
  std::uint32_t crc_sink = 0;
  const double t_crc = median_seconds(reps, [&] {
    for (std::size_t i = 0; i < count; ++i) crc_sink ^= crc32(chunk_of(i));
  });
  const double t_whole = median_seconds(reps, [&] { sink ^= job_digest(job)[0]; });
  // Every chunk through the receiver (CRC + digest + copy), after the begin.
  const double t_chunks = median_seconds(reps, [&] {
    rx.release();
    next_begin();
    ok = ok && rx.on_begin(v, ack) == fw::BeginStatus::kStarted;
    for (std::size_t i = 0; i < count; ++i) {
      link::ChunkView c;
      c.upload_id = 7;
      c.index = static_cast<std::uint32_t>(i);
      c.count = v.count;
      c.chunk_size = v.chunk_size;
      c.total_size = job.size();
      c.offset = i * chunk;
      c.data = chunk_of(i);
      c.crc32 = crc32(c.data);  // (host work, inside the timing: subtract t_crc)
      (void)rx.on_chunk(c);
    }
    ok = ok && rx.state() == fw::UploadState::kComplete;
  });
  const double mbytes = static_cast<double>(job.size()) / 1e6;
  std::printf("begin: %.2f MB job, %zu KiB chunks, %zu chunks, table %zu bytes, message %d bytes\n",
              mbytes, chunk_kib, count, msg.digests.size(), msg.getEncodedSize());
  std::printf("  host make_begin (digest every chunk + sign): %.2f ms\n", 1e3 * t_make);
  std::printf("  controller on_begin (table hash + Ed25519 verify + copy): %.1f us (verify alone %.1f us)\n",
              1e6 * only[only.size() / 2], 1e6 * t_verify);
  std::printf("  per-chunk digest (BLAKE2b-128) of every chunk: %.2f ms, %.0f MB/s\n", 1e3 * t_digest,
              mbytes / t_digest);
  std::printf("  CRC-32 of every chunk: %.2f ms, %.0f MB/s; whole-file BLAKE2b-256 (commit): %.2f ms, %.0f MB/s\n",
              1e3 * t_crc, mbytes / t_crc, 1e3 * t_whole, mbytes / t_whole);
  std::printf("  every chunk through on_chunk (CRC + digest + copy, + host CRC): %.2f ms, %.0f MB/s\n",
              1e3 * t_chunks, mbytes / t_chunks);
  std::printf("  begin + digest check of every chunk: %.2f ms for the job (%s)\n",
              1e3 * (only[only.size() / 2] + t_digest), ok ? "checks ok" : "CHECK FAILED");
  if (sink == 0x5A && crc_sink == 1) std::printf(" \n");  // keep the work observable
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  double mb = 10.0;
  std::size_t chunk_kib = 256;
  double loss = 0.01;
  std::size_t window_kib = link::UploadOptions{}.window / 1024;
  long rcvbuf = 4l << 20;
  double begin_mb = 8.8;
  std::size_t begin_chunk_kib = 64;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--runs") runs = std::atoi(argv[i + 1]);
    else if (a == "--mb") mb = std::atof(argv[i + 1]);
    else if (a == "--chunk") chunk_kib = static_cast<std::size_t>(std::atol(argv[i + 1]));
    else if (a == "--loss") loss = std::atof(argv[i + 1]);
    else if (a == "--window") window_kib = static_cast<std::size_t>(std::atol(argv[i + 1]));
    else if (a == "--rcvbuf") rcvbuf = std::atol(argv[i + 1]);
    else if (a == "--begin-mb") begin_mb = std::atof(argv[i + 1]);
    else if (a == "--begin-chunk") begin_chunk_kib = static_cast<std::size_t>(std::atol(argv[i + 1]));
    else {
      std::fprintf(stderr, "usage: %s [--runs N] [--mb SIZE] [--chunk KIB] [--window KIB] [--loss F] "
                           "[--rcvbuf BYTES] [--begin-mb SIZE] [--begin-chunk KIB]\n", argv[0]);
      return 2;
    }
  }
  const bool begin_ok = begin_cost(begin_mb, begin_chunk_kib);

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
  const KeyPair controller_key = generate_key_pair();  // the controller signs its acks with it
  fw::AnswerSigner signer(controller_key.secret_key, random_u64());
  fw::LinkServer server(controller, test::test_cell(), rx, verifier, signer);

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
    link::JobUploader up(host, test::test_cell(), key.secret_key, controller_key.public_key, o);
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
                "%zu resends, %d rounds, %zu begins, bytes %s\n",
                run + 1, link::to_string(r.outcome), r.accepted() ? "" : (" (" + r.reason + ")").c_str(),
                r.seconds, static_cast<double>(r.bytes) / 1e6 / r.seconds, r.chunk_count,
                r.chunks_sent, r.chunks_dropped, r.resends, r.rounds, r.begins_sent,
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
  return all_ok && begin_ok ? 0 : 1;
}
