// SPDX-License-Identifier: MIT
#include "bridge/socket_transport.hpp"

#include "bridge/real_libc.hpp"

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/un.h>
#include <unistd.h>

#include <sys/time.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>
#include <span>

namespace hil::bridge {

namespace wire = protocol::wire;
using std::chrono::milliseconds;

namespace {

std::int64_t now_ms() { return real::monotonic_ns() / 1'000'000; }

// close() without going through an interposer that may wrap it.
void raw_close(int fd) { ::syscall(SYS_close, fd); }

/// Waits until `fd` has `events` or the deadline passes; 0, ETIMEDOUT or errno.
int wait_for(int fd, short events, std::int64_t deadline_ms) {
  for (;;) {
    const std::int64_t left = deadline_ms - now_ms();
    if (left < 0) return ETIMEDOUT;
    pollfd p{fd, events, 0};
    const int r = real::poll(&p, 1, static_cast<int>(left));
    if (r > 0) return 0;
    if (r == 0) return ETIMEDOUT;
    if (errno != EINTR) return errno;
  }
}

}  // namespace

SocketTransport::SocketTransport(std::string endpoint) : endpoint_(std::move(endpoint)) {}
SocketTransport::~SocketTransport() { disconnect(); }

void SocketTransport::disconnect() {
  if (fd_ >= 0) raw_close(fd_);
  fd_ = -1;
  rcv_timeout_ms_ = -1;
}

void SocketTransport::abandon() { disconnect(); }

int SocketTransport::connect(std::string& error, milliseconds timeout) {
  if (fd_ >= 0) return 0;
  int fd = -1;
  if (endpoint_.starts_with("unix:")) {
    const std::string path = endpoint_.substr(5);
    sockaddr_un addr{};
    if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
      error = "bad socket path in " + endpoint_;
      return EINVAL;
    }
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
      const int e = errno;
      if (fd >= 0) raw_close(fd);
      error = std::string("cannot reach the emulator at ") + endpoint_ + ": " + std::strerror(e);
      return e;
    }
  } else if (endpoint_.starts_with("tcp:")) {
    const std::string hp = endpoint_.substr(4);
    const auto colon = hp.rfind(':');
    if (colon == std::string::npos) {
      error = "expected tcp:HOST:PORT, got " + endpoint_;
      return EINVAL;
    }
    addrinfo hints{};
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* res = nullptr;
    if (::getaddrinfo(hp.substr(0, colon).c_str(), hp.substr(colon + 1).c_str(), &hints, &res) !=
            0 ||
        res == nullptr) {
      error = "cannot resolve " + endpoint_;
      return EHOSTUNREACH;
    }
    fd = ::socket(res->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const int rc = fd < 0 ? -1 : ::connect(fd, res->ai_addr, res->ai_addrlen);
    const int e = errno;
    ::freeaddrinfo(res);
    if (rc != 0) {
      if (fd >= 0) raw_close(fd);
      error = std::string("cannot reach the emulator at ") + endpoint_ + ": " + std::strerror(e);
      return e;
    }
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  } else {
    error = "HIL_CONNECT must be unix:PATH or tcp:HOST:PORT, not \"" + endpoint_ + "\"";
    return EINVAL;
  }
  fd_ = fd;
  char name[64] = "?";
  if (FILE* f = std::fopen("/proc/self/comm", "r")) {
    if (std::fgets(name, sizeof(name), f) != nullptr) name[std::strcspn(name, "\n")] = 0;
    std::fclose(f);
  }
  // A TCP server's token (docs/serve.md): $HIL_TOKEN, or the first line of $HIL_TOKEN_FILE.
  std::string token;
  if (endpoint_.starts_with("tcp:")) {
    if (const char* t = std::getenv("HIL_TOKEN"); t != nullptr && *t != '\0') {
      token = t;
    } else if (const char* path = std::getenv("HIL_TOKEN_FILE"); path != nullptr && *path != '\0') {
      FILE* f = std::fopen(path, "r");
      if (f == nullptr) {
        const int e = errno;
        error = std::string("cannot read HIL_TOKEN_FILE ") + path + ": " + std::strerror(e);
        disconnect();
        return e;
      }
      char line[512] = "";
      if (std::fgets(line, sizeof line, f) != nullptr) line[std::strcspn(line, "\r\n")] = 0;
      std::fclose(f);
      token = line;
    }
  }
  wire::Frame reply;
  const int rc =
      exchange(wire::Frame{0, wire::Hello{static_cast<std::uint32_t>(::getpid()), name, token}},
               reply, timeout, error);
  if (rc != 0) return rc;
  if (const auto* h = std::get_if<wire::HelloReply>(&reply.body)) {
    hello_ = *h;
    return 0;
  }
  if (const auto* e = std::get_if<wire::ErrorReply>(&reply.body)) {
    error = "the emulator at " + endpoint_ + " refused: " + e->message;
    disconnect();
    return e->code != 0 ? e->code : EIO;
  }
  error = "the emulator at " + endpoint_ + " did not answer Hello";
  disconnect();
  return EIO;
}

int SocketTransport::exchange(const wire::Frame& request, wire::Frame& reply, milliseconds timeout,
                              std::string& error) {
  const std::int64_t deadline = now_ms() + timeout.count();
  const std::uint32_t seq = ++seq_;
  out_.clear();
  wire::encode(seq, request.body, out_);
  std::size_t sent = 0;
  while (sent < out_.size()) {
    const ssize_t n = ::send(fd_, out_.data() + sent, out_.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (const int w = wait_for(fd_, POLLOUT, deadline); w != 0) {
        error = "emulator at " + endpoint_ + " not accepting data";
        disconnect();
        return w == ETIMEDOUT ? ETIMEDOUT : EIO;
      }
      continue;
    }
    if (n <= 0) {
      error = "lost the emulator at " + endpoint_ + ": " + std::strerror(errno);
      disconnect();
      return EIO;
    }
    sent += static_cast<std::size_t>(n);
  }
  // Blocking recv with SO_RCVTIMEO: one system call per reply in the common case, where the
  // server writes the whole frame at once.
  // The socket timeout is only changed when it is off by more than 1/8 (one setsockopt per
  // timeout change, not per millisecond that passed); a recv may then overrun the deadline by
  // at most that eighth.
  const std::int64_t left = std::max<std::int64_t>(deadline - now_ms(), 1);
  if (left > rcv_timeout_ms_ || left < rcv_timeout_ms_ - rcv_timeout_ms_ / 8) {
    timeval tv{static_cast<time_t>(left / 1000), static_cast<suseconds_t>((left % 1000) * 1000)};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    rcv_timeout_ms_ = left;
  }
  std::size_t got = 0;
  std::size_t want = wire::kHeaderSize;
  std::optional<wire::Header> header;
  in_.resize(std::max<std::size_t>(in_.size(), 4096));
  while (got < want) {
    if (in_.size() < want) in_.resize(want);
    const ssize_t n = ::recv(fd_, in_.data() + got, in_.size() - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (now_ms() < deadline) continue;  // SO_RCVTIMEO is per call; the deadline is per reply
      error = "the emulator at " + endpoint_ + " did not answer in time";
      disconnect();
      return ETIMEDOUT;
    }
    if (n <= 0) {
      error = "lost the emulator at " + endpoint_ +
              (n == 0 ? ": connection closed" : ": " + std::string(std::strerror(errno)));
      disconnect();
      return EIO;
    }
    got += static_cast<std::size_t>(n);
    if (!header && got >= wire::kHeaderSize) {
      header = wire::decode_header(std::span(in_).first(wire::kHeaderSize), error);
      // (seq 0 Error: the server refused the connection itself — its limit, a waiting address)
      if (!header || (header->seq != seq &&
                      !(header->seq == 0 && header->type == wire::MessageType::kError))) {
        if (header) error = "reply out of sequence";
        error = "bad reply from " + endpoint_ + ": " + error;
        disconnect();
        return EIO;
      }
      want = wire::kHeaderSize + header->length;
    }
  }
  if (got != want) {
    error = "bad reply from " + endpoint_ + ": unsolicited bytes after the reply";
    disconnect();
    return EIO;
  }
  auto body = wire::decode_body(header->type,
                                std::span(in_).subspan(wire::kHeaderSize, header->length), error);
  if (!body) {
    error = "bad reply from " + endpoint_ + ": " + error;
    disconnect();
    return EIO;
  }
  reply = wire::Frame{header->seq, std::move(*body)};
  return 0;
}

int SocketTransport::call(wire::Frame& request, wire::Frame& reply, milliseconds timeout,
                          std::string& error) {
  if (fd_ < 0) {
    // A reconnect waits as long as the call may (the fd's I2C_TIMEOUT, the DAQmx timeout).
    if (const int rc = connect(error, timeout); rc != 0) return rc == ETIMEDOUT ? ETIMEDOUT : EIO;
  }
  return exchange(request, reply, timeout, error);
}

}  // namespace hil::bridge
