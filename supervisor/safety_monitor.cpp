#include "safety_monitor.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "model/segway_model.h"

namespace segway::supervisor {

const char* mode_name(Mode m) {
  static constexpr const char* kNames[] = {"RUN", "DEGRADED", "SAFE_STOP"};  // kRun, kDegraded, kSafeStop
  static_assert(std::size(kNames) == static_cast<std::size_t>(Mode::kSafeStop) + 1, "a name per mode");
  const auto i = static_cast<std::size_t>(m);
  return i < std::size(kNames) ? kNames[i] : "?";
}

namespace {
/// A reason with its numbers (at most 127 characters).
[[gnu::format(printf, 1, 2)]] std::string text(const char* format, ...) {
  char buf[128];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof buf, format, args);
  va_end(args);
  return buf;
}
}  // namespace

Mode SafetyMonitor::update(const Observation& o) {
  if (latched_) return mode_;
  auto set = [&](Mode m, const std::string& why) {
    mode_ = m;
    reason_ = why;
    latched_ = m == Mode::kSafeStop;
    return mode_;
  };
  const std::int64_t command_loss_ns = cfg_.command_loss_safe_stop_ms * 1000000LL;
  // SAFE_STOP: the state cannot be recovered, or the loop has lost its controller.
  if (o.plant_backend_fault) return set(Mode::kSafeStop, "plant backend fault: the plant cannot measure or drive");
  if (o.any_state) {
    if (o.abs_phi_max > kFallAngle) return set(Mode::kSafeStop, "fallen: a link is past horizontal");
    if (std::isfinite(o.margin) && o.margin >= cfg_.margin_safe_stop && !o.recovering)
      return set(Mode::kSafeStop, o.margin_rider_kg > 0
                                      ? text("outside the controllability strip and not recoverable (margin %.3f of "
                                             "the estimated %.0f kg rider's region)",
                                             o.margin, o.margin_rider_kg)
                                      : text("outside the controllability strip and not recoverable (margin %.3f)",
                                             o.margin));
    const bool states_flowing = o.now_ns - o.last_state_ns < command_loss_ns;
    const std::int64_t since = o.any_command ? o.last_command_ns : o.first_state_ns;
    if (states_flowing && o.now_ns - since > command_loss_ns)
      return set(Mode::kSafeStop, text("no valid command for %d ms", cfg_.command_loss_safe_stop_ms));
  }
  // DEGRADED: late or missing data, or close to the edge of the strip.
  if (o.deadline_misses > last_misses_) degraded_until_ns_ = o.now_ns + 100000000;  // hold 100 ms
  last_misses_ = o.deadline_misses;
  if (!o.any_state) return set(Mode::kDegraded, "waiting for the plant");
  if (o.now_ns - o.last_state_ns > config::alive_window_ns(period_ns_)) return set(Mode::kDegraded, "plant state late");
  if (!o.any_command || o.now_ns - o.last_command_ns > config::alive_window_ns(period_ns_))
    return set(Mode::kDegraded, "command late");
  // A writer too many is named before the deadlines it may be costing.
  if (o.excess_answers > last_excess_) excess_until_ns_ = o.now_ns + 1000000000;  // hold 1 s
  last_excess_ = o.excess_answers;
  if (o.now_ns < excess_until_ns_)
    return set(Mode::kDegraded, text("state %llu answered %d times, %d controllers configured",
                                     static_cast<unsigned long long>(o.excess_state_seq), o.excess_count,
                                     o.controllers_configured));
  if (o.now_ns < degraded_until_ns_) return set(Mode::kDegraded, "deadline missed");
  // One model everywhere: no RUN while a service runs on another model or loop config.
  if (o.plant_digest_differs) return set(Mode::kDegraded, "config digest differs: plant");
  if (o.controller_digest_differs != 0)
    return set(Mode::kDegraded, text("config digest differs: controller %u", o.controller_digest_differs));
  if (o.unlisted_commands > last_unlisted_) unlisted_until_ns_ = o.now_ns + 1000000000;  // hold 1 s
  last_unlisted_ = o.unlisted_commands;
  if (o.now_ns < unlisted_until_ns_)
    return set(Mode::kDegraded,
               text("commands from controller id %u, which loop.controllers does not list", o.unlisted_controller));
  if (o.controllers_configured > 1 && o.controllers_alive < o.controllers_configured)
    return set(Mode::kDegraded, text("standby lost: controller %u silent (%d of %d answering)", o.silent_controller,
                                     o.controllers_alive, o.controllers_configured));
  // A law for a rider the controller is still estimating, or for the end of its range while
  // the rider is beyond it, is not the law for the machine it drives.
  if (o.rider_status == kRiderConverging)
    return set(Mode::kDegraded, text("the rider estimate has not converged (%.1f kg)", o.rider_kg));
  if (o.rider_status == kRiderOutOfRange)
    return set(Mode::kDegraded,
               text("the rider is outside the range the laws were designed for (the law's %.1f kg)", o.rider_kg));
  if (std::isfinite(o.margin) && o.margin >= cfg_.margin_degraded)
    return set(Mode::kDegraded, text("near the edge of the strip (margin %.3f)", o.margin));
  return set(Mode::kRun, "ok");
}

}  // namespace segway::supervisor
