// SPDX-License-Identifier: MIT
// The socket transport waits exactly as long as the call may (issue #19): against a server that
// accepts connections but never answers (hung, or stopped with SIGSTOP), a call fails with
// ETIMEDOUT after its own timeout — shorter and longer than the 2 s it once waited whatever the
// fd's I2C_TIMEOUT said — and every later call (a reconnect and its Hello) does the same.
#include "bridge/socket_transport.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include <gtest/gtest.h>

namespace hil::bridge {
namespace {

namespace wire = protocol::wire;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

/// A unix socket that is listened on and never accepted: connect() succeeds (the backlog), the
/// Hello is never answered.
class HungServer {
 public:
  HungServer() {
    path_ = ::testing::TempDir() + "hil-hung-" + std::to_string(::getpid()) + ".sock";
    ::unlink(path_.c_str());
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path_.c_str());
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd_, 16) != 0)
      ADD_FAILURE() << "cannot listen on " << path_ << ": " << std::strerror(errno);
  }
  ~HungServer() {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
  [[nodiscard]] std::string endpoint() const { return "unix:" + path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

/// One call's result and how long it took, in ms.
std::pair<int, double> timed_call(SocketTransport& t, milliseconds timeout) {
  wire::Frame request{0, wire::Hello{1, "probe", {}}}, reply;
  std::string error;
  const auto start = Clock::now();
  const int rc = t.call(request, reply, timeout, error);
  return {rc, std::chrono::duration<double, std::milli>(Clock::now() - start).count()};
}

TEST(SocketTransportTest, AHungServerCostsEachCallItsOwnTimeout) {
  HungServer server;
  SocketTransport t(server.endpoint());
  // Short: 250 ms (I2C_TIMEOUT = 25). The lower bound is the timeout itself (a wait never ends
  // early); the upper bound only says "not the old fixed 2 s".
  auto [rc, ms] = timed_call(t, milliseconds(250));
  EXPECT_EQ(rc, ETIMEDOUT);
  EXPECT_GE(ms, 250.0);
  EXPECT_LT(ms, 1900.0);
  // The next call reconnects and waits its own timeout again, not a fixed one.
  std::tie(rc, ms) = timed_call(t, milliseconds(100));
  EXPECT_EQ(rc, ETIMEDOUT);
  EXPECT_GE(ms, 100.0);
  EXPECT_LT(ms, 1900.0);
  // Long: 2.6 s, more than the old fixed Hello wait: the call keeps waiting for the server.
  std::tie(rc, ms) = timed_call(t, milliseconds(2600));
  EXPECT_EQ(rc, ETIMEDOUT);
  EXPECT_GE(ms, 2600.0);
}

TEST(SocketTransportTest, NoServerIsAnErrorAtOnce) {
  SocketTransport t("unix:" + ::testing::TempDir() + "hil-nobody-here.sock");
  auto [rc, ms] = timed_call(t, milliseconds(5000));
  EXPECT_EQ(rc, EIO);  // ENOENT/ECONNREFUSED from connect(), reported as the call's EIO
  EXPECT_LT(ms, 4000.0);
}

}  // namespace
}  // namespace hil::bridge
