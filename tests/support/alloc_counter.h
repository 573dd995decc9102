#pragma once
/// @file
/// Counts heap allocations (malloc, calloc, realloc, operator new) made by this thread while
/// a guard is active. Link alloc_counter.cpp into the test executable: it interposes glibc's
/// malloc family, so allocations inside shared libraries (SUNDIALS, Fast DDS) count too.

#include <cstddef>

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

}  // namespace segway::test
