#include "drive_profile.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace segway::drive {

SpeedProfile::SpeedProfile(const std::string& spec) {
  std::stringstream in(spec);
  std::string item;
  while (std::getline(in, item, ',')) {
    ProfilePoint p;
    char tail = 0;
    if (std::sscanf(item.c_str(), " %lf : %lf %c", &p.t, &p.v, &tail) != 2)
      throw std::invalid_argument("--profile: '" + item + "' is not t:v (seconds:metres per second)");
    if (!std::isfinite(p.t) || !std::isfinite(p.v))
      throw std::invalid_argument("--profile: '" + item + "' is not finite");
    if (points_.empty() && p.t != 0) throw std::invalid_argument("--profile: the first point must be at t = 0, got '" + item + "'");
    if (!points_.empty() && !(p.t > points_.back().t))
      throw std::invalid_argument("--profile: times must ascend, '" + item + "' does not");
    points_.push_back(p);
  }
  if (points_.empty()) throw std::invalid_argument("--profile: no points in '" + spec + "'");
}

double SpeedProfile::speed(double t) const noexcept {
  if (t <= points_.front().t) return points_.front().v;
  for (std::size_t i = 1; i < points_.size(); ++i) {
    const ProfilePoint& a = points_[i - 1];
    const ProfilePoint& b = points_[i];
    if (t <= b.t) return a.v + (b.v - a.v) * (t - a.t) / (b.t - a.t);
  }
  return points_.back().v;
}

double SpeedProfile::distance(double t) const noexcept {
  double d = 0;
  for (std::size_t i = 1; i < points_.size(); ++i) {
    const ProfilePoint& a = points_[i - 1];
    const ProfilePoint& b = points_[i];
    if (t <= a.t) return d;
    const double te = t < b.t ? t : b.t;
    d += 0.5 * (a.v + speed(te)) * (te - a.t);
  }
  if (t > points_.back().t) d += points_.back().v * (t - points_.back().t);
  return d;
}

}  // namespace segway::drive
