#include "alloc_counter.h"

#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <new>

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
}

namespace {
thread_local std::size_t g_allocations = 0;
thread_local int g_active = 0;
std::atomic<int> g_watch_tid{0};
std::atomic<std::size_t> g_watched{0};
inline int this_tid() {
  static thread_local const int tid = static_cast<int>(syscall(SYS_gettid));
  return tid;
}
inline void note() {
  const int watched = g_watch_tid.load(std::memory_order_relaxed);
  if (watched != 0 && this_tid() == watched) {
    g_watched.fetch_add(1, std::memory_order_relaxed);
    if (std::getenv("SEGWAY_ALLOC_ABORT")) std::abort();  // find the culprit under gdb
  }
  if (g_active) {
    ++g_allocations;
    if (std::getenv("SEGWAY_ALLOC_ABORT")) std::abort();  // find the culprit under gdb
  }
}
}  // namespace

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
// Under a sanitizer the runtime owns malloc; it calls a hook on every allocation instead.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void on_malloc(const volatile void*, std::size_t) { note(); }
void on_free(const volatile void*) {}
const int g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace
#else
extern "C" {
void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  note();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  note();
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
}
#endif

namespace segway::test {
AllocationCounter::AllocationCounter() : start_(g_allocations) { ++g_active; }
AllocationCounter::~AllocationCounter() { --g_active; }
std::size_t AllocationCounter::count() const { return g_allocations - start_; }
void watch_thread(int tid) {
  g_watched.store(0);
  g_watch_tid.store(tid);
}
void stop_watching() { g_watch_tid.store(0); }
std::size_t watched_allocations() { return g_watched.load(); }
}  // namespace segway::test
