// The bare-metal runtime of the image: its entry, its heap and what a Cortex-M7 lacks for the
// core's 64-bit atomics. Only the ARM image links this file (the native test of the same run
// uses the process's allocation counter instead).
//
//  - Heap: a bump allocator over a static arena serves the start-up (the CANopen masters, the
//    F/T drivers, the job buffers, the robots' names). run_image() arms it before the first
//    cycle; from then on any malloc or operator new executes a permanently undefined
//    instruction (a HardFault on the part), so an allocation on the cycle cannot go unseen.
//    free() returns nothing: start-up allocations live as long as the controller.
//  - 64-bit atomics: ARMv7E-M has no LDREXD/STREXD, so GCC calls __atomic_*_8; on this
//    single-core part they are plain accesses with interrupts masked (PRIMASK).

#include "firmware/image/image_cell.hpp"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <new>

namespace {

constexpr std::size_t kArena = 1u << 20;  // 1 MiB: what start-up needs (see the map file)
alignas(16) unsigned char g_arena[kArena];
std::size_t g_used = 0;
bool g_armed = false;
long g_allocations = 0;

void* take(std::size_t n, std::size_t align) noexcept {
  if (g_armed) {
    ++g_allocations;
    __builtin_trap();  // an allocation after start-up: stop here, on the part and in a debugger
  }
  const std::size_t start = (g_used + align - 1) & ~(align - 1);
  if (n > kArena || start > kArena - n) __builtin_trap();  // the arena is too small: start-up fails loudly
  g_used = start + n;
  return g_arena + start;
}

void arm() { g_armed = true; }
long allocations() { return g_allocations; }

std::uint32_t mask_interrupts() noexcept {
  std::uint32_t primask;
  __asm__ volatile("mrs %0, primask\n cpsid i" : "=r"(primask) : : "memory");
  return primask;
}
void restore_interrupts(std::uint32_t primask) noexcept { __asm__ volatile("msr primask, %0" : : "r"(primask) : "memory"); }

}  // namespace

extern "C" {

void* malloc(std::size_t n) { return take(n == 0 ? 1 : n, 8); }
void free(void*) {}
void* calloc(std::size_t count, std::size_t size) {
  if (size != 0 && count > static_cast<std::size_t>(-1) / size) return nullptr;
  void* p = take(count * size == 0 ? 1 : count * size, 8);
  std::memset(p, 0, count * size);
  return p;
}
void* realloc(void*, std::size_t n) { return take(n == 0 ? 1 : n, 8); }  // start-up never grows a block

std::uint64_t __atomic_load_8(const volatile void* p, int) {
  const std::uint32_t m = mask_interrupts();
  const std::uint64_t v = *static_cast<const volatile std::uint64_t*>(p);
  restore_interrupts(m);
  return v;
}
void __atomic_store_8(volatile void* p, std::uint64_t v, int) {
  const std::uint32_t m = mask_interrupts();
  *static_cast<volatile std::uint64_t*>(p) = v;
  restore_interrupts(m);
}
std::uint64_t __atomic_fetch_add_8(volatile void* p, std::uint64_t v, int) {
  const std::uint32_t m = mask_interrupts();
  auto* q = static_cast<volatile std::uint64_t*>(p);
  const std::uint64_t old = *q;
  *q = old + v;
  restore_interrupts(m);
  return old;
}
std::uint64_t __atomic_exchange_8(volatile void* p, std::uint64_t v, int) {
  const std::uint32_t m = mask_interrupts();
  auto* q = static_cast<volatile std::uint64_t*>(p);
  const std::uint64_t old = *q;
  *q = v;
  restore_interrupts(m);
  return old;
}
bool __atomic_compare_exchange_8(volatile void* p, void* expected, std::uint64_t desired, bool, int, int) {
  const std::uint32_t m = mask_interrupts();
  auto* q = static_cast<volatile std::uint64_t*>(p);
  auto* e = static_cast<std::uint64_t*>(expected);
  const bool ok = *q == *e;
  if (ok) {
    *q = desired;
  } else {
    *e = *q;
  }
  restore_interrupts(m);
  return ok;
}

}  // extern "C"

void* operator new(std::size_t n) { return take(n == 0 ? 1 : n, 8); }
void* operator new[](std::size_t n) { return take(n == 0 ? 1 : n, 8); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return take(n == 0 ? 1 : n, 8); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return take(n == 0 ? 1 : n, 8); }
void* operator new(std::size_t n, std::align_val_t a) { return take(n == 0 ? 1 : n, static_cast<std::size_t>(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return take(n == 0 ? 1 : n, static_cast<std::size_t>(a)); }
void operator delete(void*) noexcept {}
void operator delete[](void*) noexcept {}
void operator delete(void*, std::size_t) noexcept {}
void operator delete[](void*, std::size_t) noexcept {}
void operator delete(void*, std::align_val_t) noexcept {}
void operator delete[](void*, std::align_val_t) noexcept {}
void operator delete(void*, std::size_t, std::align_val_t) noexcept {}
void operator delete[](void*, std::size_t, std::align_val_t) noexcept {}

/// The image's entry: the paper cell's approach, 300 cycles. 0 when the run reached the
/// approach without an allocation after start-up (an allocation traps before that).
int main() {
  const coweld::fw::ImageResult r = coweld::fw::run_image(300, coweld::fw::ImageHooks{&arm, &allocations});
  return r.ok ? 0 : 1;
}
