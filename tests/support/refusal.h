#pragma once
/// @file
/// The message of what a call refuses with: `refusal([&] { f(); })` is the what() of the E it
/// throws; when it throws nothing the test fails ("accepted") and the message is "".

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace segway::test {
template <class E = std::invalid_argument, class F>
std::string refusal(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted";
  return "";
}
}  // namespace segway::test
