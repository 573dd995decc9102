// Baseline for the loop's round trip: a raw UDP ping-pong between two processes on
// loopback at a fixed rate, with a payload the size of a PlantState. tools/dev/bench.sh --loop
// runs it in the same session as the three-process DDS loop and reports the ratio.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

#include <CLI/CLI.hpp>

#include "rt/latency_histogram.h"
#include "timing/periodic.h"

namespace {

sockaddr_in loopback(std::uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

int udp_socket(std::uint16_t port, long timeout_us = 200000) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  const sockaddr_in a = loopback(port);
  if (fd < 0 || bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    std::perror("udp_pingpong: bind");
    std::exit(1);
  }
  timeval tv{timeout_us / 1000000, timeout_us % 1000000};  // a lost datagram does not hang the run
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return fd;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"udp_pingpong: raw UDP round trips on 127.0.0.1 between two processes (the loop's baseline)"};
  double rate = 1000, duration = 10;
  int payload = 96;
  int port = 47000;
  app.add_option("--rate", rate, "pings per second")->check(CLI::Range(1.0, 100000.0))->capture_default_str();
  app.add_option("--duration", duration, "seconds")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--payload", payload, "bytes per datagram")->check(CLI::Range(16, 1400))->capture_default_str();
  app.add_option("--port", port, "first of two loopback UDP ports")->check(CLI::Range(1024, 65000))->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const auto p_ping = static_cast<std::uint16_t>(port), p_pong = static_cast<std::uint16_t>(port + 1);

  const pid_t child = fork();
  if (child == 0) {  // echo: answers every datagram, like the controller answers every state
    const int fd = udp_socket(p_pong);
    const sockaddr_in back = loopback(p_ping);
    std::vector<char> buf(static_cast<std::size_t>(payload));
    const std::int64_t until = segway::timing::monotonic_ns() + static_cast<std::int64_t>((duration + 2) * 1e9);
    while (segway::timing::monotonic_ns() < until) {
      const ssize_t n = recv(fd, buf.data(), buf.size(), 0);
      if (n > 0) sendto(fd, buf.data(), static_cast<std::size_t>(n), 0, reinterpret_cast<const sockaddr*>(&back), sizeof back);
      if (n == 1 && buf[0] == 'q') break;
    }
    _exit(0);
  }
  // A ping not answered within 20 periods (at least 2 ms) is lost: at 10 kHz a 200 ms wait per
  // lost ping would stretch the run without end.
  const int fd = udp_socket(p_ping, std::clamp(static_cast<long>(20e6 / rate), 2000L, 200000L));
  const sockaddr_in to = loopback(p_pong);
  std::vector<char> buf(static_cast<std::size_t>(payload), 0);
  segway::rt::LatencyHistogram rtt(200000);
  std::uint64_t lost = 0;
  segway::timing::sleep_until_ns(segway::timing::monotonic_ns() + 200000000);  // let the echo bind
  const auto period = static_cast<std::int64_t>(1e9 / rate);
  segway::timing::PeriodicTimer timer(period);
  const long pings = std::lround(duration * rate);
  const std::int64_t give_up = segway::timing::monotonic_ns() + static_cast<std::int64_t>((duration + 1) * 1e9);
  for (long k = 0; k < pings; ++k) {
    if (segway::timing::monotonic_ns() > give_up) {  // the echo is gone (it stops at duration + 2 s)
      lost += static_cast<std::uint64_t>(pings - k);
      break;
    }
    timer.wait();
    const std::int64_t t0 = segway::timing::monotonic_ns();
    std::memcpy(buf.data(), &k, sizeof k);
    sendto(fd, buf.data(), buf.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
    long echoed = -1;
    while (echoed != k) {  // skip late answers to earlier pings
      if (recv(fd, buf.data(), buf.size(), 0) <= 0) break;
      std::memcpy(&echoed, buf.data(), sizeof echoed);
    }
    if (echoed == k) rtt.record(segway::timing::monotonic_ns() - t0);
    else ++lost;
  }
  const char q = 'q';
  sendto(fd, &q, 1, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  waitpid(child, nullptr, 0);
  std::printf("{\"rate_hz\": %.0f, \"payload_bytes\": %d, \"count\": %llu, \"lost\": %llu, \"p50_us\": %.1f, "
              "\"p90_us\": %.1f, \"p99_us\": %.1f, \"p999_us\": %.1f, \"max_us\": %.1f, \"overruns\": %llu, \"quantiles\": [",
              rate, payload, static_cast<unsigned long long>(rtt.count()), static_cast<unsigned long long>(lost),
              rtt.quantile_us(0.5), rtt.quantile_us(0.9), rtt.quantile_us(0.99), rtt.quantile_us(0.999), rtt.max_us(),
              static_cast<unsigned long long>(timer.overruns()));
  const double qs[] = {0.001, 0.01, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99, 0.995, 0.999};
  for (std::size_t i = 0; i < sizeof qs / sizeof qs[0]; ++i)
    std::printf("%s[%g, %.1f]", i ? ", " : "", qs[i], rtt.count() ? rtt.quantile_us(qs[i]) : 0.0);
  std::printf("]}\n");
  return 0;
}
