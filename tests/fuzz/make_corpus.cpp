// make_corpus OUT_DIR: writes the fuzz targets' seed inputs (OUT_DIR/corpus/<target>/) and the
// reproducers of issue 18's defects (OUT_DIR/regressions/<target>/), from the project's own
// encoders and data files, in the input formats the targets read (each target's header says
// how it reads its input). Run once after a format change and commit the result:
//   build-fuzz/fuzz/make_corpus tests/fuzz
// The signatures in these files are made with keys generated here: the targets generate their
// own, so nothing committed verifies there (the point: the fuzzer cannot sign). A file that
// exists is kept (the signatures differ at every run): delete a folder to write it again.
#include "common/fieldbus/etherdaq_protocol.hpp"
#include "tests/support/test_cell.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "common/rt/crc32.hpp"
#include "host/job/job_codec.hpp"
#include "host/link/signed_messages.hpp"
#include "host/map/point_cloud.hpp"
#include "tests/support/link_test_job.hpp"

#include <coweld_lcm/job_ack_t.hpp>
#include <coweld_lcm/status_request_t.hpp>
#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#ifndef COWELD_FUZZ_DATA_DIR
#error "COWELD_FUZZ_DATA_DIR: the source tree's data folder"
#endif

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;
using namespace coweld;

namespace {

fs::path out_root;

void put(const std::string& kind, const std::string& target, const std::string& name, const Bytes& b) {
  const fs::path p = out_root / kind / target / name;
  if (fs::exists(p)) return;
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}
void seed(const std::string& target, const std::string& name, const Bytes& b) { put("corpus", target, name, b); }
void regression(const std::string& target, const std::string& name, const Bytes& b) { put("regressions", target, name, b); }

Bytes text(const std::string& s) { return Bytes(s.begin(), s.end()); }
Bytes prefixed(std::uint8_t first, const Bytes& rest) {
  Bytes b{first};
  b.insert(b.end(), rest.begin(), rest.end());
  return b;
}
Bytes file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}
template <class T>
Bytes encode(const T& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}
/// fuzz_host_answers' form of a message: channel, 16-bit length, the bytes less the trailing
/// signature field (the target appends and signs it).
void answer(Bytes& out, std::uint8_t channel, Bytes m) {
  m.resize(m.size() - kSignatureSize);
  out.push_back(channel);
  out.push_back(static_cast<std::uint8_t>(m.size()));
  out.push_back(static_cast<std::uint8_t>(m.size() >> 8));
  out.insert(out.end(), m.begin(), m.end());
}

coweld_lcm::status_t a_status() {
  coweld_lcm::status_t s{};
  s.state = 1;
  s.state_name = "Idle";
  s.fault_text = "x";
  s.boot_id = 7;
  s.answer_sequence = 1;
  return s;
}
coweld_lcm::telemetry_t a_telemetry() {
  coweld_lcm::telemetry_t t{};
  t.boot_id = 7;
  t.answer_sequence = 2;
  return t;
}
coweld_lcm::job_ack_t an_ack(std::int64_t id) {
  coweld_lcm::job_ack_t a{};
  a.upload_id = id;
  a.state = 0;
  a.missing_total = 2;
  a.missing_count = 2;
  a.missing = {0, 1};
  a.reason = "";
  a.boot_id = 7;
  a.answer_sequence = 3;
  return a;
}

/// Overwrites the big-endian `width`-byte field after the 4-byte big-endian `marker`.
void patch_after(Bytes& b, std::uint32_t marker, int width, std::uint32_t value) {
  const std::uint8_t m[4] = {static_cast<std::uint8_t>(marker >> 24), static_cast<std::uint8_t>(marker >> 16),
                             static_cast<std::uint8_t>(marker >> 8), static_cast<std::uint8_t>(marker)};
  auto p = std::search(b.begin(), b.end(), m, m + 4) + 4;
  for (int i = width - 1; i >= 0; --i) *p++ = static_cast<std::uint8_t>(value >> (8 * i));
}

void job_and_link() {
  const Bytes job_a = encode_job(test::make_link_test_job(3, 1));
  const Bytes job_b = encode_job(test::make_link_test_job(5, 2));
  seed("fuzz_job_view", "job-3-samples", job_a);
  seed("fuzz_job_view", "job-5-samples", job_b);
  Bytes bad_crc = job_a;
  bad_crc[bad_crc.size() - 1] ^= 0xFF;
  seed("fuzz_job_view", "job-bad-crc", bad_crc);

  const KeyPair host = generate_key_pair();
  const auto begin = link::make_begin(coweld::test::test_cell(), job_a, 1, 1000, 1, host.secret_key);
  seed("fuzz_link_messages", "begin", prefixed(0, encode(begin)));
  link::ChunkView c;
  c.upload_id = 1;
  c.count = static_cast<std::uint32_t>((job_a.size() + 999) / 1000);
  c.chunk_size = 1000;
  c.total_size = job_a.size();
  c.data = std::span<const std::uint8_t>(job_a).first(1000);
  c.crc32 = crc32(c.data);
  Bytes wire;
  link::encode_chunk(c, wire);
  seed("fuzz_link_messages", "chunk", prefixed(1, wire));
  seed("fuzz_link_messages", "commit", prefixed(2, encode(link::make_commit(coweld::test::test_cell(), job_a, 1, 1, host.secret_key))));
  seed("fuzz_link_messages", "command-start", prefixed(3, encode(link::make_command(coweld::test::test_cell(), CommandKind::kStart, 2, 0, &host.secret_key))));
  seed("fuzz_link_messages", "command-stop-unsigned", prefixed(3, encode(link::make_command(coweld::test::test_cell(), CommandKind::kStop, 3, 0, nullptr))));
  coweld_lcm::status_request_t rq{};
  rq.nonce = 12345;
  seed("fuzz_link_messages", "status-request", prefixed(4, encode(rq)));
  // The controller's own answers (fields read in order, fuzz_link_messages.cpp): a status in
  // Fault with a joint-limit cause, a telemetry of three robots.
  Bytes status_fields(160, 0);
  status_fields[16] = 6;  // state
  status_fields[17] = 3;  // fault kind
  seed("fuzz_link_messages", "controller-status", prefixed(5, status_fields));
  Bytes telemetry_fields(8 + 8 + 8 + 1, 0);
  telemetry_fields.push_back(3);  // robot_count
  telemetry_fields.push_back(2);  // transfer_count
  for (int r = 0; r < 3; ++r)
    for (int i = 0; i < 13; ++i) {
      const double v = 0.25 * (r + 1) + 0.01 * i;
      const auto* b = reinterpret_cast<const std::uint8_t*>(&v);
      telemetry_fields.insert(telemetry_fields.end(), b, b + 8);
    }
  seed("fuzz_link_messages", "controller-telemetry", prefixed(6, telemetry_fields));

  // fuzz_link_sequence opcodes (fuzz_link_sequence.cpp): begin job0 id1 chunk 1000 fresh;
  // every chunk; commit with the begin's sequence; start signed.
  const Bytes upload = {1, 0, 0, 1, 0, /*all chunks*/ 8, 0, /*commit*/ 3, 0, 0, /*start*/ 4, 1, 1, 0, 1};
  seed("fuzz_link_sequence", "upload-then-start", upload);
  Bytes garbage = {1, 2, 0, 2, 0, 8, 0, 3, 0, 0};  // the signed garbage job: refused at commit
  seed("fuzz_link_sequence", "upload-garbage", garbage);
  Bytes replay = upload;
  const Bytes more = {5, 0, /*replay begin*/ 6, 3, 1, 10, 0, 0x40, /*tamper*/ 7, /*release*/ 1, 1, 1, 2, 0, 8, 0, 5, 2,
                      4, 4, 0, 0, 0, /*unsigned stop*/ 0, 3, 20, 0};
  replay.insert(replay.end(), more.begin(), more.end());
  seed("fuzz_link_sequence", "upload-replay-tamper", replay);

  Bytes answers{0};
  answer(answers, 0, encode(a_status()));
  answer(answers, 1, encode(a_telemetry()));
  answer(answers, 2, encode(an_ack(42)));
  seed("fuzz_host_answers", "status-telemetry-ack", answers);
  Bytes upload_answers{1};
  answer(upload_answers, 2, encode(an_ack(42)));
  seed("fuzz_host_answers", "ack-during-upload", upload_answers);

  // Issue 18: an ack whose missing_count reads -1 aborted `coweld upload`; a status whose string
  // length reads -1 ended `coweld status` / `monitor` (lcm-gen's decoders throw on them).
  coweld_lcm::job_ack_t neg = an_ack(42);
  neg.state = 2;
  neg.missing_total = 0x5eedf00d;
  neg.missing_count = 0;
  neg.missing.clear();
  Bytes neg_bytes = encode(neg);
  patch_after(neg_bytes, 0x5eedf00d, 2, 0xffff);
  Bytes r1{1};
  answer(r1, 2, neg_bytes);
  regression("fuzz_host_answers", "issue18-ack-missing-count-minus-1", r1);
  Bytes st = encode(a_status());
  const std::uint8_t marker[] = {0, 0, 0, 2, 'x', 0};
  const auto at = std::search(st.begin(), st.end(), marker, marker + 6);
  std::fill(at, at + 4, 0xff);
  Bytes r2{0};
  answer(r2, 0, st);
  regression("fuzz_host_answers", "issue18-status-string-length-minus-1", r2);
  // Found by fuzz_host_answers: a string length of INT32_MIN (length - 1 wraps to INT32_MAX in
  // lcm-gen's decoder: a 2 GiB copy, a crash no catch stops), in a status and in an ack.
  Bytes st_min = encode(a_status());
  const auto at_min = std::search(st_min.begin(), st_min.end(), marker, marker + 6);
  at_min[0] = 0x80;  // 0x80000000
  at_min[3] = 0x00;
  Bytes r3{0};
  answer(r3, 0, st_min);
  regression("fuzz_host_answers", "status-string-length-int32-min", r3);

  // LCM logs: a status, a telemetry and another channel's event; then the bad status in a log.
  const fs::path tmp = fs::temp_directory_path() / "coweld-make-corpus.lcmlog";
  auto write_log = [&](const std::vector<std::pair<std::string, Bytes>>& events) {
    fs::remove(tmp);
    {
      lcm::LogFile log(tmp.string(), "w");
      std::int64_t ts = 1'700'000'000'000'000;
      for (const auto& [channel, bytes] : events) {
        lcm::LogEvent e{};
        e.timestamp = ts += 5000;
        e.channel = channel;
        e.datalen = static_cast<std::int32_t>(bytes.size());
        e.data = const_cast<std::uint8_t*>(bytes.data());
        log.writeEvent(&e);
      }
    }
    return file_bytes(tmp);
  };
  coweld_lcm::telemetry_t t2 = a_telemetry();
  t2.answer_sequence = 4;
  seed("fuzz_lcm_log", "status-telemetry",
       write_log({{link::kStatusChannel, encode(a_status())}, {link::kTelemetryChannel, encode(a_telemetry())},
                  {"OTHER", Bytes{1, 2, 3}}, {link::kTelemetryChannel, encode(t2)}}));
  regression("fuzz_lcm_log", "issue18-status-string-length-minus-1", write_log({{link::kStatusChannel, st}}));
  regression("fuzz_lcm_log", "status-string-length-int32-min", write_log({{link::kStatusChannel, st_min}}));
  regression("fuzz_lcm_log", "issue18-ack-missing-count-minus-1", write_log({{link::kAckChannel, neg_bytes}, {link::kTelemetryChannel, Bytes(100, 0xff)}}));
  fs::remove(tmp);
}

void fieldbus() {
  namespace ed = etherdaq;
  ed::Record r;
  r.hs_sequence = 10;
  r.ft_sequence = 20;
  r.counts = {150000, -20000, 30000, 400, -500, 600};
  Bytes rec(ed::kRecordSize);
  ed::encode(r, std::span<std::uint8_t, ed::kRecordSize>(rec.data(), ed::kRecordSize));
  seed("fuzz_etherdaq", "record", rec);
  Bytes req(ed::kRequestSize);
  ed::encode(ed::start_request(), std::span<std::uint8_t, ed::kRequestSize>(req.data(), ed::kRequestSize));
  seed("fuzz_etherdaq", "request-start", req);
  // Polls (fuzz_etherdaq.cpp): 3 records in sequence (kind 1: next sequence), then a gap, a
  // bad status, an over-range count and a short datagram.
  Bytes polls;
  for (int p = 0; p < 6; ++p) {
    polls.push_back(3);
    for (int d = 0; d < 3; ++d) {
      polls.push_back(static_cast<std::uint8_t>(p == 5 && d == 2 ? 3 : 1));
      if (p == 5 && d == 2) {
        polls.push_back(20);
        for (int i = 0; i < 20; ++i) polls.push_back(static_cast<std::uint8_t>(i));
        continue;
      }
      polls.push_back(static_cast<std::uint8_t>(p == 3 ? 2 : 0));  // lost records
      for (int i = 0; i < 4; ++i) polls.push_back(static_cast<std::uint8_t>(d + i));  // ft_sequence
      polls.push_back(p == 4 ? 8 : 1);  // status: p == 4 reports one
      if (p == 4) for (int i = 0; i < 4; ++i) polls.push_back(0x40);
      for (int a = 0; a < 6; ++a) {
        const std::int32_t v = p == 2 && a == 0 ? 0x7fffffff : 10000 * (a + 1);
        for (int i = 0; i < 4; ++i) polls.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
        polls.push_back(0);  // shift
      }
    }
    polls.push_back(0);  // 1 ms
  }
  seed("fuzz_etherdaq", "polls", polls);

  // CANopen master: bring-up with no request (cycles of 0), enable, then targets.
  Bytes m(200, 0);
  m.push_back(1);
  m.insert(m.end(), 30, 0);
  for (int k = 0; k < 40; ++k) m.insert(m.end(), {0x20, static_cast<std::uint8_t>(k), 3});
  m.insert(m.end(), {0x08, 6, 8, 0x10, 0x81, 0x00, 0, 0, 0, 0, 0});  // an EMCY of node 1
  m.insert(m.end(), 20, 0);
  m.push_back(4);  // fault reset
  m.insert(m.end(), 60, 0);
  seed("fuzz_canopen_master", "bring-up-enable-move", m);
  Bytes boot(60, 0);
  boot.insert(boot.end(), {0x08, 5, 1, 0x00});  // a boot-up of node 1 in the middle of bring-up
  boot.insert(boot.end(), 150, 0);
  seed("fuzz_canopen_master", "boot-up-during-bring-up", boot);

  // CiA 401: start, wait, arc on, a forged heartbeat and a boot-up, arc off.
  Bytes io{1};
  io.insert(io.end(), 120, 0);
  io.insert(io.end(), 40, 0x02);
  io.insert(io.end(), {0x12, 5, 1, 0x05});
  io.insert(io.end(), 10, 0x02);
  io.insert(io.end(), {0x12, 5, 1, 0x00});
  io.insert(io.end(), 30, 0x02);
  io.insert(io.end(), {0x42, 1, 1, 0});  // the chain opens
  io.insert(io.end(), 20, 0x02);
  seed("fuzz_cia401_io", "start-arc-trips", io);
}

void files() {
  const fs::path data = COWELD_FUZZ_DATA_DIR;
  seed("fuzz_yaml_files", "robot-er16-1600", prefixed(0, file_bytes(data / "robots" / "er16-1600.yaml")));
  seed("fuzz_yaml_files", "robot-ier8-720", prefixed(0, file_bytes(data / "robots" / "ier8-720.yaml")));
  seed("fuzz_yaml_files", "cell-paper", prefixed(1, file_bytes(data / "cells" / "paper.yaml")));
  seed("fuzz_yaml_files", "controller-paper-sim", prefixed(2, file_bytes(data / "controllers" / "paper-sim.yaml")));
  seed("fuzz_yaml_files", "controller-paper-linux", prefixed(2, file_bytes(data / "controllers" / "paper-linux.yaml")));

  const PointCloud cloud{Vec3(0.1, 0.2, 0.3), Vec3(-1.5, 2.25, 0.0), Vec3(3e-3, -4e2, 7.0)};
  const fs::path tmp = fs::temp_directory_path() / "coweld-make-corpus";
  fs::create_directories(tmp);
  write_pcd(tmp / "a.pcd", cloud, false);
  seed("fuzz_point_cloud", "ascii.pcd", prefixed(0, file_bytes(tmp / "a.pcd")));
  write_pcd(tmp / "b.pcd", cloud, true);
  seed("fuzz_point_cloud", "binary.pcd", prefixed(0, file_bytes(tmp / "b.pcd")));
  write_ply(tmp / "a.ply", cloud, false);
  seed("fuzz_point_cloud", "ascii.ply", prefixed(1, file_bytes(tmp / "a.ply")));
  write_ply(tmp / "b.ply", cloud, true);
  seed("fuzz_point_cloud", "binary.ply", prefixed(1, file_bytes(tmp / "b.ply")));
  write_xyz(tmp / "a.xyz", cloud);
  seed("fuzz_point_cloud", "cloud.xyz", prefixed(2, file_bytes(tmp / "a.xyz")));
  seed("fuzz_point_cloud", "fields.pcd",
       prefixed(0, text("# .PCD v0.7\nVERSION 0.7\nFIELDS rgb x y z intensity\nSIZE 4 4 4 4 4\nTYPE U F F F F\n"
                        "COUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 0.5 0.5 0.5 3\n2 1 2 3 4\n")));
  fs::remove_all(tmp);
  // Issue 18: SIZE / COUNT products that wrap the record offset (an out-of-bounds read), a SIZE
  // of 4e9, and POINTS 4e9 in a short file (a 96 GB reserve).
  regression("fuzz_point_cloud", "issue18-pcd-count-4e9-wraps",
             prefixed(0, text("FIELDS a b x y z\nSIZE 4 4 4 4 4\nTYPE F F F F F\nCOUNT 4000000000 4000000000 1 1 1\n"
                              "POINTS 1\nDATA binary\n0123456789ab")));
  regression("fuzz_point_cloud", "issue18-pcd-size-count-4e9",
             prefixed(0, text("FIELDS a x y z\nSIZE 4000000000 4 4 4\nTYPE F F F F\nCOUNT 4000000000 1 1 1\nPOINTS 1\n"
                              "DATA binary\n0123456789ab0123456789ab0123456789ab0123456789")));
  regression("fuzz_point_cloud", "issue18-pcd-points-4e9",
             prefixed(0, text("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 4000000000\nDATA binary\n0123456789ab")));
  regression("fuzz_point_cloud", "issue18-ply-vertex-4e9",
             prefixed(1, text("ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
                              "property float z\nend_header\n1 2 3\n")));

  std::ostringstream eds;
  eds << "[FileInfo]\nFileName=drive.eds\nFileVersion=1\n\n[DeviceInfo]\nVendorName=coweld\nVendorNumber=0xC0E1D\n"
         "ProductNumber=0x402\nRevisionNumber=0x10000\n\n; a comment\n"
         "[1000]\nParameterName=Device type\nObjectType=0x7\nDataType=0x0007\nAccessType=ro\nDefaultValue=0x20192\n\n"
         "[1017]\nParameterName=Producer heartbeat\nObjectType=0x7\nDataType=0x0006\nAccessType=rw\nDefaultValue=0\n\n"
         "[1018]\nParameterName=Identity\nObjectType=0x9\nSubNumber=2\n\n"
         "[1018sub0]\nParameterName=count\nObjectType=0x7\nDataType=0x0005\nAccessType=const\nDefaultValue=1\n\n"
         "[1018sub1]\nParameterName=Vendor\nObjectType=0x7\nDataType=0x0007\nAccessType=ro\nDefaultValue=0xC0E1D\n\n"
         "[6040]\nParameterName=Controlword\nObjectType=0x7\nDataType=0x0006\nAccessType=rww\nPDOMapping=1\n\n"
         "[6041]\nParameterName=Statusword\nObjectType=0x7\nDataType=0x0006\nAccessType=ro\nPDOMapping=1\n\n"
         "[6060]\nParameterName=Mode\nObjectType=0x7\nDataType=0x0002\nAccessType=rw\n\n"
         "[6064]\nParameterName=Position actual\nObjectType=0x7\nDataType=0x0004\nAccessType=ro\n\n"
         "[607A]\nParameterName=Target\nObjectType=0x7\nDataType=0x0004\nAccessType=rww\n";
  seed("fuzz_eds", "drive.eds", text(eds.str()));
  seed("fuzz_eds", "broken.eds", text("[1000]\nDataType=seven\n[6040\nAccessType=rw\n"));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_corpus OUT_DIR (tests/fuzz)\n";
    return 2;
  }
  out_root = argv[1];
  job_and_link();
  fieldbus();
  files();
  return 0;
}
