#pragma once
/// @file
/// The bridge's server: one port, HTTP for the live page and, on the same port, the Foxglove
/// WebSocket protocol for the page, Foxglove, Lichtblick and any other client. Boost.Beast on
/// one I/O thread of its own; the DDS threads only hand it samples (on_sample()), which never
/// blocks them for longer than a short mutex around a bounded inbox.
///
/// Bounded and hostile-proof: a bounded inbox, a bounded send queue per client (a client that
/// stops reading loses frames, counted, and never grows the server's memory), a bound on
/// clients and on connections, a bound on a client's frame size, timeouts on HTTP requests;
/// malformed JSON, unknown or unsupported ops, subscriptions to unknown channels, binary frames
/// and HTTP paths other than the page are refused, counted, and the server goes on serving the
/// others. Nothing a client sends reaches DDS: the server has no path to a writer.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bridge_node.h"
#include "observe/foxglove.h"

namespace segway::bridge {

struct ServerOptions {
  std::string address = "127.0.0.1";  ///< another address (0.0.0.0: every interface) is an explicit choice
  std::uint16_t port = 8765;           ///< 0: any free port (port() tells which)
  std::size_t max_clients = 32;        ///< WebSocket clients at once; more are answered 503
  std::size_t max_connections = 128;   ///< TCP connections at once (HTTP and WebSocket); more are closed at once
  std::size_t client_queue_frames = 2048;  ///< frames queued per client before its newest are dropped
  std::size_t max_client_frame = 64 * 1024;  ///< a larger frame from a client closes it (1009)
  std::size_t inbox_frames = 65536;    ///< samples handed over by DDS and not yet served
  std::string name = "segway-bridge";  ///< serverInfo's name
  std::map<std::string, std::string> metadata;  ///< serverInfo's metadata (the live page reads the geometry here)
};

/// What the server did and refused, for the summary. Relaxed atomics.
struct ServerCounters {
  std::atomic<std::uint64_t> connections{0};          ///< TCP connections accepted
  std::atomic<std::uint64_t> connections_refused{0};  ///< closed at once: max_connections reached
  std::atomic<std::uint64_t> clients{0};              ///< WebSocket handshakes accepted
  std::atomic<std::uint64_t> clients_refused{0};      ///< 503: max_clients reached
  std::atomic<std::uint64_t> clients_now{0};
  std::atomic<std::uint64_t> pages_served{0};
  std::atomic<std::uint64_t> http_refused{0};         ///< 404 (another path) and 405 (another method)
  std::atomic<std::uint64_t> bad_requests{0};         ///< 400: unreadable HTTP, an upgrade without the protocol
  std::atomic<std::uint64_t> frames_sent{0};
  std::atomic<std::uint64_t> bytes_sent{0};
  std::atomic<std::uint64_t> frames_dropped{0};       ///< a client's queue was full
  std::atomic<std::uint64_t> inbox_dropped{0};        ///< the server's inbox was full
  std::atomic<std::uint64_t> subscriptions{0};
  std::atomic<std::uint64_t> unsubscriptions{0};
  std::atomic<std::uint64_t> malformed{0};            ///< text frames that are no well-formed op
  std::atomic<std::uint64_t> unknown_ops{0};
  std::atomic<std::uint64_t> unsupported_ops{0};      ///< ops of the protocol a read-only server does not offer
  std::atomic<std::uint64_t> unknown_channels{0};     ///< subscriptions to a channel not advertised
  std::atomic<std::uint64_t> binary_refused{0};       ///< binary frames from a client (no client publishing)
  std::atomic<std::uint64_t> oversized{0};            ///< client frames over max_client_frame
};

/// @throws std::invalid_argument "--bind X: not an IPv4 address" unless `address` is one.
void check_bind_address(const std::string& address);

class Server : public SampleSink {
 public:
  /// `page`: the HTML served at / (and /index.html).
  Server(ServerOptions options, std::vector<observe::ChannelInfo> channels, std::string page);
  ~Server() override;
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Binds and starts serving on its own thread.
  /// @throws std::runtime_error "cannot listen on A:P: <why>".
  void start();
  /// Closes every connection and joins the thread; idempotent.
  void stop();
  /// The port bound (after start()).
  std::uint16_t port() const;

  /// Hands a sample of `channel` to every client subscribed to it: its bytes (the CDR payload),
  /// received at `log_time_ns` (CLOCK_REALTIME). Thread-safe; copies the bytes; costs nothing
  /// but an atomic load while no client is connected.
  void on_sample(std::uint32_t channel, std::uint32_t sequence, std::uint64_t log_time_ns,
                 std::uint64_t publish_time_ns, const std::uint8_t* data, std::size_t size) override;

  const ServerCounters& counters() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace segway::bridge
