// SPSC ring and triple buffer: single-thread semantics and two-thread stress (run these under
// ThreadSanitizer: -DCOWELD_SANITIZE=thread).
#include "common/rt/spsc_ring.hpp"
#include "common/rt/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace coweld {
namespace {

TEST(SpscRing, FullAndEmptyAreReported) {
  SpscRing<int, 4> ring;
  int v = -1;
  EXPECT_FALSE(ring.try_pop(v));
  EXPECT_EQ(v, -1);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(i));
  EXPECT_FALSE(ring.try_push(99));  // full: the value is not written
  EXPECT_EQ(ring.size_approx(), 4u);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.try_pop(v));
}

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<std::uint32_t, 8> ring;
  std::uint32_t next_in = 0, next_out = 0, v = 0;
  for (int round = 0; round < 1000; ++round) {
    const int n = 1 + round % 8;
    for (int i = 0; i < n; ++i) ASSERT_TRUE(ring.try_push(next_in++));
    for (int i = 0; i < n; ++i) {
      ASSERT_TRUE(ring.try_pop(v));
      ASSERT_EQ(v, next_out++);
    }
  }
}

struct Record {
  std::uint64_t seq;
  std::uint64_t check;  // a function of seq: a torn copy would not match
  double payload[6];
};

TEST(SpscRing, TwoThreadStressKeepsOrderAndContent) {
  static SpscRing<Record, 64> ring;
  constexpr std::uint64_t kCount = 200000;
  std::thread producer([] {
    for (std::uint64_t i = 0; i < kCount;) {
      Record r{i, i * 2654435761u, {}};
      for (int k = 0; k < 6; ++k) r.payload[k] = static_cast<double>(i + static_cast<std::uint64_t>(k));
      if (ring.try_push(r)) ++i;
      else std::this_thread::yield();
    }
  });
  std::uint64_t expected = 0;
  Record r{};
  while (expected < kCount) {
    if (!ring.try_pop(r)) {
      std::this_thread::yield();
      continue;
    }
    ASSERT_EQ(r.seq, expected);
    ASSERT_EQ(r.check, expected * 2654435761u);
    ASSERT_EQ(r.payload[5], static_cast<double>(expected + 5));
    ++expected;
  }
  producer.join();
  EXPECT_FALSE(ring.try_pop(r));
}

TEST(TripleBuffer, ReadsNewestOnlyOnce) {
  TripleBuffer<int> tb;
  int v = 0;
  EXPECT_FALSE(tb.read(v));
  tb.write(1);
  tb.write(2);
  tb.write(3);
  ASSERT_TRUE(tb.read(v));
  EXPECT_EQ(v, 3);
  EXPECT_FALSE(tb.read(v));
  tb.write(4);
  ASSERT_TRUE(tb.read(v));
  EXPECT_EQ(v, 4);
}

TEST(TripleBuffer, TwoThreadStressNeverTornNeverOlder) {
  static TripleBuffer<Record> tb;
  constexpr std::uint64_t kCount = 200000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kCount; ++i) {
      Record r{i, i * 2654435761u, {}};
      for (int k = 0; k < 6; ++k) r.payload[k] = static_cast<double>(i);
      tb.write(r);
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t last = 0;
  Record r{};
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    if (tb.read(r)) {
      ASSERT_GT(r.seq, last);  // never an older value than one already read
      ASSERT_EQ(r.check, r.seq * 2654435761u);
      for (int k = 0; k < 6; ++k) ASSERT_EQ(r.payload[k], static_cast<double>(r.seq));
      last = r.seq;
    }
    if (finished && !tb.read(r)) break;
    if (finished) {
      ASSERT_GT(r.seq, last);
      last = r.seq;
    }
  }
  writer.join();
  EXPECT_EQ(last, kCount);  // the final value is always delivered
}

}  // namespace
}  // namespace coweld
