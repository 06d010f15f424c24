// SPDX-License-Identifier: MIT
#include "apps/hil/campaign_worker.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <stdexcept>

#include <fmt/format.h>

#include "apps/hil/campaign.hpp"
#include "apps/hil/entry.hpp"
#include "apps/hil/run.hpp"
#include "apps/hil/verdict.hpp"

namespace hil::app {

long max_rss_kb() {
  std::ifstream in("/proc/self/status");
  for (std::string l; std::getline(in, l);)
    if (l.rfind("VmHWM:", 0) == 0) return std::strtol(l.c_str() + 6, nullptr, 10);
  return -1;
}

// A worker's two pipes, at fixed numbers in it: the executor's tasks come in on one (a run's log
// and its `hil run` arguments), "pid N" (its controller started) and "end RC PEAK_KB" go out on
// the other.
constexpr int kTaskFd = 3;
constexpr int kReplyFd = 4;

namespace {

bool write_all(int fd, const std::string& data) {
  std::size_t at = 0;
  while (at < data.size()) {
    const ssize_t n = ::write(fd, data.data() + at, data.size() - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    at += static_cast<std::size_t>(n);
  }
  return true;
}

/// Reads exactly `n` bytes; false at EOF or on an error.
bool read_exact(int fd, char* to, std::size_t n) {
  while (n > 0) {
    const ssize_t got = ::read(fd, to, n);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return false;
    to += got;
    n -= static_cast<std::size_t>(got);
  }
  return true;
}

std::string frame(const std::vector<std::string>& words) {
  std::string out;
  auto put = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), sizeof v); };
  put(static_cast<std::uint32_t>(words.size()));
  for (const auto& w : words) {
    put(static_cast<std::uint32_t>(w.size()));
    out += w;
  }
  return out;
}

/// The next task (the log, then the arguments); false when the executor closed the pipe.
bool read_task(int fd, std::vector<std::string>& words) {
  std::uint32_t n = 0;
  if (!read_exact(fd, reinterpret_cast<char*>(&n), sizeof n)) return false;
  words.assign(n, std::string());
  for (auto& w : words) {
    std::uint32_t len = 0;
    if (!read_exact(fd, reinterpret_cast<char*>(&len), sizeof len)) return false;
    w.resize(len);
    if (len > 0 && !read_exact(fd, w.data(), len)) return false;
  }
  return n >= 1;
}

/// A worker's life: one run after another, each `hil run` called in this process (no fork, no
/// exec of hil, no guardian per run: docs/campaigns.md "Performance"), until the executor closes
/// the task pipe. Between runs SIGINT and SIGTERM have their default action: the worker ends.
[[noreturn]] void worker_main(const std::function<int(int, char**)>& run_here) {
  set_campaign_worker(kReplyFd);
  // What a run allocates and frees stays this process's for the next one (no page faults for it
  // again); the peak is one run's.
  ::mallopt(M_MMAP_THRESHOLD, 32 << 20);  // (glibc's largest)
  ::mallopt(M_TRIM_THRESHOLD, 256 << 20);
  for (;;) {
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    std::vector<std::string> task;
    if (!read_task(kTaskFd, task)) ::_exit(0);
    int rc = kCampaignInfraError;
    const int out = ::open(task[0].c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (out >= 0) {
      ::dup2(out, 1);
      ::dup2(out, 2);
      ::close(out);
      std::vector<std::string> argv(task.begin() + 1, task.end());
      std::vector<char*> cargv;
      for (auto& a : argv) cargv.push_back(a.data());
      cargv.push_back(nullptr);
      rc = run_here ? run_here(static_cast<int>(argv.size()), cargv.data())
                    : hil_main(static_cast<int>(argv.size()), cargv.data());
      std::cout.flush();
      std::cerr.flush();
      std::fflush(nullptr);
    }
    ::close_range(kReplyFd + 1, ~0U, 0);  // whatever the run left open
    if (!write_all(kReplyFd, fmt::format("end {} {}\n", rc, max_rss_kb()))) ::_exit(0);
    // Interrupted, or stopped after its run had its verdict (the campaign is stopping): not the
    // run it may have been given next.
    if (rc == kExitInterrupted || interrupt_signal() != 0) ::_exit(0);
  }
}

}  // namespace

/// Forks a worker: it dies with the executor (kill -9 of the campaign: its run stops as on
/// SIGTERM and writes its files, so the next invocation finds it incomplete and runs it again).
WorkerProcess start_worker(const std::function<int(int, char**)>& run_here) {
  int task_pipe[2], reply_pipe[2];
  if (::pipe2(task_pipe, O_CLOEXEC) != 0)
    throw std::runtime_error(fmt::format("pipe: {}", std::strerror(errno)));
  if (::pipe2(reply_pipe, O_CLOEXEC) != 0) {
    const int err = errno;
    ::close(task_pipe[0]);
    ::close(task_pipe[1]);
    throw std::runtime_error(fmt::format("pipe: {}", std::strerror(err)));
  }
  std::cout.flush();  // nothing of the executor's buffers may be written twice
  std::cerr.flush();
  std::fflush(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    for (const int fd : {task_pipe[0], task_pipe[1], reply_pipe[0], reply_pipe[1]}) ::close(fd);
    throw std::runtime_error(fmt::format("fork: {}", std::strerror(err)));
  }
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    // Its pipes at their fixed numbers (moved out of the way first), close-on-exec: no
    // controller inherits them. Nothing else of the executor's stays open (other runs' locks).
    const int t = ::fcntl(task_pipe[0], F_DUPFD_CLOEXEC, 10);
    const int r = ::fcntl(reply_pipe[1], F_DUPFD_CLOEXEC, 10);
    if (t < 0 || r < 0 || ::dup3(t, kTaskFd, O_CLOEXEC) < 0 || ::dup3(r, kReplyFd, O_CLOEXEC) < 0)
      ::_exit(127);
    ::close_range(kReplyFd + 1, ~0U, 0);
    const int null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (null >= 0 && null != 0) {
      ::dup2(null, 0);
      ::close(null);
    }
    worker_main(run_here);
  }
  ::close(task_pipe[0]);
  ::close(reply_pipe[1]);
  return {pid, pidfd_open(pid), task_pipe[1], reply_pipe[0]};
}

bool send_task(int tasks_fd, const std::vector<std::string>& log_and_argv) {
  return write_all(tasks_fd, frame(log_and_argv));
}

}  // namespace hil::app
