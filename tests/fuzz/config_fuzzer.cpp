// libFuzzer entry point for the config loader (clang -fsanitize=fuzzer; SEGWAY_FUZZER=ON).
//   build-fuzz/tests/fuzz/segway-config-fuzzer tests/fuzz/corpus -max_total_time=60
#include <cstddef>
#include <cstdint>

#include "config_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  segway::fuzz::check_config_input(std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
