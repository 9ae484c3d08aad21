#pragma once
// Heap-allocation counter for real-time tests. Include in EXACTLY ONE .cpp of a test
// executable (it defines the global allocation functions; a second include fails to link).
//
//   coweld::test::AllocCounter counter;   // armed from here ...
//   rt_step();
//   EXPECT_EQ(counter.count(), 0);        // ... counts allocations on this thread
//
// Two hooks, because C++ and Eigen allocate through different doors:
//  - replaced global operator new / new[] (all forms, incl. aligned and nothrow): catches
//    std containers, std::function, make_shared, ...;
//  - malloc / calloc / realloc / aligned_alloc / posix_memalign / memalign interposed in the
//    executable and forwarded to glibc's __libc_* entry points: catches Eigen, whose dynamic
//    storage uses std::malloc and never calls operator new. Under ASan/TSan the sanitizer owns
//    malloc, so only the operator new hook is active there (COWELD_ALLOC_COUNTS_MALLOC == 0).
// Only allocations on the arming thread are counted (the flag is thread_local), so gtest's
// or another thread's work cannot pollute a measurement. Frees are not counted.

#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define COWELD_ALLOC_COUNTS_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define COWELD_ALLOC_COUNTS_MALLOC 0
#endif
#endif
#if !defined(COWELD_ALLOC_COUNTS_MALLOC) && defined(__GLIBC__)
#define COWELD_ALLOC_COUNTS_MALLOC 1
#elif !defined(COWELD_ALLOC_COUNTS_MALLOC)
#define COWELD_ALLOC_COUNTS_MALLOC 0
#endif

namespace coweld::test {

namespace alloc_detail {
// Constant-initialised static TLS of the executable: reading it never allocates.
inline thread_local bool armed = false;
inline thread_local long count = 0;
// Guards against double counting when operator new itself calls the interposed malloc.
inline thread_local bool in_new = false;

inline void note() noexcept {
  if (armed) ++count;
}
}  // namespace alloc_detail

/// Counts allocations on this thread from construction until disarm() or destruction.
class AllocCounter {
 public:
  AllocCounter() noexcept {
    alloc_detail::count = 0;
    alloc_detail::armed = true;
  }
  ~AllocCounter() { alloc_detail::armed = false; }
  AllocCounter(const AllocCounter&) = delete;
  AllocCounter& operator=(const AllocCounter&) = delete;

  void disarm() noexcept { alloc_detail::armed = false; }
  /// Stop counting for work outside the measured path (the count is kept) / count again.
  void pause() noexcept { alloc_detail::armed = false; }
  void resume() noexcept { alloc_detail::armed = true; }
  long count() const noexcept { return alloc_detail::count; }
  /// True when Eigen's malloc-based allocations are visible too (not under sanitizers).
  static constexpr bool counts_malloc() noexcept { return COWELD_ALLOC_COUNTS_MALLOC != 0; }
};

}  // namespace coweld::test

// ---- malloc family (glibc, no sanitizer) ---------------------------------------------------
#if COWELD_ALLOC_COUNTS_MALLOC
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) noexcept {
  if (!coweld::test::alloc_detail::in_new) coweld::test::alloc_detail::note();
  return __libc_malloc(n);
}
void* calloc(std::size_t k, std::size_t n) noexcept {
  coweld::test::alloc_detail::note();
  return __libc_calloc(k, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  coweld::test::alloc_detail::note();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t a, std::size_t n) noexcept {
  if (!coweld::test::alloc_detail::in_new) coweld::test::alloc_detail::note();
  return __libc_memalign(a, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
  if (!coweld::test::alloc_detail::in_new) coweld::test::alloc_detail::note();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) noexcept {
  if (a < sizeof(void*) || (a & (a - 1)) != 0) return 22;  // EINVAL
  coweld::test::alloc_detail::note();
  void* p = __libc_memalign(a, n);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}  // extern "C"
#endif

// ---- operator new / delete -----------------------------------------------------------------
namespace coweld::test::alloc_detail {
inline void* counted_new(std::size_t n, std::size_t align) noexcept {
  note();
  in_new = true;
  if (n == 0) n = 1;
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) {
    p = std::malloc(n);
  } else {
    const std::size_t rounded = (n + align - 1) / align * align;
    p = std::aligned_alloc(align, rounded);
  }
  in_new = false;
  return p;
}
// Out of line so the compiler cannot pair an inlined operator new with free() and warn.
[[gnu::noinline]] inline void release(void* p) noexcept { std::free(p); }
}  // namespace coweld::test::alloc_detail

void* operator new(std::size_t n) {
  void* p = coweld::test::alloc_detail::counted_new(n, 0);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) {
  void* p = coweld::test::alloc_detail::counted_new(n, 0);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return coweld::test::alloc_detail::counted_new(n, 0);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return coweld::test::alloc_detail::counted_new(n, 0);
}
void* operator new(std::size_t n, std::align_val_t a) {
  void* p = coweld::test::alloc_detail::counted_new(n, static_cast<std::size_t>(a));
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) {
  void* p = coweld::test::alloc_detail::counted_new(n, static_cast<std::size_t>(a));
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return coweld::test::alloc_detail::counted_new(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return coweld::test::alloc_detail::counted_new(n, static_cast<std::size_t>(a));
}

void operator delete(void* p) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete[](void* p) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete(void* p, std::size_t) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete[](void* p, std::size_t) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete(void* p, std::align_val_t) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { coweld::test::alloc_detail::release(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { coweld::test::alloc_detail::release(p); }
