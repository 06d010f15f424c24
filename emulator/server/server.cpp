// SPDX-License-Identifier: MIT
#include "emulator/server/server.hpp"

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <map>
#include <stdexcept>
#include <vector>

#include <utility>  // Boost 1.74 Asio uses std::exchange without including it

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <boost/asio.hpp>

#include "protocol/emulator_wire.hpp"

namespace hil::emulator {

namespace asio = boost::asio;
namespace wire = protocol::wire;
using Clock = std::chrono::steady_clock;

void log_event(const Event& e) {
  spdlog::info("event t={:.6f}s {} {}: {}", static_cast<double>(e.time.count()) * 1e-9, e.source,
               e.kind, printable(e.detail));
}

struct Server::Impl {
  Engine& engine;
  ServerOptions options;
  asio::io_context io;
  asio::signal_set signals{io, SIGINT, SIGTERM};
  asio::steady_timer ticker{io};
  std::optional<asio::local::stream_protocol::acceptor> unix_acceptor;
  std::optional<asio::ip::tcp::acceptor> tcp_acceptor;
  std::string unix_path;
  Clock::time_point last_flush = Clock::now();
  std::uint64_t clients = 0;
  std::uint64_t bridges = 0;    // connections that made device or time requests (controllers)
  std::uint64_t connected = 0;  // of those, alive now
  std::uint64_t open = 0;       // connections open now
  std::function<bool()> tick_hook;
  std::optional<asio::posix::stream_descriptor> watched;
  bool interrupted = false;

  void watch_next() {
    watched->async_wait(asio::posix::stream_descriptor::wait_read,
                        [this](const boost::system::error_code& ec) {
                          if (ec) return;
                          if (tick_hook && tick_hook()) {
                            io.stop();
                            return;
                          }
                          watch_next();
                        });
  }

  Impl(Engine& e, ServerOptions o) : engine(e), options(std::move(o)) {}

  // --- TCP clients' token (ServerOptions::token) --------------------------------------------
  struct Failures {
    std::uint64_t count = 0;
    Clock::time_point until{};  ///< refused until then
  };
  std::map<std::string, Failures> failures;  ///< by client address
  static bool same_token(std::string_view a, std::string_view b) {
    // Every byte of the longer one is looked at, whatever differs where.
    unsigned diff = a.size() != b.size() ? 1U : 0U;
    const std::size_t n = std::max(a.size(), b.size());
    for (std::size_t i = 0; i < n; ++i)
      diff |= static_cast<unsigned char>(i < a.size() ? a[i] : 0) ^
              static_cast<unsigned char>(i < b.size() ? b[i] : 0);
    return diff == 0;
  }
  /// Seconds `address` is still refused for (0: it may try).
  std::int64_t refused_for(const std::string& address) const {
    const auto it = failures.find(address);
    if (it == failures.end() || it->second.until <= Clock::now()) return 0;
    return std::chrono::ceil<std::chrono::seconds>(it->second.until - Clock::now()).count();
  }
  /// A failed attempt: logged, counted, and after 3 in a row the address waits.
  wire::Frame auth_failed(const std::string& address, const std::string& peer,
                          const std::string& what) {
    Failures& f = failures[address];
    ++f.count;
    std::string wait;
    if (f.count >= 3) {
      const auto seconds =
          std::min<std::int64_t>(60, std::int64_t{1} << std::min<std::uint64_t>(f.count - 3, 6));
      f.until = Clock::now() + std::chrono::seconds(seconds);
      wait = fmt::format("; {} refused for {} s", address, seconds);
    }
    if (f.count <= 10 || f.count % 100 == 0)
      spdlog::warn("client {} ({}): refused: {} ({} failed attempt(s) in a row{})", peer, address,
                   what, f.count, wait);
    return wire::Frame{
        0,
        wire::ErrorReply{EACCES, fmt::format("this emulator needs its token and got {}: give the "
                                             "client HIL_TOKEN_FILE (a copy of the token file hil "
                                             "serve named) or HIL_TOKEN (its contents)",
                                             what)}};
  }

  void tick() {
    ticker.expires_after(std::chrono::milliseconds(20));
    ticker.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      engine.tick();
      engine.expire_owner(options.owner_timeout);
      if (Clock::now() - last_flush > std::chrono::milliseconds(500)) {
        engine.flush();
        last_flush = Clock::now();
      }
      if (tick_hook && tick_hook()) {
        io.stop();
        return;
      }
      tick();
    });
  }

  template <typename Socket>
  struct Session : std::enable_shared_from_this<Session<Socket>> {
    Impl& server;
    Socket socket;
    std::string peer;
    std::uint64_t id;
    std::vector<std::uint8_t> inbox;  // bytes received, [0, filled) valid
    std::size_t filled = 0;
    std::vector<std::uint8_t> out;       // replies not yet written
    bool bridge = false;                 // made a device or time request
    bool watcher = false;                // hil exec watching the program it runs (client_start)
    std::optional<wire::Frame> pending;  // a request waiting for the World to get to its time
    std::uint64_t refused = 0;           // error replies, logged only in part
    asio::steady_timer stall;            // a frame left half-sent
    Clock::time_point last_bytes = Clock::now();
    std::string address;        // a TCP client's address ("" for a unix socket)
    bool authenticated = true;  // false: a TCP client that has not given the token yet
    bool close_after_reply = false;

    Session(Impl& s, Socket sock, std::string p, std::uint64_t i, std::string a)
        : server(s),
          socket(std::move(sock)),
          peer(std::move(p)),
          id(i),
          stall(s.io),
          address(std::move(a)),
          authenticated(address.empty() || s.options.token.empty()) {
      ++server.open;
    }
    ~Session() {
      --server.open;
      server.engine.disconnected(id);
      if (refused > kLoggedRefusals)
        spdlog::warn("client {}: {} more refused request(s), not logged one by one", peer,
                     refused - kLoggedRefusals);
      if ((bridge || watcher) && --server.connected == 0 && server.options.stop_when_idle) {
        spdlog::info("the last client left; ending the run");
        server.io.stop();
      }
    }
    static constexpr std::uint64_t kLoggedRefusals = 5;

    /// Handles one decoded request; returns the reply frame, or nullopt to close the connection.
    std::optional<wire::Frame> handle(wire::Frame&& request) {
      if (!authenticated) {
        // The first frame of a TCP client is its Hello with the token; anything else is refused
        // and the connection closed.
        const auto* h = std::get_if<wire::Hello>(&request.body);
        if (h != nullptr && Impl::same_token(h->token, server.options.token)) {
          authenticated = true;
          server.failures.erase(address);
        } else {
          close_after_reply = true;
          return server.auth_failed(address, peer,
                                    h == nullptr       ? "a request before its Hello"
                                    : h->token.empty() ? "no token"
                                                       : "a wrong token");
        }
      }
      if (const auto* h = std::get_if<wire::Hello>(&request.body))
        spdlog::info("client {} connected: pid {} ({})", peer, h->pid, printable(h->client, 200));
      const bool daq = std::holds_alternative<wire::DaqRequest>(request.body);
      // A controller's bridge: it asked for device work or time (hil exec's probe and a second
      // server's liveness check only say Hello, and do not make a run).
      if (!bridge && (std::holds_alternative<wire::I2cTransfer>(request.body) || daq ||
                      std::holds_alternative<wire::Sync>(request.body))) {
        bridge = true;
        ++server.bridges;
        if (!watcher) ++server.connected;
      }
      // hil exec's watch of the program it runs keeps a run going until it has said how the
      // program ended (its client_exit note comes after the program's own connection closed).
      if (const auto* n = std::get_if<wire::Note>(&request.body);
          n != nullptr && !bridge && !watcher && n->kind == "client_start") {
        watcher = true;
        ++server.connected;
      }
      std::optional<wire::Frame> reply;
      try {
        reply = server.engine.handle(std::move(request), id);
      } catch (const std::exception& e) {
        // A device or plant must never take the server down; this is our bug, but keep serving.
        spdlog::error("internal error while serving {}: {}", peer, e.what());
        return wire::Frame{0, wire::ErrorReply{EIO, e.what()}};
      }
      if (!reply) {
        spdlog::warn("client {} sent a reply-type frame; closing", peer);
      } else if (const auto* e = std::get_if<wire::ErrorReply>(&reply->body)) {
        if (++refused <= kLoggedRefusals)
          spdlog::warn("client {}: {}", peer, printable(e->message, 300));
        if (refused == kLoggedRefusals)
          spdlog::warn("client {}: further refusals are counted, not logged", peer);
      } else if (const auto* d = std::get_if<wire::DaqReply>(&reply->body);
                 daq && d != nullptr && d->status != 0) {
        spdlog::debug("DAQ request from {}: {} ({})", peer, d->status, printable(d->message, 300));
      }
      return reply;
    }

    // Waits for readability, then reads without blocking: after a reply the next request has
    // usually not arrived yet, so a speculative read would only cost an EAGAIN system call.
    void read_more() {
      if (inbox.size() - filled < 4096) inbox.resize(std::max<std::size_t>(inbox.size() * 2, 8192));
      auto self = this->shared_from_this();
      socket.async_wait(Socket::wait_read, [self](boost::system::error_code ec) {
        if (ec) return self->closed(ec);
        if (!self->try_read(ec)) return ec ? self->closed(ec) : self->read_more();
        self->serve_buffered();
      });
    }

    /// One non-blocking read into the inbox: true if bytes arrived; false with `ec` clear if
    /// none are there yet.
    bool try_read(boost::system::error_code& ec) {
      const std::size_t n =
          socket.read_some(asio::buffer(inbox.data() + filled, inbox.size() - filled), ec);
      if (ec == asio::error::would_block || ec == asio::error::try_again) {
        ec.clear();
        return false;
      }
      if (ec) return false;
      filled += n;
      last_bytes = Clock::now();
      return true;
    }

    // After a reply, a controller's next request of the same control step usually follows within
    // microseconds (read four counters, write the output). Polling for it for a short while
    // (`poll_after_reply`) answers it without the server going to sleep in epoll and being woken
    // again, which costs more than the request itself on a virtual machine. Other clients and
    // timers wait at most that long.
    void after_reply() {
      if (inbox.size() - filled < 4096) inbox.resize(std::max<std::size_t>(inbox.size() * 2, 8192));
      const auto until = Clock::now() + server.options.poll_after_reply;
      boost::system::error_code ec;
      do {
        if (try_read(ec)) return serve_buffered();
        if (ec) return closed(ec);
      } while (Clock::now() < until);
      read_more();
    }

    void consume(std::size_t used) {
      std::memmove(inbox.data(), inbox.data() + used, filled - used);
      filled -= used;
    }

    void serve_buffered() {
      std::size_t used = 0;
      while (filled - used >= wire::kHeaderSize) {
        std::string error;
        const auto h =
            wire::decode_header(std::span(inbox).subspan(used, wire::kHeaderSize), error);
        if (!h) return reject(error);
        if (filled - used < wire::kHeaderSize + h->length) break;
        auto body = wire::decode_body(
            h->type, std::span(inbox).subspan(used + wire::kHeaderSize, h->length), error);
        if (!body) return reject(error);
        used += wire::kHeaderSize + h->length;
        wire::Frame request{h->seq, std::move(*body)};
        // A request far ahead in virtual time: the World gets there in slices, so that signals
        // and other clients are served meanwhile.
        if (const auto target = server.engine.long_advance(request, id)) {
          consume(used);
          pending = std::move(request);
          return advance_slices(*target);
        }
        if (!answer(std::move(request))) return close_now();
        if (close_after_reply) break;
      }
      consume(used);
      if (filled > 0) watch_stall();
      flush();
    }

    /// Serves `request` and queues its reply; false: close the connection.
    bool answer(wire::Frame&& request) {
      const std::uint32_t seq = request.seq;
      auto reply = handle(std::move(request));
      if (!reply) return false;
      reply->seq = seq;
      wire::encode(*reply, out);
      return true;
    }

    void advance_slices(SimTime target) {
      if (server.engine.advance_for(target, kSlice)) {
        wire::Frame request = std::move(*pending);
        pending.reset();
        if (!answer(std::move(request))) return close_now();
        return serve_buffered();  // the rest of the inbox, then the replies
      }
      auto self = this->shared_from_this();
      asio::post(server.io, [self, target] { self->advance_slices(target); });
    }
    static constexpr std::chrono::milliseconds kSlice{5};

    void flush() {
      if (out.empty()) return read_more();
      auto self = this->shared_from_this();
      asio::async_write(socket, asio::buffer(out),
                        [self](boost::system::error_code ec, std::size_t) {
                          self->out.clear();
                          if (ec) return self->closed(ec);
                          if (self->close_after_reply) return self->close_now();
                          self->after_reply();
                        });
    }

    /// A frame left half-sent for options.stall_timeout closes the connection (its inbox holds
    /// up to one maximal frame, and a stalled client holds no more than that for that long).
    void watch_stall() {
      stall.expires_after(server.options.stall_timeout);
      auto self = this->shared_from_this();
      stall.async_wait([self](const boost::system::error_code& ec) {
        if (ec || self->filled == 0) return;
        if (Clock::now() - self->last_bytes < self->server.options.stall_timeout)
          return self->watch_stall();
        spdlog::warn(
            "closing connection from {}: a frame has been incomplete for {} s", self->peer,
            std::chrono::duration_cast<std::chrono::seconds>(self->server.options.stall_timeout)
                .count());
        self->close_now();
      });
    }

    void reject(const std::string& why) {
      spdlog::warn("closing connection from {}: malformed frame ({})", peer, why);
      close_now();
    }
    void closed(const boost::system::error_code& ec) {
      stall.cancel();  // the session ends (and its connection counts no more) at once
      if (ec == asio::error::eof)
        spdlog::debug("client {} disconnected", peer);
      else if (ec != asio::error::operation_aborted)
        spdlog::debug("client {} dropped: {}", peer, ec.message());
    }
    void close_now() {
      boost::system::error_code ignored;
      socket.close(ignored);
      stall.cancel();
    }
  };

  /// Accepting failed for a reason that does not go away at once (out of file descriptors):
  /// try again after a pause, and say so once per outage.
  bool accept_outage = false;
  asio::steady_timer accept_retry{io};

  template <typename Acceptor>
  void accept(Acceptor& acceptor) {
    acceptor.async_accept([this, &acceptor](boost::system::error_code ec, auto socket) {
      if (ec == asio::error::operation_aborted) return;
      if (ec) {
        if (!accept_outage) spdlog::error("accept failed: {}; retrying every 100 ms", ec.message());
        accept_outage = true;
        accept_retry.expires_after(std::chrono::milliseconds(100));
        accept_retry.async_wait([this, &acceptor](const boost::system::error_code& e) {
          if (!e) accept(acceptor);
        });
        return;
      }
      if (accept_outage) spdlog::info("accepting connections again");
      accept_outage = false;
      std::string address;
      if constexpr (std::is_same_v<decltype(socket), asio::ip::tcp::socket>) {
        boost::system::error_code e;
        address = socket.remote_endpoint(e).address().to_string();
      }
      if (const std::int64_t wait = address.empty() ? 0 : refused_for(address); wait > 0) {
        // An address that failed the token 3 times in a row waits before it may try again.
        std::vector<std::uint8_t> bytes;
        wire::encode(
            wire::Frame{0, wire::ErrorReply{EACCES, fmt::format("too many failed attempts from "
                                                                "{}: try again in {} s",
                                                                address, wait)}},
            bytes);
        boost::system::error_code ignored;
        asio::write(socket, asio::buffer(bytes), ignored);
        socket.close(ignored);
      } else if (open >= options.max_connections) {
        // Over the limit: one Error frame says why, then the connection closes.
        std::vector<std::uint8_t> bytes;
        wire::encode(
            wire::Frame{
                0,
                wire::ErrorReply{EMFILE, fmt::format("the emulator serves at most {} connections",
                                                     options.max_connections)}},
            bytes);
        boost::system::error_code ignored;
        asio::write(socket, asio::buffer(bytes), ignored);
        socket.close(ignored);
        if (!refusing_connections)
          spdlog::warn("refusing connections: {} are open (the limit)", open);
        refusing_connections = true;
      } else {
        refusing_connections = false;
        using Socket = decltype(socket);
        const std::uint64_t id = ++clients;
        const std::string peer = fmt::format("#{}", id);
        boost::system::error_code nb;
        socket.non_blocking(true, nb);
        std::make_shared<Session<Socket>>(*this, std::move(socket), peer, id, address)->read_more();
      }
      accept(acceptor);
    });
  }
  bool refusing_connections = false;
};

Server::Server(Engine& engine, ServerOptions options)
    : impl_(std::make_unique<Impl>(engine, std::move(options))) {
  Impl& s = *impl_;
  const std::string& listen = s.options.listen;
  if (listen.starts_with("unix:")) {
    s.unix_path = listen.substr(5);
    if (s.unix_path.empty()) throw std::invalid_argument("--listen unix:PATH needs a path");
    if (s.unix_path.size() >= sizeof(sockaddr_un::sun_path))
      throw std::invalid_argument(fmt::format("socket path {} is too long", s.unix_path));
    struct stat st {};
    if (::lstat(s.unix_path.c_str(), &st) == 0) {
      if (!S_ISSOCK(st.st_mode))
        throw std::invalid_argument(
            fmt::format("--listen unix:{}: the path exists and is not a socket; not replacing it",
                        s.unix_path));
      // A socket: a live server answers a connect; a stale one (from a killed server) refuses it.
      const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
      sockaddr_un addr{};
      addr.sun_family = AF_UNIX;
      std::memcpy(addr.sun_path, s.unix_path.c_str(), s.unix_path.size());
      const bool live = probe >= 0 && ::connect(probe, reinterpret_cast<const sockaddr*>(&addr),
                                                sizeof addr) == 0;
      if (probe >= 0) ::close(probe);
      if (live)
        throw std::invalid_argument(
            fmt::format("--listen unix:{}: another server is listening there; stop it first or "
                        "choose another path",
                        s.unix_path));
      ::unlink(s.unix_path.c_str());
    }
    try {
      s.unix_acceptor.emplace(s.io, asio::local::stream_protocol::endpoint(s.unix_path));
    } catch (const boost::system::system_error& e) {
      throw std::runtime_error(
          fmt::format("cannot listen on unix:{}: {}", s.unix_path, e.code().message()));
    }
    // Only its owner talks to the emulator, whatever the umask (--socket-mode to share it).
    if (::chmod(s.unix_path.c_str(), s.options.socket_mode) != 0)
      throw std::runtime_error(
          fmt::format("cannot set the mode of unix:{}: {}", s.unix_path, std::strerror(errno)));
  } else if (listen.starts_with("tcp:")) {
    const std::string hp = listen.substr(4);
    const auto colon = hp.rfind(':');
    if (colon == std::string::npos)
      throw std::invalid_argument("--listen tcp:HOST:PORT needs a port");
    const std::string port = hp.substr(colon + 1);
    char* end = nullptr;
    const long number = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end != '\0' || number < 1 || number > 65535)
      throw std::invalid_argument(
          fmt::format("--listen {}: the port must be a number 1..65535", listen));
    try {
      asio::ip::tcp::resolver resolver(s.io);
      const auto endpoints = resolver.resolve(hp.substr(0, colon), port);
      s.tcp_acceptor.emplace(s.io, endpoints.begin()->endpoint());
      s.tcp_acceptor->set_option(asio::ip::tcp::no_delay(true));
    } catch (const boost::system::system_error& e) {
      throw std::runtime_error(fmt::format("cannot listen on {}: {}", listen, e.code().message()));
    }
  } else {
    throw std::invalid_argument(
        fmt::format("--listen \"{}\": expected unix:PATH or tcp:HOST:PORT", listen));
  }
}

Server::~Server() {
  if (!impl_->unix_path.empty()) ::unlink(impl_->unix_path.c_str());
}

void Server::run() {
  Impl& s = *impl_;
  s.signals.async_wait([&s](const boost::system::error_code& ec, int sig) {
    if (ec) return;
    spdlog::info("signal {}: shutting down", sig);
    s.interrupted = true;
    s.io.stop();
  });
  if (s.unix_acceptor) s.accept(*s.unix_acceptor);
  if (s.tcp_acceptor) s.accept(*s.tcp_acceptor);
  s.tick();
  spdlog::info("serving scenario '{}' on {} ({} time)", s.engine.world().scenario().name,
               s.options.listen, s.engine.virtual_time() ? "virtual" : "wall-clock");
  s.io.run();
  s.engine.flush();
}

void Server::serve_for(std::chrono::milliseconds most, const std::function<bool()>& done) {
  Impl& s = *impl_;
  const auto until = Clock::now() + most;
  std::function<bool()> hook = std::move(s.tick_hook);
  s.tick_hook = {};
  while (!done() && Clock::now() < until) {
    s.io.restart();
    s.io.run_for(std::chrono::milliseconds(10));
  }
  s.tick_hook = std::move(hook);
  s.engine.flush();
}

void Server::stop() {
  asio::post(impl_->io, [this] { impl_->io.stop(); });
}
void Server::set_tick_hook(std::function<bool()> hook) { impl_->tick_hook = std::move(hook); }
void Server::watch(int fd) {
  const int copy = ::dup(fd);  // the descriptor object closes its own copy
  if (copy < 0) return;
  impl_->watched.emplace(impl_->io, copy);
  impl_->watch_next();
}
bool Server::interrupted() const { return impl_->interrupted; }
std::uint64_t Server::clients() const { return impl_->bridges; }
bool Server::attended() const { return impl_->bridges > 0 || impl_->connected > 0; }

}  // namespace hil::emulator
