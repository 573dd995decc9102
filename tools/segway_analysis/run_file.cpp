#include "run_file.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <nlohmann/json.hpp>

#ifdef SEGWAY_HAVE_RECORDING
#include "loop/plant_state.h"
#include "recording.h"
#endif

namespace segway::identify {

namespace {

constexpr std::uint32_t kLockstepFlag = 16;  // STATE_LOCKSTEP of idl/segway.idl

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream s(line);
  for (std::string x; std::getline(s, x, ',');) f.push_back(x);
  if (!line.empty() && line.back() == ',') f.emplace_back();
  return f;
}

#ifdef SEGWAY_HAVE_RECORDING
static_assert(kLockstepFlag == msg::STATE_LOCKSTEP);

Run read_mcap(const std::string& path) {
  const auto rec = recording::load(path);
  Run r;
  r.source = path;
  const auto& s = rec.states;
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (k > 0 && s[k].seq() != s[k - 1].seq() + 1)
      throw std::invalid_argument(path + ": a gap in seq: state " + std::to_string(s[k - 1].seq()) + " is followed by " +
                                  std::to_string(s[k].seq()) + " (t = " + std::to_string(s[k - 1].sim_time()) +
                                  " s); identify needs every period");
    const Vector6 x = loop::state_vector(s[k]);
    r.t.push_back(s[k].sim_time());
    r.x.push_back(x);
    r.u.push_back(s[k].applied_voltage());
    const bool lockstep = (s[k].status_flags() & kLockstepFlag) != 0;
    r.delay_s.push_back(lockstep ? 0.0 : static_cast<double>(s[k].round_trip_ns()) * 1e-9);
  }
  r.complete = true;  // every seq from the first to the last
  return r;
}
#endif

}  // namespace

Run read_telemetry(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot be read");
  std::string line;
  if (!std::getline(in, line)) throw std::invalid_argument(path + ": empty (no header line)");
  const auto header = split(line);
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
  static const char* need[] = {"t", "phi0", "phi1", "phi2", "omega0", "omega1", "omega2", "u"};
  std::string missing;
  for (const char* n : need)
    if (!col.count(n)) missing += (missing.empty() ? "" : ", ") + std::string(n);
  if (!missing.empty())
    throw std::invalid_argument(path + ": missing column" + (missing.find(',') != std::string::npos ? "s " : " ") +
                                missing + " (a telemetry.csv of segway-plant has t, phi0..phi2, omega0..omega2, u, "
                                          "rtt_us, flags)");
  const bool has_rtt = col.count("rtt_us") > 0, has_flags = col.count("flags") > 0;
  Run r;
  r.source = path;
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const auto f = split(line);
    if (f.size() < header.size())
      throw std::invalid_argument(path + ":" + std::to_string(line_no) + ": " + std::to_string(f.size()) +
                                  " fields, the header has " + std::to_string(header.size()));
    auto num = [&](const std::string& name) {
      const std::string& s = f[col.at(name)];
      char* end = nullptr;
      const double v = std::strtod(s.c_str(), &end);
      if (s.empty() || end != s.c_str() + s.size())
        throw std::invalid_argument(path + ":" + std::to_string(line_no) + ": column " + name + " is not a number ('" + s +
                                    "')");
      return v;
    };
    Vector6 x;
    for (int i = 0; i < 3; ++i) {
      x[i] = num("phi" + std::to_string(i));
      x[3 + i] = num("omega" + std::to_string(i));
    }
    r.t.push_back(num("t"));
    r.x.push_back(x);
    r.u.push_back(num("u"));
    const double rtt = has_rtt ? num("rtt_us") : NAN;
    const bool lockstep = has_flags && (static_cast<std::uint32_t>(num("flags")) & kLockstepFlag) != 0;
    r.delay_s.push_back(lockstep || !std::isfinite(rtt) ? 0.0 : rtt * 1e-6);
  }
  return r;
}

Run read_run(const std::string& path) {
  namespace fs = std::filesystem;
  if (!fs::exists(path)) throw std::invalid_argument(path + ": no such file or directory");
  std::string file = path;
  if (fs::is_directory(path)) {
    const fs::path csv = fs::path(path) / "telemetry.csv";
    file = (fs::exists(csv) ? csv : fs::path(path) / "run.mcap").string();
    if (!fs::exists(file))
      throw std::invalid_argument(path + ": a run directory holds telemetry.csv (segway-plant --telemetry) or run.mcap "
                                         "(segway-bridge --record): neither is there");
  }
  if (fs::path(file).extension() == ".mcap") {
#ifdef SEGWAY_HAVE_RECORDING
    return read_mcap(file);
#else
    throw std::invalid_argument(file + ": this segway-analysis was built without DDS and reads no recordings");
#endif
  }
  Run r = read_telemetry(file);
  // The plant's summary beside it says whether its telemetry writer dropped rows.
  const fs::path summary = fs::path(file).parent_path() / "plant.json";
  if (fs::exists(summary)) {
    std::ifstream in(summary);
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (!j.is_discarded() && j.contains("telemetry_rows_dropped") && j["telemetry_rows_dropped"].is_number()) {
      const auto dropped = j["telemetry_rows_dropped"].get<long long>();
      if (dropped > 0)
        throw std::invalid_argument(file + ": the plant's telemetry writer dropped " + std::to_string(dropped) +
                                    " rows (" + summary.string() + "): the run has gaps; identify needs every period");
      r.complete = true;
    }
  }
  return r;
}

}  // namespace segway::identify
