#include "plant_scenario.h"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace segway::plant {
namespace {
double number(const std::string& key, const std::string& value, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end == value.c_str() || *end != '\0' || !std::isfinite(v))
    throw std::invalid_argument("--scenario '" + text + "': " + key + "=" + value + " is not a number");
  return v;
}
}  // namespace

PlantScenario parse_scenario(const std::string& text) {
  PlantScenario s;
  s.text = text;
  if (text.empty()) return s;
  const auto colon = text.find(':');
  const std::string kind = text.substr(0, colon);
  if (kind != "rider")
    throw std::invalid_argument("--scenario '" + text + "': unknown kind '" + kind + "' (known: rider:t=T,m2=KG)");
  if (colon == std::string::npos)
    throw std::invalid_argument("--scenario '" + text + "': rider needs t= and m2=, e.g. rider:t=4,m2=80");
  RiderStep r;
  bool has_t = false, has_m2 = false;
  std::string rest = text.substr(colon + 1);
  std::size_t at = 0;
  while (at <= rest.size()) {
    const auto comma = rest.find(',', at);
    const std::string item = rest.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw std::invalid_argument("--scenario '" + text + "': '" + item + "' is not key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    if (key == "t") {
      r.t = number(key, value, text);
      has_t = true;
    } else if (key == "m2") {
      r.m2 = number(key, value, text);
      has_m2 = true;
    } else {
      throw std::invalid_argument("--scenario '" + text + "': unknown key '" + key + "' for rider (t, m2)");
    }
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  if (!has_t || !has_m2) throw std::invalid_argument("--scenario '" + text + "': rider needs both t= and m2=");
  if (r.t < 0) throw std::invalid_argument("--scenario '" + text + "': t must be >= 0 s");
  if (r.m2 <= 0) throw std::invalid_argument("--scenario '" + text + "': m2 must be > 0 kg");
  s.rider = r;
  return s;
}

SegwayParams after_rider_step(const SegwayParams& before, const RiderStep& step) {
  SegwayParams p = before;
  p.m2 = step.m2;
  return p;
}

}  // namespace segway::plant
