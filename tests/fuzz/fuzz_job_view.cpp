// fuzz_job_view: JobView::open, the firmware's noexcept reader of a job file (untrusted: it
// arrives over the link). Invariants beyond "no crash, no sanitizer report":
//   - a refusal has a NUL-terminated message and an offset inside the file;
//   - open() of the same bytes in another buffer gives the same verdict (no hidden state);
//   - an accepted job reads back whole through every accessor, and the host's codec
//     (to_job + encode_job) writes it again byte for byte (version 3, the one written); an
//     older version re-encodes to a version-3 file that opens and re-encodes to itself.
// Each input is tried as it is and, so that mutations get past the CRC to the value checks,
// with its last four bytes replaced by the CRC-32 of the rest.
#include "common/job/job_view.hpp"
#include "common/rt/crc32.hpp"
#include "host/job/job_codec.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <vector>

namespace {

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fuzz_job_view: invariant broken: %s\n", what);
  std::abort();
}

// Reads every field once so that ASan sees each accessor's loads.
double touch(const coweld::JobView& v) {
  double sum = 0;
  const auto h = v.header();
  sum += h.period + static_cast<double>(h.cell_name.size() + h.created_by.size());
  for (std::uint32_t i = 0; i < v.robot_count(); ++i) {
    const auto r = v.robot(i);
    sum += static_cast<double>(r.name.size() + r.model.size()) + r.base.position.x();
  }
  sum += v.object().mass + v.control().lambda;
  for (std::uint32_t i = 0; i < v.event_count(); ++i) sum += v.event(i).sample;
  for (std::uint64_t k = 0; k < v.sample_count(); ++k) {
    sum += v.time(k) + v.object_state(k).pose.position.z();
    for (std::uint32_t i = 0; i < v.robot_count(); ++i) sum += v.robot_sample(k, i).q(0);
  }
  return sum;
}

void check(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);
  coweld::JobView view;
  const coweld::JobResult r = view.open(bytes);
  if (std::memchr(r.message.data(), 0, r.message.size()) == nullptr) fail("message not terminated");
  if (!r.ok()) {
    if (view.valid()) fail("a refused job left the view valid");
    if (r.offset > size) fail("error offset beyond the file");
    return;
  }
  const std::vector<std::uint8_t> copy(data, data + size);
  coweld::JobView again;
  if (!again.open(copy).ok()) fail("the same bytes did not open twice");
  if (again.sample_count() != view.sample_count() || again.robot_count() != view.robot_count() ||
      again.event_count() != view.event_count() || again.version() != view.version())
    fail("the same bytes opened differently");
  volatile double sink = touch(view);
  (void)sink;
  std::vector<std::uint8_t> encoded;
  try {
    encoded = coweld::encode_job(coweld::to_job(view));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_job_view: accepted job not re-encodable: %s\n", e.what());
    std::abort();
  }
  if (view.version() == coweld::kJobFormatVersion) {
    if (encoded.size() != size || std::memcmp(encoded.data(), data, size) != 0)
      fail("an accepted job did not re-encode to its own bytes");
  } else {
    coweld::JobView upgraded;
    if (!upgraded.open(encoded).ok()) fail("an old version's re-encoding does not open");
    if (coweld::encode_job(coweld::to_job(upgraded)) != encoded) fail("re-encoding is not a fixed point");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  check(data, size);
  if (size >= coweld::job_layout::kCrcSize) {
    std::vector<std::uint8_t> fixed(data, data + size);
    const std::size_t body = size - coweld::job_layout::kCrcSize;
    const std::uint32_t crc = coweld::crc32(std::span<const std::uint8_t>(fixed.data(), body));
    for (int i = 0; i < 4; ++i) fixed[body + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (8 * i));
    check(fixed.data(), fixed.size());
  }
  return 0;
}
