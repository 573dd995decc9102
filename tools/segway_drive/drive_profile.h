#pragma once
/// @file
/// A driving profile: the setpoint speed as a piecewise-linear function of time,
/// "t:v,t:v,..." (t in s, ascending from 0; v in m/s), e.g. "0:0,2:1.0,8:1.0,10:0".

#include <string>
#include <vector>

namespace segway::drive {

struct ProfilePoint {
  double t = 0, v = 0;
};

class SpeedProfile {
 public:
  /// @throws std::invalid_argument naming the point that is wrong (not t:v, a non-finite value,
  ///         times not ascending from 0, fewer than one point).
  explicit SpeedProfile(const std::string& spec);
  /// The speed at time t: linear between points, the last point's after the end.
  double speed(double t) const noexcept;
  /// The distance the profile covers from 0 to t (the area under it) [m].
  double distance(double t) const noexcept;
  double duration() const noexcept { return points_.back().t; }
  const std::vector<ProfilePoint>& points() const { return points_; }

 private:
  std::vector<ProfilePoint> points_;
};

}  // namespace segway::drive
