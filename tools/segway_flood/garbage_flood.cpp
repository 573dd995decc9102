#include "garbage_flood.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <thread>

#include <fastdds/dds/publisher/DataWriter.hpp>

#include "segway.h"
#include "timing/periodic.h"

namespace segway::flood {

std::uint64_t garbage_flood(eprosima::fastdds::dds::DataWriter* writer, double hz, const std::function<bool()>& stop) {
  msg::VoltageCommand c;
  const auto burst = static_cast<std::uint64_t>(std::max(1.0, hz / 1000.0));
  std::uint64_t sent = 0;
  std::int64_t next = timing::monotonic_ns();
  for (std::uint64_t i = 0; !stop(); ++i) {
    switch (i % 4) {
      case 0: c.voltage(std::numeric_limits<double>::quiet_NaN()); c.controller_id(1); break;
      case 1: c.voltage(1e9); c.controller_id(1); break;
      case 2: c.voltage(24.0); c.controller_id(1); c.state_seq(i); c.state_stamp_ns(12345); break;  // wrong echo
      case 3: c.voltage(24.0); c.controller_id(77); c.state_seq(i); c.state_stamp_ns(1); break;     // unlisted id
    }
    writer->write(&c);
    ++sent;
    if ((i + 1) % burst == 0) {
      next += 1000000;
      const std::int64_t left = next - timing::monotonic_ns();
      if (left > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(left));
    }
  }
  return sent;
}

}  // namespace segway::flood
