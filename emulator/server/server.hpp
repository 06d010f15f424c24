// SPDX-License-Identifier: MIT
// `hil serve`: a Boost.Asio server that runs one Engine on one thread (so one implicit strand)
// and answers bridge frames from any number of clients. Device state persists across clients.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "emulator/engine.hpp"

namespace hil::emulator {

struct ServerOptions {
  std::string listen;  ///< "unix:/path" or "tcp:HOST:PORT".
  /// How long a session polls for the client's next request after a reply before it waits in
  /// the event loop (0: never poll).
  std::chrono::microseconds poll_after_reply{50};
  /// Stop when the last client (a connection that made device or time requests) has left, after
  /// at least one came: `hil serve --run-dir`.
  bool stop_when_idle = false;
  /// Limits (docs/serve.md): connections open at once (more get one Error frame EMFILE and
  /// are closed); how long a frame may stay half-sent before its connection is closed; how long
  /// the owner of a virtual clock may make no request before it loses the clock (0: never).
  std::size_t max_connections = 64;
  std::chrono::milliseconds stall_timeout{10'000};
  std::chrono::milliseconds owner_timeout{30'000};
  /// Mode of a unix socket (0600: only its owner may connect, whatever the umask).
  unsigned socket_mode = 0600;
  /// A TCP client's Hello must carry this token before anything else is served ("": none; unix
  /// sockets are guarded by their mode). Compared in constant time; failures are logged, and an
  /// address with 3 failures in a row is refused for 1 s, doubling to 60 s (docs/serve.md).
  std::string token;
};

/// Logs one event at info level (EngineOptions::on_event of `hil serve` and `hil run`).
void log_event(const Event& e);

class Server final {
 public:
  /// Binds the listening socket. Throws std::runtime_error naming the address on failure, and
  /// std::invalid_argument for a malformed listen string or a unix: path that is taken (a live
  /// server answers there, or it is not a socket; a stale socket is replaced).
  Server(Engine& engine, ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Serves until SIGINT/SIGTERM or stop(). Flushes the engine's files before returning.
  void run();
  /// After run() returned: serves on (the same connections, the tick) until `done()` is true,
  /// checked every 10 ms, or `most` has passed; the tick hook is not called meanwhile. `hil run`
  /// lets an interrupted controller's shutdown path reach its devices this way.
  void serve_for(std::chrono::milliseconds most, const std::function<bool()>& done);
  /// Thread-safe.
  void stop();
  /// Called on the server thread every tick (20 ms) after the World is advanced (wall mode);
  /// returning true stops the server (used by `hil run` for its duration and the controller's
  /// exit).
  void set_tick_hook(std::function<bool()> hook);
  /// Also runs the tick hook as soon as `fd` becomes readable (a pidfd: the controller exited),
  /// instead of at the next tick. The fd stays owned by the caller.
  void watch(int fd);
  /// True if run() returned because of SIGINT or SIGTERM.
  [[nodiscard]] bool interrupted() const;
  /// Clients (connections that made device or time requests) so far.
  /// A controller has made a request, or hil exec is watching a program (client_start).
  [[nodiscard]] bool attended() const;
  [[nodiscard]] std::uint64_t clients() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hil::emulator
