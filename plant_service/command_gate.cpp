#include "command_gate.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace segway::plant {

const char* verdict_name(Verdict v) {
  static constexpr const char* kNames[] = {  // in enum order
      "applied",         "standby",       "non_finite", "out_of_range", "unknown_controller",
      "config_mismatch", "unknown_state", "stale",      "out_of_order"};
  static_assert(std::size(kNames) == static_cast<std::size_t>(kVerdictCount), "a name per verdict");
  const auto i = static_cast<std::size_t>(v);
  return i < std::size(kNames) ? kNames[i] : "?";
}

const char* switch_why_name(SwitchWhy w) {
  static constexpr const char* kNames[] = {"start", "priority", "failover", "failback"};  // in enum order
  static_assert(std::size(kNames) == static_cast<std::size_t>(SwitchWhy::kFailback) + 1, "a name per reason");
  const auto i = static_cast<std::size_t>(w);
  return i < std::size(kNames) ? kNames[i] : "?";
}

PublishedStates::PublishedStates() : stamps_(std::make_unique<std::atomic<std::int64_t>[]>(kRing)) {
  for (std::size_t i = 0; i < kRing; ++i) stamps_[i].store(-1);
}

void PublishedStates::published(std::uint64_t seq, std::int64_t stamp_ns) noexcept {
  // The stamp first: a command can only answer a state whose stamp is in place.
  stamps_[seq % kRing].store(stamp_ns, std::memory_order_release);
  newest_.store(seq, std::memory_order_release);
  any_.store(true, std::memory_order_release);
}

bool PublishedStates::matches(std::uint64_t seq, std::int64_t stamp_ns) const noexcept {
  if (!any_.load(std::memory_order_acquire)) return false;
  const std::uint64_t newest = newest_.load(std::memory_order_acquire);
  if (seq > newest || newest - seq >= kRing) return false;
  return stamps_[seq % kRing].load(std::memory_order_acquire) == stamp_ns;
}

CommandGate::CommandGate(const GateConfig& cfg, const PublishedStates& states) : cfg_(cfg), states_(states) {
  if (cfg_.controllers.size() > kMaxControllers)
    throw std::invalid_argument("at most " + std::to_string(kMaxControllers) + " controllers");
  for (std::size_t i = 0; i < cfg_.controllers.size(); ++i) {
    if (cfg_.controllers[i] == 0) throw std::invalid_argument("controller id 0 is reserved (none)");
    for (std::size_t j = 0; j < i; ++j)
      if (cfg_.controllers[j] == cfg_.controllers[i]) throw std::invalid_argument("controller ids must be distinct");
    slots_[i].id = cfg_.controllers[i];
  }
  n_slots_ = cfg_.controllers.size();
  open_ = cfg_.controllers.empty();
}

CommandGate::Slot* CommandGate::slot_of(std::uint32_t id) noexcept {
  for (std::size_t i = 0; i < n_slots_; ++i)
    if (slots_[i].id == id) return &slots_[i];
  if (!open_ || n_slots_ == kMaxControllers || id == 0) return nullptr;
  slots_[n_slots_].id = id;  // arrival order is the priority when none is configured
  return &slots_[n_slots_++];
}

Verdict CommandGate::count_and_return(Verdict v) noexcept {
  counts_[static_cast<int>(v)].fetch_add(1, std::memory_order_relaxed);
  return v;
}

Verdict CommandGate::offer(const CommandSample& c, std::int64_t now_ns, ControllerSwitch* sw) noexcept {
  received_.fetch_add(1, std::memory_order_relaxed);
  if (!std::isfinite(c.voltage)) return count_and_return(Verdict::kNonFinite);
  if (std::abs(c.voltage) > cfg_.max_command_v) return count_and_return(Verdict::kOutOfRange);
  Slot* s = slot_of(c.controller_id);
  if (!s) return count_and_return(Verdict::kUnknownController);
  if (cfg_.config_digest != 0 && c.config_digest != 0 && c.config_digest != cfg_.config_digest)
    return count_and_return(Verdict::kConfigMismatch);
  if (!states_.matches(c.state_seq, c.state_stamp_ns)) return count_and_return(Verdict::kUnknownState);
  if (!cfg_.lockstep && now_ns - c.state_stamp_ns > cfg_.timeout_ns) return count_and_return(Verdict::kStale);
  if (s->seen && c.state_seq < s->last_seq) return count_and_return(Verdict::kOutOfOrder);

  // A valid answer: track this controller.
  s->streak = s->seen && c.state_seq <= s->last_seq + 1 ? s->streak + (c.state_seq == s->last_seq + 1) : 1;
  s->seen = true;
  s->last_seq = c.state_seq;
  const int me = static_cast<int>(s - slots_.data());

  // Arbitration. Lower slot index = higher priority.
  bool take = false;
  SwitchWhy why = SwitchWhy::kStart;
  if (in_command_slot_ < 0 || in_command_slot_ == me) {
    take = true;
  } else {
    Slot& boss = slots_[static_cast<std::size_t>(in_command_slot_)];
    // The one in command has not answered the state before this one: it is gone or stalled.
    const bool boss_gone = boss.last_seq + 1 < c.state_seq;
    if (me < in_command_slot_) {
      // At start-up priority decides at once; after a failover, back in command only when
      // proven alive by an unbroken streak (no flapping), or at once when the one in command
      // is gone too: a stalled backup must not leave the plant at 0 V while the primary
      // answers (found by the soak: 210 ms of stale periods, up to failback_states).
      take = taken_at_start_ || s->streak >= cfg_.failback_states || boss_gone;
      why = boss_gone ? SwitchWhy::kFailover : taken_at_start_ ? SwitchWhy::kPriority : SwitchWhy::kFailback;
    } else {
      take = boss_gone;
      why = SwitchWhy::kFailover;
    }
    // Never apply an answer to an older state than one already applied.
    if (take && c.state_seq < boss.last_seq) take = false;
  }
  if (!take) {
    s->last_arrival_ns = now_ns;
    s->last_voltage = c.voltage;
    return count_and_return(Verdict::kStandby);
  }
  if (in_command_slot_ != me) {
    if (sw) {
      sw->from = in_command_slot_ < 0 ? 0 : slots_[static_cast<std::size_t>(in_command_slot_)].id;
      sw->to = s->id;
      sw->state_seq = c.state_seq;
      sw->gap_ns = in_command_slot_ < 0 ? 0 : now_ns - slots_[static_cast<std::size_t>(in_command_slot_)].last_arrival_ns;
      sw->voltage_before = in_command_slot_ < 0 ? 0 : slots_[static_cast<std::size_t>(in_command_slot_)].last_voltage;
      sw->voltage_after = c.voltage;
      sw->why = why;
    }
    taken_at_start_ = in_command_slot_ < 0 || (taken_at_start_ && me < in_command_slot_);
    // The one that lost command must prove itself afresh before it may take it back.
    if (in_command_slot_ >= 0 && why != SwitchWhy::kFailback) slots_[static_cast<std::size_t>(in_command_slot_)].streak = 0;
    in_command_slot_ = me;
    in_command_.store(s->id, std::memory_order_relaxed);
    switches_.fetch_add(1, std::memory_order_relaxed);
  }
  s->last_arrival_ns = now_ns;
  s->last_voltage = c.voltage;
  s->applied.fetch_add(1, std::memory_order_relaxed);
  return count_and_return(Verdict::kApplied);
}

std::vector<std::pair<std::uint32_t, std::uint64_t>> CommandGate::applied_by_controller() const {
  std::vector<std::pair<std::uint32_t, std::uint64_t>> out;
  for (std::size_t i = 0; i < n_slots_; ++i) out.emplace_back(slots_[i].id, slots_[i].applied.load());
  return out;
}

}  // namespace segway::plant
