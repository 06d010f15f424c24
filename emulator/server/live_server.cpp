// SPDX-License-Identifier: MIT
#include "emulator/server/live_server.hpp"

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <unordered_map>
#include <utility>  // Boost 1.74 Asio uses std::exchange without including it
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "emulator/server/foxglove.hpp"

namespace hil::emulator {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

/// Messages queued by the engine and not yet handed to the viewers, at most this many bytes (a
/// viewer thread that falls this far behind drops the rest, and says so).
constexpr std::size_t kMaxPendingBytes = 64u << 20;
/// A text message from a viewer: subscribe and unsubscribe lists; more is refused.
constexpr std::size_t kMaxClientMessage = 1u << 20;

std::string_view bytes(const std::vector<std::uint8_t>& v) {
  return {reinterpret_cast<const char*>(v.data()), v.size()};
}

/// Whether the Sec-WebSocket-Protocol list offers `want`.
bool offers(std::string_view list, std::string_view want) {
  while (!list.empty()) {
    const auto comma = list.find(',');
    std::string_view item = list.substr(0, comma);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (item == want) return true;
    if (comma == std::string_view::npos) break;
    list.remove_prefix(comma + 1);
  }
  return false;
}

/// The stream under each viewer's WebSocket: a write queues its frame and is done; queued frames
/// go to the socket together, up to kSendBytes in one system call, as soon as the previous send
/// is done. A drain's hundreds of small messages cost a few send calls, not one each (on loopback
/// a send also does the receiver's work, on the engine's CPU). While more than kHoldAtBytes wait,
/// a write of Beast's completes only when the socket has taken them.
class WriteCombiner {
 public:
  using executor_type = beast::tcp_stream::executor_type;
  explicit WriteCombiner(beast::tcp_stream stream) : next_(std::move(stream)) {}
  executor_type get_executor() noexcept { return next_.get_executor(); }
  beast::tcp_stream& next_layer() noexcept { return next_; }
  /// What owns this stream: held while a send is in flight, so the stream outlives it.
  void set_owner(std::weak_ptr<void> owner) { owner_ = std::move(owner); }

  template <class MutableBufferSequence, class ReadHandler>
  auto async_read_some(const MutableBufferSequence& buffers, ReadHandler&& handler) {
    return next_.async_read_some(buffers, std::forward<ReadHandler>(handler));
  }

  /// Beast's writes (the control frames: a pong, the close): each one whole frame.
  template <class ConstBufferSequence, class WriteHandler>
  auto async_write_some(const ConstBufferSequence& buffers, WriteHandler&& handler) {
    return asio::async_initiate<WriteHandler, void(beast::error_code, std::size_t)>(
        [this](auto h, const ConstBufferSequence& b) {
          const std::size_t n = asio::buffer_size(b);
          if (error_) {
            asio::post(get_executor(), beast::bind_front_handler(std::move(h), error_, 0));
            return;
          }
          std::string bytes(n, '\0');
          asio::buffer_copy(asio::buffer(bytes), b);
          push(std::move(bytes), false);
          auto done = std::make_shared<decltype(h)>(std::move(h));
          auto complete = [done, n](beast::error_code ec) { (*done)(ec, ec ? 0 : n); };
          if (buffered() > kHoldAtBytes)
            held_.emplace_back(std::move(complete));
          else
            asio::post(get_executor(), [complete] { complete({}); });
          flush();
        },
        handler, buffers);
  }

  /// Queues one whole unmasked WebSocket message (RFC 6455 §5.2: FIN, opcode 1 text or 2 binary,
  /// the payload length in 7, 16 or 64 bits) made of `parts`; sent at the next flush(). `data`:
  /// run data, which discard_data() may drop. Beside Beast's own frames, never inside one.
  void append_message(bool binary, std::initializer_list<std::string_view> parts, bool data) {
    std::size_t n = 0;
    for (const auto p : parts) n += p.size();
    std::string frame;
    frame.reserve(n + 10);
    frame.push_back(static_cast<char>(0x80 | (binary ? 0x2 : 0x1)));
    if (n < 126) {
      frame.push_back(static_cast<char>(n));
    } else if (n <= 0xFFFF) {
      frame.push_back(static_cast<char>(126));
      for (int i = 1; i >= 0; --i) frame.push_back(static_cast<char>(n >> (8 * i)));
    } else {
      frame.push_back(static_cast<char>(127));
      for (int i = 7; i >= 0; --i) frame.push_back(static_cast<char>(n >> (8 * i)));
    }
    for (const auto p : parts) frame.append(p);
    push(std::move(frame), data);
  }
  /// Drops the run data not yet handed to the socket; how many messages.
  std::uint64_t discard_data() {
    std::uint64_t n = 0;
    std::deque<Frame> keep;
    for (auto& f : waiting_) {
      if (f.data) {
        ++n;
        waiting_bytes_ -= f.bytes.size();
      } else {
        keep.push_back(std::move(f));
      }
    }
    waiting_.swap(keep);
    return n;
  }
  /// Bytes queued and not yet taken by the socket.
  [[nodiscard]] std::size_t buffered() const { return waiting_bytes_ + sent_.size(); }

  /// After everything written has been sent (a close frame first), then the socket's teardown.
  template <class Handler>
  void after_flush(Handler&& h) {
    if (!sending_ && waiting_.empty()) return h(error_);
    flushed_.emplace_back(std::forward<Handler>(h));
  }

  /// Sends what is queued (up to kSendBytes), if nothing is being sent (else when that is done).
  void flush() {
    if (sending_ || waiting_.empty()) return;
    sending_ = true;
    sent_.clear();
    while (!waiting_.empty() && sent_.size() < kSendBytes) {
      sent_ += waiting_.front().bytes;
      waiting_bytes_ -= waiting_.front().bytes.size();
      waiting_.pop_front();
    }
    asio::async_write(next_, asio::buffer(sent_),
                      [this, keep = owner_.lock()](beast::error_code ec, std::size_t) {
                        sending_ = false;
                        sent_.clear();
                        if (ec && !error_) error_ = ec;
                        if (error_) {
                          waiting_.clear();
                          waiting_bytes_ = 0;
                        }
                        auto held = std::move(held_);
                        held_.clear();
                        for (auto& c : held) c(error_);
                        flush();
                        if (!sending_) {
                          auto flushed = std::move(flushed_);
                          flushed_.clear();
                          for (auto& f : flushed) f(error_);
                        }
                      });
  }

 private:
  struct Frame {
    std::string bytes;
    bool data;
  };
  void push(std::string bytes, bool data) {
    waiting_bytes_ += bytes.size();
    waiting_.push_back(Frame{std::move(bytes), data});
  }
  static constexpr std::size_t kHoldAtBytes = 256 * 1024;
  static constexpr std::size_t kSendBytes = 256 * 1024;
  beast::tcp_stream next_;
  std::weak_ptr<void> owner_;
  std::deque<Frame> waiting_;
  std::size_t waiting_bytes_ = 0;
  std::string sent_;
  bool sending_ = false;
  beast::error_code error_;
  std::vector<std::function<void(beast::error_code)>> held_, flushed_;
};

/// Beast closes a WebSocket through its next layer's teardown: what is still buffered first.
template <class TeardownHandler>
void async_teardown(beast::role_type role, WriteCombiner& s, TeardownHandler&& handler) {
  auto h = std::make_shared<std::decay_t<TeardownHandler>>(std::forward<TeardownHandler>(handler));
  s.after_flush([role, &s, h](beast::error_code) {
    using beast::websocket::async_teardown;
    async_teardown(role, s.next_layer(), [h](beast::error_code ec) { (*h)(ec); });
  });
}
inline void teardown(beast::role_type role, WriteCombiner& s, beast::error_code& ec) {
  using beast::websocket::teardown;
  teardown(role, s.next_layer(), ec);
}

}  // namespace

struct LiveServer::Impl : std::enable_shared_from_this<LiveServer::Impl> {
  LiveOptions options;
  asio::io_context io;
  std::optional<asio::executor_work_guard<asio::io_context::executor_type>> work;
  tcp::acceptor acceptor{io};
  std::thread thread;
  std::string endpoint;
  std::string session_id;

  // Shared with the engine's thread.
  mutable std::mutex mutex;
  std::condition_variable changed;
  std::vector<foxglove::Channel> channels;
  struct Item {
    std::uint16_t channel;
    std::uint64_t log_ns;
    std::string payload;
  };
  std::vector<Item> pending;
  std::size_t pending_bytes = 0;
  std::uint64_t overflow = 0;  ///< dropped before reaching the viewers' queues
  std::optional<std::uint64_t> latest_time;
  bool time_dirty = false, drain_posted = false, closed = false;
  std::vector<std::uint32_t> subscribed = std::vector<std::uint32_t>(65536, 0);
  LiveStats totals;
  std::size_t open = 0;     ///< connections (viewers and handshakes) open now
  std::size_t viewers = 0;  ///< of those, WebSocket viewers

  // The io thread only.
  struct Conn;
  std::vector<std::shared_ptr<Conn>> conns;
  std::uint64_t reported_overflow = 0;

  struct Conn : std::enable_shared_from_this<Conn> {
    Impl& server;
    std::string peer;
    std::optional<beast::tcp_stream> stream;
    std::optional<websocket::stream<WriteCombiner>> ws;
    beast::flat_buffer buffer;
    std::optional<http::request_parser<http::string_body>> parser;
    http::request<http::string_body> request;  // the upgrade request, kept for async_accept
    http::response<http::string_body> refusal;
    std::map<std::uint32_t, std::uint16_t> subs;            // subscription id → channel
    std::unordered_map<std::uint16_t, std::uint32_t> chan;  // channel → subscription id
    bool closing = false, gone = false, viewer = false;
    std::uint64_t dropped = 0, dropped_told = 0;

    Conn(Impl& s, tcp::socket socket) : server(s) {
      boost::system::error_code ec;
      const auto ep = socket.remote_endpoint(ec);
      peer = ec ? "?" : fmt::format("{}:{}", ep.address().to_string(), ep.port());
      stream.emplace(std::move(socket));
    }

    void start() {
      parser.emplace();
      parser->header_limit(16 * 1024);
      parser->body_limit(4096);
      stream->expires_after(std::chrono::seconds(10));
      auto self = shared_from_this();
      http::async_read(*stream, buffer, *parser,
                       [self](beast::error_code ec, std::size_t) { self->on_request(ec); });
    }

    void refuse(http::status status, std::string body) {
      server.count_refused();
      refusal = http::response<http::string_body>(status, 11);
      refusal.set(http::field::server, "hil-bridge");
      refusal.set(http::field::content_type, "text/plain; charset=utf-8");
      refusal.keep_alive(false);
      refusal.body() = std::move(body);
      refusal.prepare_payload();
      auto self = shared_from_this();
      http::async_write(*stream, refusal, [self](beast::error_code, std::size_t) {
        beast::error_code ignored;
        self->stream->socket().shutdown(tcp::socket::shutdown_both, ignored);
        self->finish();
      });
    }

    void on_request(beast::error_code ec) {
      if (ec) return finish();
      const auto& req = parser->get();
      const std::string hint = fmt::format(
          "This is hil-bridge's live view, a Foxglove WebSocket server ({}). Open Foxglove or "
          "Lichtblick, choose \"Open connection\" > \"Foxglove WebSocket\" and enter "
          "ws://{}\n",
          foxglove::kSubprotocol, server.endpoint);
      if (!websocket::is_upgrade(req)) return refuse(http::status::upgrade_required, hint);
      // (the offer may come in several header lines, RFC 7230 §3.2.2)
      bool offered = false;
      for (auto [it, end] = req.equal_range(http::field::sec_websocket_protocol); it != end; ++it)
        offered = offered || offers(std::string_view(it->value().data(), it->value().size()),
                                    foxglove::kSubprotocol);
      if (!offered)
        return refuse(http::status::bad_request,
                      fmt::format("the WebSocket request does not offer the subprotocol {}.\n{}",
                                  foxglove::kSubprotocol, hint));
      if (server.viewers_now() >= server.options.max_viewers)
        return refuse(http::status::service_unavailable,
                      fmt::format("this live view serves at most {} viewers at once\n",
                                  server.options.max_viewers));
      stream->expires_never();
      ws.emplace(std::move(*stream));
      stream.reset();
      ws->next_layer().set_owner(weak_from_this());
      // The handshake within 10 s; a viewer may then stay silent (it only listens).
      websocket::stream_base::timeout timeouts{};
      timeouts.handshake_timeout = std::chrono::seconds(10);
      timeouts.idle_timeout = websocket::stream_base::none();
      timeouts.keep_alive_pings = false;
      ws->set_option(timeouts);
      ws->set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
        res.set(http::field::sec_websocket_protocol, std::string(foxglove::kSubprotocol));
        res.set(http::field::server, "hil-bridge");
      }));
      ws->read_message_max(kMaxClientMessage);
      ws->auto_fragment(false);  // one frame per message
      auto self = shared_from_this();
      request = parser->release();
      ws->async_accept(request, [self](beast::error_code e) { self->on_accept(e); });
    }

    void on_accept(beast::error_code ec) {
      if (ec) return finish();
      server.accepted(*this);
      read();
    }

    void read() {
      buffer.clear();
      auto self = shared_from_this();
      ws->async_read(buffer, [self](beast::error_code ec, std::size_t) {
        if (ec) return self->finish();
        if (!self->ws->got_text()) {
          self->status(foxglove::Level::kError,
                       "binary messages are not accepted: this server does not offer "
                       "clientPublish or services");
        } else {
          const auto data = self->buffer.cdata();
          self->server.client_message(
              *self, std::string_view(static_cast<const char*>(data.data()), data.size()));
        }
        self->read();
      });
    }

    /// Queues one message; false (and counted) if the viewer's queue is full.
    /// Queues one message made of `parts` (sent at the next flush()); false (and counted) if the
    /// viewer's queue is full.
    static constexpr std::size_t kStatusSlack = 256 * 1024;
    bool send(std::initializer_list<std::string_view> parts, bool binary, bool always = false) {
      if (!ws || !viewer || gone || closing) return false;
      WriteCombiner& out = ws->next_layer();
      std::size_t n = 0;
      for (const auto p : parts) n += p.size();
      // A status may go beyond the queue's limit by kStatusSlack (what the viewer must hear:
      // its drops, the end), never further (a viewer that sends errors and never reads).
      const std::size_t limit = server.options.max_queued_bytes + (always ? kStatusSlack : 0);
      if (out.buffered() + n > limit) {
        if (!always) ++dropped;
        return false;
      }
      out.append_message(binary, parts, !always);
      return true;
    }
    void flush() {
      if (ws && !gone) ws->next_layer().flush();
    }
    /// A status message, sent at once.
    void status(foxglove::Level level, std::string_view message) {
      const std::string text = foxglove::status(level, message);
      send({text}, false, true);
      flush();
    }

    /// Tells the viewer how much it missed since it was last told (its queue was full).
    void report_drops() {
      if (dropped == dropped_told) return;
      const std::uint64_t n = dropped - dropped_told;
      dropped_told = dropped;
      status(foxglove::Level::kWarning,
             fmt::format("{} message(s) dropped: this viewer receives more slowly than the run "
                         "makes them ({} in all); run.mcap has every one",
                         n, dropped));
    }

    /// Sends what is queued and `why`, then closes normally (Beast's close frame follows them).
    void begin_close(std::string_view why) {
      if (gone) return;
      if (!ws || !viewer) {  // not a viewer yet (its handshake): just closed
        beast::error_code ignored;
        (ws ? beast::get_lowest_layer(*ws) : *stream).socket().close(ignored);
        return finish();
      }
      // What it has not received of the run by now it will not: dropped, and said.
      if (const std::uint64_t n = ws->next_layer().discard_data(); n > 0) {
        dropped += n;
        server.discarded(n);
      }
      report_drops();
      if (!why.empty()) status(foxglove::Level::kInfo, why);
      closing = true;
      auto self = shared_from_this();
      ws->async_close(websocket::close_code::normal, [self](beast::error_code) { self->finish(); });
    }

    /// Closes the socket: what is pending on it ends with an error (the server is stopping).
    void abort() {
      beast::error_code ignored;
      if (ws) beast::get_lowest_layer(*ws).socket().close(ignored);
      if (stream) stream->socket().close(ignored);
    }

    /// The connection is over (closed, failed or refused): it leaves the server.
    void finish() {
      if (gone) return;
      gone = true;
      server.left(*this);
    }
  };

  static constexpr std::size_t kMaxHandshakes = 16;
  std::size_t open_now() {
    std::lock_guard lock(mutex);
    return open;
  }
  void count_refused() {
    std::lock_guard lock(mutex);
    ++totals.refused;
  }
  std::size_t viewers_now() const {
    std::size_t n = 0;
    for (const auto& c : conns)
      if (c->ws && !c->gone) ++n;
    return n;
  }

  void accept() {
    acceptor.async_accept([self = shared_from_this()](boost::system::error_code ec,
                                                      tcp::socket socket) {
      if (ec == asio::error::operation_aborted) return;
      if (!ec && self->open_now() >= self->options.max_viewers + kMaxHandshakes) {
        // A flood of connections that never finish a handshake: closed at once, so they cannot
        // take the process's descriptors (the run's files, the controller's socket).
        boost::system::error_code ignored;
        socket.close(ignored);
        self->count_refused();
      } else if (!ec) {
        auto conn = std::make_shared<Conn>(*self, std::move(socket));
        self->conns.push_back(conn);
        {
          std::lock_guard lock(self->mutex);
          ++self->open;
        }
        conn->start();
      }
      if (ec) {
        // Out of descriptors and the like: try again shortly.
        auto retry = std::make_shared<asio::steady_timer>(self->io, std::chrono::milliseconds(100));
        retry->async_wait([self, retry](const boost::system::error_code& e) {
          if (!e) self->accept();
        });
        return;
      }
      self->accept();
    });
  }

  /// A viewer is connected: server info, every channel known so far, the run's time.
  void accepted(Conn& c) {
    std::vector<foxglove::Channel> known;
    std::optional<std::uint64_t> now;
    c.viewer = true;
    {
      std::lock_guard lock(mutex);
      ++totals.viewers;
      ++viewers;
      known = channels;
      now = latest_time;
    }
    static constexpr std::string_view kCaps[] = {"time"};
    const std::pair<std::string, std::string> meta[] = {{"program", "hil-bridge"}};
    if (!drain_timer_running) drain_periodically();
    const std::string info = foxglove::server_info(options.name, kCaps, meta, session_id);
    const std::string advertised = foxglove::advertise(known);
    c.send({info}, false, true);
    c.send({advertised}, false, true);
    if (now) {
      std::vector<std::uint8_t> t;
      foxglove::time(t, *now);
      c.send({bytes(t)}, true, true);
    }
    c.flush();
    spdlog::info("live view: viewer {} connected", c.peer);
  }

  void client_message(Conn& c, std::string_view text) {
    const foxglove::ClientMessage m = foxglove::parse_client(text);
    std::vector<std::string> problems;  // one status per message, naming the first few
    const auto tell = [&](foxglove::Level level, std::string_view what, std::size_t of) {
      if (problems.empty()) return;
      std::string text = fmt::format("{}: {} of {} refused: ", what, problems.size(), of);
      for (std::size_t i = 0; i < problems.size() && i < 5; ++i)
        text += (i > 0 ? "; " : "") + problems[i];
      if (problems.size() > 5) text += "; …";
      c.status(level, text);
    };
    if (const auto* s = std::get_if<foxglove::Subscribe>(&m)) {
      for (const auto& sub : s->subscriptions) {
        bool known = false;
        {
          std::lock_guard lock(mutex);
          known = std::any_of(channels.begin(), channels.end(),
                              [&](const foxglove::Channel& ch) { return ch.id == sub.channel; });
        }
        if (!known) {
          problems.push_back(fmt::format("no channel {} (see the advertise message)", sub.channel));
        } else if (c.subs.contains(sub.id)) {
          problems.push_back(fmt::format("subscription id {} is in use", sub.id));
        } else if (c.chan.contains(static_cast<std::uint16_t>(sub.channel))) {
          problems.push_back(fmt::format("channel {} is subscribed already (subscription {})",
                                         sub.channel,
                                         c.chan[static_cast<std::uint16_t>(sub.channel)]));
        } else {
          const auto ch = static_cast<std::uint16_t>(sub.channel);
          c.subs[sub.id] = ch;
          c.chan[ch] = sub.id;
          std::lock_guard lock(mutex);
          ++subscribed[ch];
          ++totals.subscriptions;
          changed.notify_all();
        }
      }
      tell(foxglove::Level::kError, "subscribe", s->subscriptions.size());
    } else if (const auto* u = std::get_if<foxglove::Unsubscribe>(&m)) {
      for (const std::uint32_t id : u->ids) {
        const auto it = c.subs.find(id);
        if (it == c.subs.end()) {
          problems.push_back(fmt::format("no subscription {}", id));
          continue;
        }
        c.chan.erase(it->second);
        {
          std::lock_guard lock(mutex);
          --subscribed[it->second];
        }
        c.subs.erase(it);
      }
      tell(foxglove::Level::kWarning, "unsubscribe", u->ids.size());
    } else if (const auto* x = std::get_if<foxglove::Unsupported>(&m)) {
      c.status(foxglove::Level::kError,
               fmt::format("\"{}\" is not supported: this server offers subscribe and unsubscribe "
                           "(capabilities: time)",
                           x->op.substr(0, 100)));
    } else if (const auto* e = std::get_if<foxglove::Malformed>(&m)) {
      c.status(foxglove::Level::kError, fmt::format("message not understood: {}", e->why));
    }
  }

  void left(Conn& c) {
    {
      std::lock_guard lock(mutex);
      for (const auto& [id, ch] : c.subs) --subscribed[ch];
      --open;
      if (c.viewer) --viewers;
      changed.notify_all();
    }
    c.subs.clear();
    c.chan.clear();
    if (c.ws) spdlog::info("live view: viewer {} left", c.peer);
    std::erase_if(conns, [&](const std::shared_ptr<Conn>& p) { return p.get() == &c; });
  }

  /// The engine's thread: what it queued is handed over by the drain timer (update_interval),
  /// so a message costs the engine a lock and a copy, not a wake-up of this thread; a large
  /// backlog (a virtual-time run) is handed over at once.
  /// The io thread: once every viewer has taken what is queued for it, or at `until`, closes them.
  void close_when_sent(Clock::time_point until, const std::string& why) {
    const bool sent = std::all_of(conns.begin(), conns.end(), [](const std::shared_ptr<Conn>& c) {
      return !c->ws || !c->viewer || c->ws->next_layer().buffered() == 0;
    });
    if (!sent && Clock::now() < until && !stopped) {
      close_timer.expires_after(std::chrono::milliseconds(10));
      close_timer.async_wait(
          [self = shared_from_this(), until, why](const boost::system::error_code& ec) {
            if (!ec) self->close_when_sent(until, why);
          });
      return;
    }
    const auto all = conns;
    for (const auto& c : all) c->begin_close(why);
  }
  void discarded(std::uint64_t n) {
    std::lock_guard lock(mutex);
    totals.messages_sent -= std::min(totals.messages_sent, n);
    totals.messages_dropped += n;
  }

  void post_drain_locked(bool now = false) {
    if (drain_posted || (!now && pending_bytes < kDrainAtBytes)) return;
    drain_posted = true;
    asio::post(io, [self = shared_from_this()] { self->drain(); });
  }
  static constexpr std::size_t kDrainAtBytes = 1u << 20;
  asio::steady_timer drain_timer{io};
  /// close()'s wait for the viewers to take what is queued: a timer of its own, which the periodic
  /// drain's (a completion of it may already be queued when close() begins) never re-arms.
  asio::steady_timer close_timer{io};
  bool drain_timer_running = false;
  bool stopped = false;  ///< close(): no timer is armed again
  bool closing = false;  ///< close() has begun (on the io thread): no periodic drain any more
  void drain_periodically() {
    if (stopped || closing) return;
    drain_timer_running = true;
    drain_timer.expires_after(options.update_interval);
    drain_timer.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
      if (ec || self->closing) return;
      self->drain();
      self->drain_periodically();
    });
  }

  /// Hands what the engine queued to the viewers (the io thread).
  void drain() {
    std::vector<Item> items;
    std::optional<std::uint64_t> t;
    std::uint64_t lost = 0;
    {
      std::lock_guard lock(mutex);
      drain_posted = false;
      items.swap(pending);
      pending_bytes = 0;
      if (time_dirty) t = latest_time;
      time_dirty = false;
      lost = overflow;
    }
    std::uint64_t sent = 0, dropped = 0;
    std::vector<std::uint8_t> frame;
    for (const Item& item : items) {
      for (const auto& c : conns) {
        const auto it = c->chan.find(item.channel);
        if (it == c->chan.end()) continue;
        frame.clear();
        foxglove::message_data(frame, it->second, item.log_ns, {});  // the header
        if (c->send({bytes(frame), item.payload}, true))
          ++sent;
        else
          ++dropped;
      }
    }
    if (lost != reported_overflow) {
      for (const auto& c : conns) c->dropped += lost - reported_overflow;
      dropped += lost - reported_overflow;
      reported_overflow = lost;
    }
    for (const auto& c : conns) c->report_drops();
    {
      std::lock_guard lock(mutex);
      totals.messages_sent += sent;
      totals.messages_dropped += dropped;
    }
    if (t) send_time(*t);
    for (const auto& c : conns) c->flush();
  }

  /// The run's clock to every viewer (once per drain: every update_interval, and at the end).
  std::optional<std::uint64_t> time_sent;
  void send_time(std::uint64_t t) {
    if (time_sent == t) return;  // the same reading again (the end, right after a drain)
    time_sent = t;
    std::vector<std::uint8_t> frame;
    foxglove::time(frame, t);
    for (const auto& c : conns) c->send({bytes(frame)}, true, true);
  }
};

LiveServer::LiveServer(LiveOptions options) : impl_(std::make_shared<Impl>()) {
  Impl& s = *impl_;
  s.options = std::move(options);
  std::string host = "127.0.0.1";
  std::string port = s.options.listen;
  if (const auto colon = port.rfind(':'); colon != std::string::npos) {
    host = port.substr(0, colon);
    port = port.substr(colon + 1);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
      host = host.substr(1, host.size() - 2);
    if (host.empty())
      throw std::invalid_argument(
          fmt::format("--live {}: no host before ':' (give PORT or HOST:PORT)", s.options.listen));
  }
  char* end = nullptr;
  const long number = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || port.find_first_not_of("0123456789") != std::string::npos || *end != '\0' ||
      number < 0 || number > 65535)
    throw std::invalid_argument(fmt::format(
        "--live {}: expected PORT or HOST:PORT with a port 0..65535", s.options.listen));
  try {
    tcp::resolver resolver(s.io);
    const auto endpoints = resolver.resolve(host, port);
    const tcp::endpoint ep = endpoints.begin()->endpoint();
    s.acceptor.open(ep.protocol());
    s.acceptor.set_option(tcp::acceptor::reuse_address(true));
    s.acceptor.bind(ep);
    s.acceptor.listen();
    const auto bound = s.acceptor.local_endpoint();
    s.endpoint = bound.address().is_v6()
                     ? fmt::format("[{}]:{}", bound.address().to_string(), bound.port())
                     : fmt::format("{}:{}", bound.address().to_string(), bound.port());
  } catch (const boost::system::system_error& e) {
    throw std::runtime_error(
        fmt::format("--live {}: cannot listen there: {}", s.options.listen, e.code().message()));
  }
  s.session_id = std::to_string(
      std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
          .count());
  s.work.emplace(s.io.get_executor());
  s.accept();
  s.thread = std::thread([impl = impl_] {
    try {
      impl->io.run();
    } catch (const std::exception& e) {
      spdlog::error("live view stopped: {}", e.what());
    }
  });
}

LiveServer::~LiveServer() { close("", std::chrono::milliseconds(0)); }

std::string LiveServer::endpoint() const { return impl_->endpoint; }

bool LiveServer::wait_for_viewer(std::chrono::milliseconds timeout,
                                 const std::function<bool()>& stop) {
  const auto until = Clock::now() + timeout;
  std::unique_lock lock(impl_->mutex);
  while (impl_->totals.subscriptions == 0) {
    if (Clock::now() >= until || (stop && stop())) return false;
    impl_->changed.wait_for(lock, std::chrono::milliseconds(50));
  }
  // A viewer subscribes to its panels' topics one message after another: the run starts once
  // no more have come for 200 ms (at most 2 s after the first). Other wake-ups (a connection
  // that leaves) do not count as quiet.
  const auto settle_until = Clock::now() + std::chrono::seconds(2);
  std::uint64_t seen = impl_->totals.subscriptions;
  auto quiet_from = Clock::now();
  while (Clock::now() - quiet_from < std::chrono::milliseconds(200) &&
         Clock::now() < settle_until && !(stop && stop())) {
    impl_->changed.wait_until(lock,
                              std::min(quiet_from + std::chrono::milliseconds(200), settle_until));
    if (impl_->totals.subscriptions != seen) {
      seen = impl_->totals.subscriptions;
      quiet_from = Clock::now();
    }
  }
  return true;
}

void LiveServer::close(std::string_view why, std::chrono::milliseconds wait) {
  Impl& s = *impl_;
  if (!s.thread.joinable()) return;
  {
    std::lock_guard lock(s.mutex);
    s.closed = true;
  }
  // On the io thread: what the run queued last and its clock's last reading go out; the viewers
  // get up to `wait` to take what is queued for them; then what they have not taken is dropped
  // (and said), the reason is sent and the connections are closed normally.
  const auto until = Clock::now() + wait;
  asio::post(s.io, [impl = impl_, until, text = std::string(why)] {
    boost::system::error_code ignored;
    impl->acceptor.close(ignored);
    impl->closing = true;
    impl->drain_timer.cancel();
    impl->drain();
    impl->close_when_sent(until, text);
  });
  {
    std::unique_lock lock(s.mutex);
    s.changed.wait_for(lock, wait + kCloseWait, [&] { return s.open == 0; });
  }
  s.work.reset();
  s.io.stop();
  s.thread.join();
  // What is still pending (a viewer that never read its close) is cancelled and run to its end,
  // so nothing holds the server after this.
  s.stopped = true;
  s.drain_timer.cancel();
  s.close_timer.cancel();
  for (const auto& c : s.conns) c->abort();
  s.io.restart();
  s.io.run_for(std::chrono::milliseconds(100));
  s.conns.clear();
}

LiveStats LiveServer::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->totals;
}

nlohmann::json LiveServer::summary() const {
  const LiveStats s = stats();
  return {{"endpoint", endpoint()},
          {"viewers", s.viewers},
          {"subscriptions", s.subscriptions},
          {"messages_sent", s.messages_sent},
          {"messages_dropped", s.messages_dropped},
          {"refused", s.refused}};
}

void LiveServer::channel(std::uint16_t id, std::string_view topic, std::string_view schema_name,
                         std::string_view schema) {
  foxglove::Channel ch{
      id, std::string(topic), "json", std::string(schema_name), std::string(schema), "jsonschema"};
  std::lock_guard lock(impl_->mutex);
  if (impl_->closed) return;
  // Declared again (McapLog::declare before the engine, then the engine's): the same is kept.
  const auto same = std::find_if(impl_->channels.begin(), impl_->channels.end(),
                                 [&](const foxglove::Channel& c) { return c.id == id; });
  if (same != impl_->channels.end()) {
    if (same->topic == ch.topic && same->schema == ch.schema) return;
    *same = ch;
  } else {
    impl_->channels.push_back(ch);
  }
  // Viewers already connected learn of it now.
  asio::post(impl_->io, [impl = impl_, ch] {
    const foxglove::Channel one[] = {ch};
    for (const auto& c : impl->conns)
      if (c->ws) {
        const std::string advertised = foxglove::advertise(one);
        c->send({advertised}, false, true);
        c->flush();
      }
  });
}

void LiveServer::message(std::uint16_t id, std::uint64_t log_ns, std::string_view payload) {
  Impl& s = *impl_;
  std::lock_guard lock(s.mutex);
  if (s.closed || s.subscribed[id] == 0) return;
  if (s.pending_bytes + payload.size() > kMaxPendingBytes) {
    ++s.overflow;
    return;
  }
  s.pending_bytes += payload.size();
  s.pending.push_back(Impl::Item{id, log_ns, std::string(payload)});
  s.post_drain_locked();
}

void LiveServer::time(std::uint64_t log_ns) {
  Impl& s = *impl_;
  std::lock_guard lock(s.mutex);
  if (s.closed) return;
  s.latest_time = log_ns;  // a viewer that connects later gets it first
  if (s.viewers == 0) return;
  s.time_dirty = true;
  s.post_drain_locked();
}

void LiveServer::finished() {
  Impl& s = *impl_;
  std::lock_guard lock(s.mutex);
  if (s.closed) return;
  s.time_dirty = s.latest_time.has_value();
  s.post_drain_locked(true);
}

}  // namespace hil::emulator
