#pragma once
/// @file
/// Lock-free hand-over of the newest value from one writer thread to readers: a sequence
/// lock. Neither side blocks or allocates; a reader retries only while a write is in flight.

#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace segway::rt {

template <class T>
class SeqLock {
  static_assert(std::is_trivially_copyable_v<T>, "SeqLock holds trivially copyable values");

 public:
  /// Single writer.
  void store(const T& value) noexcept {
    const std::uint64_t v = version_.load(std::memory_order_relaxed);
    version_.store(v + 1, std::memory_order_relaxed);  // odd: writing
    std::atomic_thread_fence(std::memory_order_release);
    copy_in(value);
    version_.store(v + 2, std::memory_order_release);  // even: stable
  }

  /// Returns the number of stores so far (0: never written) and copies the value out.
  std::uint64_t load(T& out) const noexcept {
    for (;;) {
      const std::uint64_t v1 = version_.load(std::memory_order_acquire);
      if (v1 & 1U) continue;
      copy_out(out);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (version_.load(std::memory_order_relaxed) == v1) return v1 / 2;
    }
  }

  /// As load(), but gives up after max_tries attempts that met a write in flight (returns
  /// false, `out` unspecified). For a real-time reader that must not spin behind a writer it
  /// may have preempted.
  bool try_load(T& out, std::uint64_t& version, int max_tries = 64) const noexcept {
    for (int i = 0; i < max_tries; ++i) {
      const std::uint64_t v1 = version_.load(std::memory_order_acquire);
      if (v1 & 1U) continue;
      copy_out(out);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (version_.load(std::memory_order_relaxed) == v1) {
        version = v1 / 2;
        return true;
      }
    }
    return false;
  }

  /// Number of stores so far, without copying.
  std::uint64_t version() const noexcept { return version_.load(std::memory_order_acquire) / 2; }

 private:
  // Byte-wise copies through relaxed atomics would be the pedantic form; a fenced memcpy of a
  // small trivially copyable value is the usual seqlock and what the retry loop protects.
  void copy_in(const T& value) noexcept { std::memcpy(static_cast<void*>(&value_), &value, sizeof(T)); }
  void copy_out(T& out) const noexcept { std::memcpy(static_cast<void*>(&out), &value_, sizeof(T)); }

  std::atomic<std::uint64_t> version_{0};
  T value_{};
};

}  // namespace segway::rt
