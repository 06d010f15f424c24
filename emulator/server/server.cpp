// SPDX-License-Identifier: MIT
#include "emulator/server/server.hpp"

#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <vector>

#include <utility>  // Boost 1.74 Asio uses std::exchange without including it

#include <boost/asio.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "emulator/daq_service.hpp"
#include "protocol/emulator_wire.hpp"
#include "protocol/pcap.hpp"

namespace hil::emulator {

namespace asio = boost::asio;
namespace wire = protocol::wire;
using Clock = std::chrono::steady_clock;

namespace {

/// Appends to a file and flushes after every write, so an interrupted run keeps whole records.
class FlushingFile {
 public:
  explicit FlushingFile(const std::filesystem::path& path) : file_(std::fopen(path.c_str(), "wb")) {
    if (file_ == nullptr) throw std::runtime_error(fmt::format("cannot open {} for writing", path.string()));
  }
  ~FlushingFile() { std::fclose(file_); }
  FlushingFile(const FlushingFile&) = delete;
  FlushingFile& operator=(const FlushingFile&) = delete;
  void write(const void* data, std::size_t n) {
    std::fwrite(data, 1, n, file_);
    std::fflush(file_);
  }

 private:
  std::FILE* file_;
};

}  // namespace

struct Server::Impl {
  World& world;
  ServerOptions options;
  asio::io_context io;
  asio::signal_set signals{io, SIGINT, SIGTERM};
  asio::steady_timer ticker{io};
  std::optional<asio::local::stream_protocol::acceptor> unix_acceptor;
  std::optional<asio::ip::tcp::acceptor> tcp_acceptor;
  std::string unix_path;
  Clock::time_point start = Clock::now();
  std::uint64_t epoch_ns = 0;  // CLOCK_REALTIME at start, for pcap timestamps
  std::unique_ptr<FlushingFile> pcap;
  std::unique_ptr<FlushingFile> events;
  std::vector<std::uint8_t> record;
  std::uint64_t clients = 0;
  std::function<bool()> tick_hook;
  bool interrupted = false;

  Impl(World& w, ServerOptions o) : world(w), options(std::move(o)) {}

  SimTime now() const { return std::chrono::duration_cast<SimTime>(Clock::now() - start); }

  void record_transfer(std::uint8_t bus, std::span<const protocol::I2cMessage> messages) {
    if (!pcap) return;
    record.clear();
    const std::uint64_t ts = epoch_ns + static_cast<std::uint64_t>(world.now().count());
    for (const auto& m : messages) protocol::pcap::append_message(record, ts, bus, m);
    pcap->write(record.data(), record.size());
  }

  void tick() {
    ticker.expires_after(std::chrono::milliseconds(20));
    ticker.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      world.advance_to(now());
      if (tick_hook && tick_hook()) {
        io.stop();
        return;
      }
      tick();
    });
  }

  /// Handles one decoded request; returns the reply frame, or nullopt to close the connection.
  std::optional<wire::Frame> handle(wire::Frame&& request, const std::string& peer) {
    return std::visit(
        [&](auto& body) -> std::optional<wire::Frame> {
          using T = std::decay_t<decltype(body)>;
          if constexpr (std::is_same_v<T, wire::Hello>) {
            spdlog::info("client {} connected: pid {} ({})", peer, body.pid, body.client);
            return wire::Frame{request.seq, wire::HelloReply{world.scenario().name, world.bus_info(), board_info(world)}};
          } else if constexpr (std::is_same_v<T, wire::I2cTransfer>) {
            world.advance_to(now());
            if (!world.has_bus(body.bus)) {
              return wire::Frame{request.seq, wire::ErrorReply{ENODEV, fmt::format("no emulated bus {}", body.bus)}};
            }
            std::vector<protocol::I2cMessage>& messages = body.messages;  // served in place
            const TransferResult r = world.transfer(body.bus, messages);
            const std::uint64_t bus_ns = world.bus(body.bus).bit_time_ns(r.bits);
            record_transfer(body.bus, messages);
            wire::I2cReply reply{r.status, bus_ns, options.bus_timing ? bus_ns : 0, {}};
            if (r.status == protocol::I2cStatus::kOk) {
              for (auto& m : messages)
                if (m.is_read()) reply.read_data.push_back(std::move(m.data));
            }
            spdlog::trace("bus {} transfer of {} message(s): {}", body.bus, messages.size(),
                          protocol::to_string(r.status));
            return wire::Frame{request.seq, std::move(reply)};
          } else if constexpr (std::is_same_v<T, wire::DaqRequest>) {
            world.advance_to(now());
            wire::DaqReply reply = serve_daq(world, body);
            if (reply.status != 0) spdlog::debug("DAQ request from {}: {} ({})", peer, reply.status, reply.message);
            return wire::Frame{request.seq, std::move(reply)};
          } else if constexpr (std::is_same_v<T, wire::Ping>) {
            return wire::Frame{request.seq, wire::Pong{body.payload}};
          } else {
            spdlog::warn("client {} sent a reply-type frame; closing", peer);
            return std::nullopt;
          }
        },
        request.body);
  }

  template <typename Socket>
  struct Session : std::enable_shared_from_this<Session<Socket>> {
    Impl& server;
    Socket socket;
    std::string peer;
    std::vector<std::uint8_t> inbox;  // bytes received, [0, filled) valid
    std::size_t filled = 0;
    std::vector<std::uint8_t> out;

    Session(Impl& s, Socket sock, std::string p) : server(s), socket(std::move(sock)), peer(std::move(p)) {}

    // Reads whatever has arrived and serves every complete frame in it, so a request costs
    // one read system call on this side.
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
      const std::size_t n = socket.read_some(asio::buffer(inbox.data() + filled, inbox.size() - filled), ec);
      if (ec == asio::error::would_block || ec == asio::error::try_again) {
        ec.clear();
        return false;
      }
      if (ec) return false;
      filled += n;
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

    void serve_buffered() {
      out.clear();
      std::size_t used = 0;
      while (filled - used >= wire::kHeaderSize) {
        std::string error;
        const auto h = wire::decode_header(std::span(inbox).subspan(used, wire::kHeaderSize), error);
        if (!h) return reject(error);
        if (filled - used < wire::kHeaderSize + h->length) break;
        auto body = wire::decode_body(h->type, std::span(inbox).subspan(used + wire::kHeaderSize, h->length), error);
        if (!body) return reject(error);
        used += wire::kHeaderSize + h->length;
        std::optional<wire::Frame> reply;
        try {
          reply = server.handle(wire::Frame{h->seq, std::move(*body)}, peer);
        } catch (const std::exception& e) {
          // A device or plant must never take the server down; this is our bug, but keep serving.
          spdlog::error("internal error while serving {}: {}", peer, e.what());
          reply = wire::Frame{h->seq, wire::ErrorReply{EIO, e.what()}};
        }
        if (!reply) return close_now();
        wire::encode(*reply, out);
      }
      std::memmove(inbox.data(), inbox.data() + used, filled - used);
      filled -= used;
      if (out.empty()) return read_more();
      auto self = this->shared_from_this();
      asio::async_write(socket, asio::buffer(out), [self](boost::system::error_code ec, std::size_t) {
        if (ec) return self->closed(ec);
        self->after_reply();
      });
    }
    void reject(const std::string& why) {
      spdlog::warn("closing connection from {}: malformed frame ({})", peer, why);
      close_now();
    }
    void closed(const boost::system::error_code& ec) {
      if (ec == asio::error::eof) spdlog::debug("client {} disconnected", peer);
      else if (ec != asio::error::operation_aborted) spdlog::debug("client {} dropped: {}", peer, ec.message());
    }
    void close_now() {
      boost::system::error_code ignored;
      socket.close(ignored);
    }
  };

  template <typename Acceptor>
  void accept(Acceptor& acceptor) {
    acceptor.async_accept([this, &acceptor](boost::system::error_code ec, auto socket) {
      if (ec) {
        if (ec != asio::error::operation_aborted) spdlog::error("accept failed: {}", ec.message());
        if (ec == asio::error::operation_aborted) return;
      } else {
        using Socket = decltype(socket);
        const std::string peer = fmt::format("#{}", ++clients);
        boost::system::error_code nb;
        socket.non_blocking(true, nb);
        std::make_shared<Session<Socket>>(*this, std::move(socket), peer)->read_more();
      }
      accept(acceptor);
    });
  }
};

Server::Server(World& world, ServerOptions options)
    : impl_(std::make_unique<Impl>(world, std::move(options))) {
  Impl& s = *impl_;
  timespec rt{};
  clock_gettime(CLOCK_REALTIME, &rt);
  s.epoch_ns = static_cast<std::uint64_t>(rt.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(rt.tv_nsec);
  const std::string& listen = s.options.listen;
  if (listen.starts_with("unix:")) {
    s.unix_path = listen.substr(5);
    if (s.unix_path.empty()) throw std::invalid_argument("--listen unix:PATH needs a path");
    if (s.unix_path.size() >= sizeof(sockaddr_un::sun_path))
      throw std::invalid_argument(fmt::format("socket path {} is too long", s.unix_path));
    ::unlink(s.unix_path.c_str());  // a stale socket from a killed server
    try {
      s.unix_acceptor.emplace(s.io, asio::local::stream_protocol::endpoint(s.unix_path));
    } catch (const boost::system::system_error& e) {
      throw std::runtime_error(fmt::format("cannot listen on unix:{}: {}", s.unix_path, e.code().message()));
    }
  } else if (listen.starts_with("tcp:")) {
    const std::string hp = listen.substr(4);
    const auto colon = hp.rfind(':');
    if (colon == std::string::npos) throw std::invalid_argument("--listen tcp:HOST:PORT needs a port");
    try {
      asio::ip::tcp::resolver resolver(s.io);
      const auto endpoints = resolver.resolve(hp.substr(0, colon), hp.substr(colon + 1));
      s.tcp_acceptor.emplace(s.io, endpoints.begin()->endpoint());
      s.tcp_acceptor->set_option(asio::ip::tcp::no_delay(true));
    } catch (const boost::system::system_error& e) {
      throw std::runtime_error(fmt::format("cannot listen on {}: {}", listen, e.code().message()));
    }
  } else {
    throw std::invalid_argument(fmt::format("--listen \"{}\": expected unix:PATH or tcp:HOST:PORT", listen));
  }
  if (s.options.pcap_path) {
    s.pcap = std::make_unique<FlushingFile>(*s.options.pcap_path);
    const auto header = protocol::pcap::file_header();
    s.pcap->write(header.data(), header.size());
  }
  if (s.options.events_path) s.events = std::make_unique<FlushingFile>(*s.options.events_path);
  world.on_event([&s](const Event& e) {
    spdlog::info("event t={:.6f}s {} {}: {}", static_cast<double>(e.time.count()) * 1e-9, e.source, e.kind, e.detail);
    if (s.events) {
      const std::string line = nlohmann::json{{"t", static_cast<double>(e.time.count()) * 1e-9},
                                              {"source", e.source},
                                              {"kind", e.kind},
                                              {"detail", e.detail}}
                                   .dump() +
                               "\n";
      s.events->write(line.data(), line.size());
    }
  });
}

Server::~Server() {
  impl_->world.on_event({});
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
  spdlog::info("serving scenario '{}' on {} (bus timing {})", s.world.scenario().name, s.options.listen,
               s.options.bus_timing ? "on" : "off");
  s.io.run();
}

void Server::stop() { asio::post(impl_->io, [this] { impl_->io.stop(); }); }
void Server::set_tick_hook(std::function<bool()> hook) { impl_->tick_hook = std::move(hook); }
bool Server::interrupted() const { return impl_->interrupted; }

}  // namespace hil::emulator
