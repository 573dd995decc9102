#pragma once
/// @file
/// Lock-free hand-over of the newest value from one writer thread to readers: a sequence
/// lock. Neither side blocks or allocates; a reader retries only while a write is in flight.

#include <array>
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
    std::uint64_t version = 0;
    while (!try_load(out, version)) {
    }
    return version;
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
  // The value is stored as relaxed atomic words, so that the copy a reader makes while a
  // write is in flight (which the version check then discards) is not a data race in the
  // C++ memory model, and ThreadSanitizer agrees. On x86-64 a relaxed 8-byte load or store
  // is a plain mov: this costs nothing over memcpy.
  static constexpr std::size_t kWords = (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);
  void copy_in(const T& value) noexcept {
    std::array<std::uint64_t, kWords> w{};
    std::memcpy(w.data(), &value, sizeof(T));
    for (std::size_t i = 0; i < kWords; ++i) words_[i].store(w[i], std::memory_order_relaxed);
  }
  void copy_out(T& out) const noexcept {
    std::array<std::uint64_t, kWords> w{};
    for (std::size_t i = 0; i < kWords; ++i) w[i] = words_[i].load(std::memory_order_relaxed);
    std::memcpy(static_cast<void*>(&out), w.data(), sizeof(T));
  }

  std::atomic<std::uint64_t> version_{0};
  std::array<std::atomic<std::uint64_t>, kWords> words_{};
};

}  // namespace segway::rt
