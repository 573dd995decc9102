#include "plant_scenario.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <utility>
#include <vector>

namespace segway::plant {
namespace {
[[noreturn]] void refuse(const std::string& text, const std::string& why) {
  throw std::invalid_argument("--scenario '" + text + "': " + why);
}

double number(const std::string& key, const std::string& value, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end == value.c_str() || *end != '\0' || !std::isfinite(v))
    refuse(text, key + "=" + value + " is not a number");
  return v;
}

/// The pieces of `text` between the separators (an empty text is one empty piece).
std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> out;
  std::size_t at = 0;
  for (auto next = text.find(separator); next != std::string::npos; next = text.find(separator, at)) {
    out.push_back(text.substr(at, next - at));
    at = next + 1;
  }
  out.push_back(text.substr(at));
  return out;
}

/// key=value items of one scenario item after its "kind:".
std::vector<std::pair<std::string, std::string>> items(const std::string& rest, const std::string& text) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const std::string& item : split(rest, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) refuse(text, "'" + item + "' is not key=value");
    out.emplace_back(item.substr(0, eq), item.substr(eq + 1));
  }
  return out;
}

RiderStep parse_rider(const std::string& rest, const std::string& text) {
  RiderStep r;
  bool has_t = false, has_m2 = false;
  for (const auto& [key, value] : items(rest, text)) {
    if (key == "t") {
      r.t = number(key, value, text);
      has_t = true;
    } else if (key == "m2") {
      r.m2 = number(key, value, text);
      has_m2 = true;
    } else {
      refuse(text, "unknown key '" + key + "' for rider (t, m2)");
    }
  }
  if (!has_t || !has_m2) refuse(text, "rider needs both t= and m2=");
  if (r.t < 0) refuse(text, "t must be >= 0 s");
  if (r.m2 <= 0) refuse(text, "m2 must be > 0 kg");
  return r;
}

/// A push; `scheduled` says whether it had t=.
Push parse_push(const std::string& rest, const std::string& text, bool& scheduled) {
  Push p;
  bool has_torque = false, has_ms = false;
  scheduled = false;
  for (const auto& [key, value] : items(rest, text)) {
    if (key == "t") {
      p.t = number(key, value, text);
      scheduled = true;
    } else if (key == "torque") {
      p.torque = number(key, value, text);
      has_torque = true;
    } else if (key == "ms") {
      p.duration = number(key, value, text) * 1e-3;
      has_ms = true;
    } else if (key == "link") {
      const double l = number(key, value, text);
      if (l != 1 && l != 2) refuse(text, "link must be 1 or 2");
      p.link = static_cast<int>(l);
    } else {
      refuse(text, "unknown key '" + key + "' for push (t, torque, ms, link)");
    }
  }
  if (!has_torque || !has_ms) refuse(text, "push needs torque= and ms=, e.g. push:t=3,torque=40,ms=100");
  if (scheduled && p.t < 0) refuse(text, "t must be >= 0 s");
  if (!(p.duration > 0) || p.duration > 10) refuse(text, "ms must be in (0, 10000]");
  if (std::abs(p.torque) > 1000) refuse(text, "|torque| must be <= 1000 N·m");
  return p;
}
}  // namespace

PlantScenario parse_scenario(const std::string& text) {
  PlantScenario s;
  s.text = text;
  if (text.empty()) return s;
  for (const std::string& one : split(text, ';')) {
    const auto colon = one.find(':');
    const std::string kind = one.substr(0, colon);
    if (kind != "rider" && kind != "push")
      refuse(text, "unknown kind '" + kind + "' (known: rider:t=T,m2=KG; push:[t=T,]torque=NM,ms=MS[,link=1|2])");
    if (colon == std::string::npos)
      refuse(text, kind + (kind == "rider" ? " needs t= and m2=, e.g. rider:t=4,m2=80"
                                           : " needs torque= and ms=, e.g. push:t=3,torque=40,ms=100"));
    const std::string rest = one.substr(colon + 1);
    if (kind == "rider") {
      if (s.rider) refuse(text, "one rider step at most");
      s.rider = parse_rider(rest, text);
    } else {
      bool scheduled = false;
      const Push p = parse_push(rest, text, scheduled);
      if (!scheduled) {
        if (s.signal_push) refuse(text, "one signalled push (without t=) at most");
        s.signal_push = p;
      } else {
        if (s.pushes.size() == kMaxScheduledPushes)
          refuse(text, "at most " + std::to_string(kMaxScheduledPushes) + " scheduled pushes");
        s.pushes.push_back(p);
      }
    }
  }
  std::sort(s.pushes.begin(), s.pushes.end(), [](const Push& a, const Push& b) { return a.t < b.t; });
  return s;
}

SegwayParams after_rider_step(const SegwayParams& before, const RiderStep& step) {
  SegwayParams p = before;
  p.m2 = step.m2;
  return p;
}

}  // namespace segway::plant
