#pragma once
/// @file
/// The one switch between a timing assertion and a functional one (docs/faults.md, "Timing
/// and sanitizers"). A value that depends on how fast this machine and this build run — a
/// stale, late, deadline-miss, overrun or unanswered count, a round trip, a failover or
/// detection time — is asserted as a target only where kTimed holds (the release build), or
/// bounded by another count of the same run. Under a sanitizer every process runs 2-10x
/// slower, so the same scenarios check what they do, not how fast: every functional check
/// holds in every build.

namespace segway::test {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kTimed = false;
#else
inline constexpr bool kTimed = true;
#endif
}  // namespace segway::test
