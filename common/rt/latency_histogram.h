#pragma once
/// @file
/// Fixed-bucket latency histogram (1 µs buckets), allocated once; record() is lock-free for
/// one writer and allocation-free. Percentiles are read after the run.

#include <algorithm>
#include <cmath>
#include <limits>
#include <atomic>
#include <cstdint>
#include <vector>

namespace segway::rt {

class LatencyHistogram {
 public:
  /// @param max_us  samples at or above land in the overflow bucket (max() still exact).
  explicit LatencyHistogram(std::uint32_t max_us = 100000) : buckets_(max_us + 1) {}

  void record(std::int64_t ns) noexcept {
    const std::int64_t us = std::max<std::int64_t>(0, ns / 1000);
    const std::size_t b = std::min<std::size_t>(static_cast<std::size_t>(us), buckets_.size() - 1);
    buckets_[b].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    std::int64_t m = max_ns_.load(std::memory_order_relaxed);
    while (ns > m && !max_ns_.compare_exchange_weak(m, ns, std::memory_order_relaxed)) {
    }
  }

  std::uint64_t count() const { return count_.load(); }
  double max_us() const { return static_cast<double>(max_ns_.load()) / 1000.0; }

  /// The q-quantile in µs (bucket upper edge), q in [0, 1]; NaN when empty.
  double quantile_us(double q) const {
    const std::uint64_t n = count();
    if (n == 0) return std::numeric_limits<double>::quiet_NaN();
    const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n)));
    std::uint64_t seen = 0;
    for (std::size_t b = 0; b < buckets_.size(); ++b) {
      seen += buckets_[b].load(std::memory_order_relaxed);
      if (seen >= std::max<std::uint64_t>(rank, 1)) return std::min(static_cast<double>(b + 1), max_us());
    }
    return max_us();
  }

 private:
  std::vector<std::atomic<std::uint32_t>> buckets_;
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::int64_t> max_ns_{0};
};

}  // namespace segway::rt
