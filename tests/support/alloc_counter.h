#pragma once
/// @file
/// Counts heap allocations (malloc, calloc, realloc, operator new) made by this thread while
/// a guard is active. Link alloc_counter.cpp into the test executable: it interposes glibc's
/// malloc family, so allocations inside shared libraries (SUNDIALS, Fast DDS) count too.

#include <cstddef>
#include <sys/types.h>

namespace segway::test {

/// Allocations made by the current thread since the guard was created.
class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  std::size_t count() const;

 private:
  std::size_t start_;
};

/// Counts the allocations of one other thread, by kernel thread id (e.g. a DDS listener
/// thread that runs the control path). One watch at a time.
void watch_thread(int tid);
void stop_watching();
std::size_t watched_allocations();

}  // namespace segway::test
