#include "ws_server.h"

#include <algorithm>
#include <array>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>
#include <unordered_map>
#include <utility>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <spdlog/spdlog.h>

#include "timing/periodic.h"

namespace segway::bridge {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

constexpr auto kHttpTimeout = std::chrono::seconds(10);
constexpr auto kTimePeriod = std::chrono::milliseconds(100);

void bump(std::atomic<std::uint64_t>& c, std::uint64_t n = 1) { c.fetch_add(n, std::memory_order_relaxed); }

/// A sample as DDS handed it over: one copy, shared by every client's queue.
struct Sample {
  std::uint32_t channel;
  std::uint64_t receive_time_ns;
  std::vector<std::uint8_t> bytes;
};
using SamplePtr = std::shared_ptr<const Sample>;

}  // namespace

class WsSession;

struct Server::Impl {
  Impl(ServerOptions o, std::vector<observe::ChannelInfo> ch, std::string p)
      : options(std::move(o)), channels(std::move(ch)), page(std::move(p)),
        advertise(observe::advertise_json(channels)) {}

  void accept();
  void on_time();
  void drain();
  bool has_channel(std::uint32_t id) const {
    return std::ranges::any_of(channels, [id](const observe::ChannelInfo& c) { return c.id == id; });
  }

  ServerOptions options;
  std::vector<observe::ChannelInfo> channels;
  std::string page;
  std::string advertise;
  std::string server_info;
  ServerCounters counters;
  std::uint16_t bound_port = 0;
  bool stopped = false;

  // The I/O thread's own: no lock.
  std::vector<std::weak_ptr<WsSession>> sessions;
  std::size_t connections_now = 0;

  // From the DDS threads.
  std::mutex inbox_mutex;
  std::vector<SamplePtr> inbox;
  bool drain_posted = false;

  // Declared after everything a handler touches: destroying the context destroys the sessions
  // still in its queue, and they count themselves out of the members above.
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  net::steady_timer time_timer{ioc};
  net::steady_timer accept_timer{ioc};
  std::thread thread;
};

namespace {

/// Keeps Impl::connections_now right for as long as a connection lives, in whichever session
/// holds it.
struct FreeSlot {
  void operator()(Server::Impl* s) const { --s->connections_now; }
};
using ConnectionSlot = std::unique_ptr<Server::Impl, FreeSlot>;
ConnectionSlot take_slot(Server::Impl& s) {
  ++s.connections_now;
  return ConnectionSlot(&s);
}

}  // namespace

/// One WebSocket client, served on the I/O thread.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(Server::Impl& s, beast::tcp_stream&& stream, ConnectionSlot slot, std::string subprotocol)
      : s_(s), ws_(std::move(stream)), slot_(std::move(slot)), subprotocol_(std::move(subprotocol)) {}

  ~WsSession() {
    if (counted_) s_.counters.clients_now.fetch_sub(1, std::memory_order_relaxed);
  }

  void run(http::request<http::string_body> req) {
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(s_.options.max_client_frame);
    ws_.set_option(websocket::stream_base::decorator([sub = subprotocol_, name = s_.options.name](
                                                         websocket::response_type& res) {
      res.set(http::field::server, name);
      res.set(http::field::sec_websocket_protocol, sub);
    }));
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) { self->on_accept(ec); });
  }

  /// A sample for every subscription of its channel.
  void deliver(const SamplePtr& sample) {
    if (closed_) return;
    for (const auto& [sub, channel] : subscriptions_) {
      if (channel != sample->channel) continue;
      Out o{sample, nullptr, {}, observe::kMessageHeaderSize};
      observe::message_data_header(o.header, sub, sample->receive_time_ns);
      enqueue(std::move(o));
    }
  }

  void send_time(std::uint64_t now_ns) {
    if (closed_ || queue_.size() * 2 > s_.options.client_queue_frames) return;
    Out o{nullptr, nullptr, {}, observe::kTimeFrameSize};
    std::uint8_t frame[observe::kTimeFrameSize];
    observe::time_frame(frame, now_ns);
    std::copy(std::begin(frame), std::end(frame), o.header);
    enqueue(std::move(o));
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).close();
  }

  bool closed() const { return closed_; }

 private:
  struct Out {
    SamplePtr sample;                        // message data, or
    std::shared_ptr<const std::string> text;  // a JSON message, or (both null) a time frame
    std::uint8_t header[observe::kMessageHeaderSize] = {};  // the message data's header, or the time frame
    std::size_t header_size = 0;
  };

  void on_accept(beast::error_code ec) {
    if (ec) {
      bump(s_.counters.bad_requests);
      closed_ = true;
      return;
    }
    bump(s_.counters.clients);
    s_.counters.clients_now.fetch_add(1, std::memory_order_relaxed);
    counted_ = true;
    s_.sessions.push_back(weak_from_this());
    send_text(s_.server_info);
    send_text(s_.advertise);
    read();
  }

  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) {
      if (ec == websocket::error::message_too_big) bump(s_.counters.oversized);
      closed_ = true;
      return;
    }
    if (!ws_.got_text()) {
      bump(s_.counters.binary_refused);
      send_status(observe::StatusLevel::kError, "binary frames are refused: this server takes no client publishing");
    } else {
      handle(beast::buffers_to_string(in_.data()));
    }
    in_.consume(in_.size());
    read();
  }

  void handle(const std::string& text) {
    const observe::ClientOp op = observe::parse_client_op(text);
    if (const auto* sub = std::get_if<observe::Subscribe>(&op)) {
      for (const auto& [id, channel] : sub->subscriptions) {
        if (!s_.has_channel(channel)) {
          bump(s_.counters.unknown_channels);
          send_status(observe::StatusLevel::kError, "subscribe: no channel " + std::to_string(channel));
          continue;
        }
        if (subscriptions_.size() >= 64 && !subscriptions_.count(id)) {
          send_status(observe::StatusLevel::kError, "subscribe: at most 64 subscriptions per client");
          continue;
        }
        subscriptions_[id] = channel;
        bump(s_.counters.subscriptions);
      }
    } else if (const auto* unsub = std::get_if<observe::Unsubscribe>(&op)) {
      for (std::uint32_t id : unsub->subscription_ids)
        if (subscriptions_.erase(id)) bump(s_.counters.unsubscriptions);
    } else {
      const auto& refused = std::get<observe::Refused>(op);
      switch (refused.kind) {
        case observe::Refused::Kind::kMalformed: bump(s_.counters.malformed); break;
        case observe::Refused::Kind::kUnknownOp: bump(s_.counters.unknown_ops); break;
        case observe::Refused::Kind::kUnsupported: bump(s_.counters.unsupported_ops); break;
      }
      send_status(observe::StatusLevel::kError, refused.why);
    }
  }

  void send_text(const std::string& text) { enqueue(Out{nullptr, std::make_shared<const std::string>(text)}); }
  void send_status(observe::StatusLevel level, const std::string& message) {
    send_text(observe::status_json(level, message));
  }

  void enqueue(Out o) {
    if (queue_.size() >= s_.options.client_queue_frames) {
      bump(s_.counters.frames_dropped);
      return;
    }
    queue_.push_back(std::move(o));
    if (!writing_) write_next();
  }

  void write_next() {
    if (queue_.empty() || closed_) {
      writing_ = false;
      return;
    }
    writing_ = true;
    const Out& o = queue_.front();
    auto done = [self = shared_from_this()](beast::error_code ec, std::size_t n) { self->on_write(ec, n); };
    if (o.text) {
      ws_.text(true);
      ws_.async_write(net::buffer(*o.text), std::move(done));
    } else {  // the header and the sample's bytes, or the time frame alone
      ws_.binary(true);
      const std::array<net::const_buffer, 2> parts{net::buffer(o.header, o.header_size),
                                                   o.sample ? net::buffer(o.sample->bytes) : net::const_buffer()};
      ws_.async_write(parts, std::move(done));
    }
  }

  void on_write(beast::error_code ec, std::size_t n) {
    if (ec) {
      closed_ = true;
      writing_ = false;
      return;
    }
    bump(s_.counters.frames_sent);
    bump(s_.counters.bytes_sent, n);
    queue_.pop_front();
    write_next();
  }

  Server::Impl& s_;
  websocket::stream<beast::tcp_stream> ws_;
  ConnectionSlot slot_;
  std::string subprotocol_;
  beast::flat_buffer in_;
  std::unordered_map<std::uint32_t, std::uint32_t> subscriptions_;  // subscription id -> channel
  std::deque<Out> queue_;
  bool writing_ = false;
  bool closed_ = false;
  bool counted_ = false;
};

namespace {

/// One HTTP connection until it upgrades to a WebSocket or closes.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(Server::Impl& s, tcp::socket&& socket) : s_(s), stream_(std::move(socket)), slot_(take_slot(s)) {}

  void read() {
    parser_.emplace();
    parser_->header_limit(8 * 1024);
    parser_->body_limit(4 * 1024);
    stream_.expires_after(kHttpTimeout);
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

 private:
  void on_read(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == net::error::operation_aborted || ec == beast::error::timeout) return close();
    if (ec) return refuse(s_.counters.bad_requests, http::status::bad_request, "bad request\n", false);
    http::request<http::string_body> req = parser_->release();
    const std::string_view target(req.target().data(), req.target().size());
    if (websocket::is_upgrade(req)) {
      if (target != "/")
        return refuse(s_.counters.http_refused, http::status::not_found, "no WebSocket at this path: connect to /\n",
                      false);
      const auto offered = req[http::field::sec_websocket_protocol];
      std::string sub = observe::choose_subprotocol(std::string_view(offered.data(), offered.size()));
      if (sub.empty())
        return refuse(s_.counters.bad_requests, http::status::bad_request,
                      "offer the subprotocol foxglove.websocket.v1 or foxglove.sdk.v1\n", false);
      if (s_.counters.clients_now.load(std::memory_order_relaxed) >= s_.options.max_clients)
        return refuse(s_.counters.clients_refused, http::status::service_unavailable, "too many clients\n", false);
      std::make_shared<WsSession>(s_, std::move(stream_), std::move(slot_), std::move(sub))->run(std::move(req));
      return;
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return refuse(s_.counters.http_refused, http::status::method_not_allowed, "GET only\n", req.keep_alive());
    if (target != "/" && target != "/index.html")
      return refuse(s_.counters.http_refused, http::status::not_found, "not found: this server has one page, /\n",
                    req.keep_alive());
    bump(s_.counters.pages_served);
    auto res = std::make_shared<http::response<http::string_body>>(http::status::ok, req.version());
    res->set(http::field::server, s_.options.name);
    res->set(http::field::content_type, "text/html; charset=utf-8");
    res->set(http::field::cache_control, "no-store");
    // Self-contained: nothing is loaded from anywhere, only this server's WebSocket is reached.
    res->set("Content-Security-Policy",
             "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; connect-src ws: wss:; "
             "img-src data:");
    res->keep_alive(req.keep_alive());
    if (req.method() == http::verb::get) res->body() = s_.page;
    res->prepare_payload();
    write(std::move(res));
  }

  /// A request refused, counted under `counter`, with a plain-text answer.
  void refuse(std::atomic<std::uint64_t>& counter, http::status status, const char* text, bool keep_alive) {
    bump(counter);
    auto res = std::make_shared<http::response<http::string_body>>(status, 11);
    res->set(http::field::server, s_.options.name);
    res->set(http::field::content_type, "text/plain; charset=utf-8");
    res->keep_alive(keep_alive);
    res->body() = text;
    res->prepare_payload();
    write(std::move(res));
  }

  void write(std::shared_ptr<http::response<http::string_body>> res) {
    stream_.expires_after(kHttpTimeout);
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec || !res->keep_alive()) return self->close();
      self->read();
    });
  }

  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  Server::Impl& s_;
  beast::tcp_stream stream_;
  ConnectionSlot slot_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace

void Server::Impl::accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (stopped || ec == net::error::operation_aborted) return;
    if (ec) {
      // Out of file descriptors and the like: try again a little later instead of spinning.
      spdlog::warn("segway-bridge: accept: {}", ec.message());
      accept_timer.expires_after(kTimePeriod);
      accept_timer.async_wait([this](beast::error_code e) {
        if (!e && !stopped) accept();
      });
      return;
    }
    bump(counters.connections);
    if (connections_now >= options.max_connections) {
      bump(counters.connections_refused);
      beast::error_code ignored;
      socket.close(ignored);
    } else {
      std::make_shared<HttpSession>(*this, std::move(socket))->read();
    }
    accept();
  });
}

void Server::Impl::on_time() {
  std::erase_if(sessions, [](const std::weak_ptr<WsSession>& w) {  // the closed ones
    const auto s = w.lock();
    return !s || s->closed();
  });
  const auto now = static_cast<std::uint64_t>(timing::realtime_ns());
  for (const auto& w : sessions)
    if (auto s = w.lock()) s->send_time(now);
  time_timer.expires_after(kTimePeriod);
  time_timer.async_wait([this](beast::error_code ec) {
    if (!ec && !stopped) on_time();
  });
}

void Server::Impl::drain() {
  std::vector<SamplePtr> batch;
  {
    std::lock_guard<std::mutex> lock(inbox_mutex);
    batch.swap(inbox);
    drain_posted = false;
  }
  for (const auto& w : sessions)
    if (auto s = w.lock())
      for (const SamplePtr& sample : batch) s->deliver(sample);
}

void check_bind_address(const std::string& address) {
  beast::error_code ec;
  net::ip::make_address_v4(address, ec);
  if (ec) throw std::invalid_argument("--bind " + address + ": not an IPv4 address");
}

Server::Server(ServerOptions options, std::vector<observe::ChannelInfo> channels, std::string page)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(channels), std::move(page))) {}

Server::~Server() { stop(); }

void Server::start() {
  Impl& s = *impl_;
  const std::string where = s.options.address + ":" + std::to_string(s.options.port);
  try {
    const tcp::endpoint endpoint(net::ip::make_address(s.options.address), s.options.port);
    s.acceptor.open(endpoint.protocol());
    s.acceptor.set_option(net::socket_base::reuse_address(true));
    s.acceptor.bind(endpoint);
    s.acceptor.listen(net::socket_base::max_listen_connections);
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot listen on " + where + ": " + e.what());
  }
  s.bound_port = s.acceptor.local_endpoint().port();
  s.server_info = observe::server_info_json(s.options.name, std::to_string(timing::realtime_ns()), s.options.metadata);
  s.accept();
  s.on_time();
  s.thread = std::thread([&s] {
    try {
      s.ioc.run();
    } catch (const std::exception& e) {
      spdlog::error("segway-bridge: server thread: {}", e.what());
    }
  });
}

void Server::stop() {
  Impl& s = *impl_;
  if (!s.thread.joinable()) return;
  net::post(s.ioc, [&s] {
    s.stopped = true;
    beast::error_code ec;
    s.acceptor.close(ec);
    s.time_timer.cancel();
    s.accept_timer.cancel();
    for (const auto& w : s.sessions)
      if (auto session = w.lock()) session->close();
    s.sessions.clear();
  });
  // Let the closes run, then stop whatever is left (an HTTP read waiting for its timeout).
  net::post(s.ioc, [&s] { s.ioc.stop(); });
  s.thread.join();
}

std::uint16_t Server::port() const { return impl_->bound_port; }

const ServerCounters& Server::counters() const { return impl_->counters; }

void Server::on_sample(std::uint32_t channel, std::uint32_t, std::uint64_t log_time_ns, std::uint64_t,
                       const std::uint8_t* data, std::size_t size) {
  Impl& s = *impl_;
  if (s.counters.clients_now.load(std::memory_order_relaxed) == 0) return;
  auto sample = std::make_shared<const Sample>(Sample{channel, log_time_ns, {data, data + size}});
  std::lock_guard<std::mutex> lock(s.inbox_mutex);
  if (s.inbox.size() >= s.options.inbox_frames) {
    bump(s.counters.inbox_dropped);
    return;
  }
  s.inbox.push_back(std::move(sample));
  if (!s.drain_posted) {
    s.drain_posted = true;
    net::post(s.ioc, [&s] { s.drain(); });
  }
}

}  // namespace segway::bridge
