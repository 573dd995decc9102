#pragma once
/// @file
/// The checks every reader of the plant's state stream makes before it uses a state, in one
/// pure stage (no DDS, no allocation, no lock): the controller and the supervisor both run
/// it on their listener thread, and it is unit-tested on its own.
///
/// A plant run is an epoch (a random 64-bit number the plant draws at start): a restarted
/// plant's seq 0 is a new run, not an old state. Within an epoch, seq only rises: a state
/// older than the last one taken is refused (backwards); a gap counts the states skipped. A
/// state whose numbers are not finite is refused (it still takes its place in the order: a
/// later state older than it is backwards). A state flagged with the plant's backend fault is
/// the plant's last word: in order, finite, but the plant can no longer drive.

#include <cstdint>

namespace segway::loop {

/// What the filter needs of a state (the reader fills it from its sample).
struct StateHeader {
  std::uint64_t epoch = 0;
  std::uint64_t seq = 0;
  bool finite = true;          ///< every angle and rate is finite
  bool backend_fault = false;  ///< the plant's STATE_BACKEND_FAULT flag
};

enum class StateVerdict : std::uint8_t {
  kAccept,        ///< use it
  kBackwards,     ///< older than the last state taken in this epoch: refused, the order unchanged
  kNonFinite,     ///< not a state: refused
  kBackendFault,  ///< in order and finite, flagged by the plant's backend fault
};

/// What one state was, and what it says of the stream.
struct StreamStep {
  StateVerdict verdict = StateVerdict::kAccept;
  bool new_epoch = false;     ///< the first state of an epoch (the first state seen, or a restart)
  bool restart = false;       ///< a new epoch after another: the plant restarted
  std::uint64_t skipped = 0;  ///< states missing between the last one taken and this one (same epoch)
};

class StateStreamFilter {
 public:
  /// Checks one state and, unless it is backwards, takes its place in the order.
  StreamStep check(const StateHeader& h) noexcept {
    StreamStep step;
    if (!have_ || h.epoch != epoch_) {
      step.new_epoch = true;
      step.restart = have_;
      have_ = false;
    }
    if (have_ && h.seq < last_seq_) {
      step.verdict = StateVerdict::kBackwards;
      return step;
    }
    if (have_ && h.seq > last_seq_ + 1) step.skipped = h.seq - last_seq_ - 1;
    have_ = true;
    epoch_ = h.epoch;
    last_seq_ = h.seq;
    if (!h.finite)
      step.verdict = StateVerdict::kNonFinite;
    else if (h.backend_fault)
      step.verdict = StateVerdict::kBackendFault;
    return step;
  }

  bool any() const noexcept { return have_; }
  std::uint64_t epoch() const noexcept { return epoch_; }
  /// The last state's seq that took its place in the order (backwards ones do not).
  std::uint64_t last_seq() const noexcept { return last_seq_; }

 private:
  bool have_ = false;
  std::uint64_t epoch_ = 0, last_seq_ = 0;
};

}  // namespace segway::loop
