#pragma once
/// @file
/// The plant's SAFE_STOP latch (idl/README.md), as a pure class: the safety listener hands
/// each SafetyStatus over; the loop reads latched(). No DDS, no logging, no allocation; a
/// hardware plant program reuses it. Unit-tested without DDS (tests/unit/test_safe_stop_latch.cpp).

#include <atomic>
#include <cstdint>

namespace segway::plant {

/// What a SafetyStatus did to the latch.
enum class LatchChange : std::uint8_t { kNone, kLatched, kCleared };

class SafeStopLatch {
 public:
  /// One SafetyStatus: `safe_stop` is mode == MODE_SAFE_STOP. The latch sets on the first
  /// SAFE_STOP and clears only on an operator reset since then: a higher reset_count from the
  /// supervisor epoch that latched it, or any reset (reset_count > 0) from a newer epoch (a
  /// restarted supervisor counts from 0). A restart alone, or RUN without a reset, clears
  /// nothing. One thread only (the safety listener).
  LatchChange offer(bool safe_stop, std::uint64_t supervisor_epoch, std::uint64_t reset_count) noexcept {
    const bool latched = latched_.load(std::memory_order_relaxed);
    if (safe_stop && !latched) {
      latched_epoch_ = supervisor_epoch;
      reset_at_latch_ = reset_count;
      latches_.fetch_add(1, std::memory_order_relaxed);
      latched_.store(true, std::memory_order_release);
      return LatchChange::kLatched;
    }
    if (latched && !safe_stop && reset_since_latch(supervisor_epoch, reset_count)) {
      latched_.store(false, std::memory_order_release);
      return LatchChange::kCleared;
    }
    return LatchChange::kNone;
  }

  /// Any thread: the plant applies 0 V while true.
  bool latched() const noexcept { return latched_.load(std::memory_order_acquire); }
  /// How many times it latched (any thread).
  std::uint32_t latches() const noexcept { return latches_.load(std::memory_order_relaxed); }

 private:
  bool reset_since_latch(std::uint64_t epoch, std::uint64_t reset_count) const noexcept {
    return epoch == latched_epoch_ ? reset_count > reset_at_latch_ : reset_count > 0;
  }

  std::uint64_t latched_epoch_ = 0;   // listener thread only
  std::uint64_t reset_at_latch_ = 0;  // listener thread only
  std::atomic<bool> latched_{false};
  std::atomic<std::uint32_t> latches_{0};
};

}  // namespace segway::plant
