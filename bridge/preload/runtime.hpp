// SPDX-License-Identifier: MIT
// libhil_preload.so's Runtime (bridge/runtime.hpp): the engine connection of this process, the
// virtual clock, bridge-call bookkeeping (ownership by one thread, CPU-time charging, stop
// signals) and virtual timerfds. Internal to the preload; the interposers are in preload.cpp
// (devices) and virtual_time.cpp (time).
#pragma once

#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "bridge/runtime.hpp"
#include "bridge/virtual_clock.hpp"

namespace hil::bridge {

class SocketTransport;
class InProcessEngine;

/// Set while the runtime itself runs (building the engine, serving a request): interposed calls
/// made from inside go straight to libc.
extern thread_local bool t_in_runtime;

struct InRuntime {
  bool was = t_in_runtime;
  InRuntime() { t_in_runtime = true; }
  ~InRuntime() { t_in_runtime = was; }
  InRuntime(const InRuntime&) = delete;
  InRuntime& operator=(const InRuntime&) = delete;
};

class PreloadRuntime final : public Runtime {
 public:
  static PreloadRuntime& get();

  // Runtime
  const protocol::wire::HelloReply* hello(std::string& error) override;
  int call(protocol::wire::Frame& request, protocol::wire::Frame& reply, std::chrono::milliseconds timeout,
           std::string& error) override;
  bool virtual_time() override;
  std::int64_t monotonic_ns() override;
  void wait_until_monotonic(std::int64_t deadline_ns) override;
  void deliver_pending() override;
  std::string describe() override;

  /// True if this process's time calls are to be served virtually (HIL_TIME=virtual with an
  /// engine configured); cheap, read on every interposed time call.
  [[nodiscard]] bool time_is_virtual() const { return want_virtual_.load(std::memory_order_relaxed); }
  /// An engine is configured: HIL_CONNECT or HIL_SCENARIO was set when the library loaded.
  [[nodiscard]] bool configured() const { return !connect_.empty() || !scenario_.empty(); }
  /// Starts the engine / connects if not yet done. False (with a message printed) if there is none.
  bool activate();

  // --- virtual clock, for the interposers (each is a whole bridge call) -------------------
  /// Clock `kind` now; charges the caller if it owns the clock (reads from other threads are free).
  std::int64_t read_clock(ClockKind kind);
  /// Sleeps until engine time `deadline` (through the stop times, where stop signals are
  /// raised). 0, or EINTR if a handler ran (sleeps are never restarted).
  int sleep_until(std::int64_t deadline, const char* what);
  /// A relative sleep of `ns` from the moment of the call (after its charge): 0, or EINTR with
  /// the time not slept in `left`.
  int sleep_for(std::int64_t ns, std::int64_t* left, const char* what);
  [[nodiscard]] std::int64_t engine_time(ClockKind kind, std::int64_t value);
  [[nodiscard]] std::int64_t now();
  /// poll/select/epoll in virtual time: `try_now` makes the real call with a zero timeout; it is
  /// repeated as timers expire until something is ready or `timeout_ns` (< 0: none) passes.
  /// `block` makes the real call without a timeout (nothing virtual left to wait for).
  template <typename Try, typename Block>
  int wait(std::int64_t timeout_ns, const char* what, Try try_now, Block block, std::int64_t* left_ns = nullptr);

  // --- virtual timerfds ----------------------------------------------------------------------
  int timer_create(clockid_t id, int flags);
  int timer_settime(int fd, int flags, const struct itimerspec* value, struct itimerspec* old);
  int timer_gettime(int fd, struct itimerspec* value);
  [[nodiscard]] bool is_timer(int fd);
  long timer_read(int fd, void* buf, std::size_t count);
  void timer_forget(int fd);
  /// F_SETFL / F_GETFL on a timer fd (its backing eventfd stays non-blocking).
  std::optional<int> timer_fcntl(int fd, int cmd, unsigned long arg);
  [[nodiscard]] bool has_timers() const { return timer_count_.load(std::memory_order_acquire) > 0; }

  /// Ends the run for this process: the in-process engine writes its files; a served virtual
  /// clock sends its final Sync; the bridge report (HIL_REPORT) is written. Idempotent; only in
  /// the process that started the engine.
  void finalize();
  /// Says `text` on stderr once per process and records it in the bridge report's notes.
  void note(const std::string& text);
  void after_fork_child();

 private:
  PreloadRuntime();
  struct Timer {
    ClockKind kind = ClockKind::kMonotonic;
    std::int64_t next = kNever;  // engine time of the next expiry
    std::int64_t interval = 0;
    bool signalled = false;  // the backing eventfd holds a count
    bool nonblock = false;
  };
  bool activate_locked();
  /// Moves the clock to `deadline` through the stop times, raising their signals (no charge).
  int advance(std::int64_t deadline, bool restartable);
  void enter(const char* what);  // mutex held
  void leave();                  // mutex held
  void collect_due();            // mutex held
  [[noreturn]] void refuse(const char* what, pid_t tid);
  /// The stop signal due now (recorded for the report), or 0.
  int take_stop();
  /// HIL_REPORT: what the bridge did for the run (refusal, stop signals, notes), as JSON.
  void write_report();
  /// Every 0.5 s of wall time (checked every 256 calls): if `hil run` (HIL_PARENT_PID) is gone,
  /// end the run here rather than outlive it.
  void check_parent();
  /// Says once that a wait blocks on real I/O with no virtual deadline.
  void warn_blocking(const char* what);
  bool warned_blocking_ = false;
  /// Raises `sig` now; true if a handler ran (the interrupted call reports EINTR).
  bool deliver(int sig, bool* restart);
  std::uint64_t expirations(Timer& t);
  void sync_timers();
  std::int64_t earliest_timer();
  void install_fatal_handlers();

  std::recursive_mutex mutex_;
  std::string connect_, scenario_, run_dir_, time_, bus_timing_, report_path_;
  pid_t parent_pid_ = 0;
  std::uint64_t calls_ = 0;
  std::int64_t last_parent_check_ns_ = 0;
  std::vector<std::string> notes_;
  std::vector<std::pair<int, std::int64_t>> stops_;  // signal, engine time
  std::string refused_;
  std::atomic<bool> want_virtual_{false};
  bool activated_ = false, activation_failed_ = false, foreign_ = false, finalized_ = false;
  bool reported_unreachable_ = false;
  pid_t owner_pid_ = 0;
  std::unique_ptr<SocketTransport> socket_;
  std::unique_ptr<InProcessEngine> in_process_;
  Transport* base_ = nullptr;
  std::optional<protocol::wire::HelloReply> hello_;
  std::optional<VirtualClock> clock_;
  pid_t owner_tid_ = 0;
  std::int64_t last_cpu_ = -1;
  std::vector<int> pending_;
  std::map<int, Timer> timers_;
  std::atomic<int> timer_count_{0};
};

// --- template ------------------------------------------------------------------------------

template <typename Try, typename Block>
int PreloadRuntime::wait(std::int64_t timeout_ns, const char* what, Try try_now, Block block, std::int64_t* left_ns) {
  std::int64_t deadline = kNever;
  {
    std::lock_guard lock(mutex_);
    enter(what);
    if (timeout_ns >= 0) deadline = clock_->now() + timeout_ns;
  }
  // The call's own work (the zero-timeout kernel checks) is not the controller's CPU time.
  struct Leave {
    PreloadRuntime& rt;
    ~Leave() {
      std::lock_guard lock(rt.mutex_);
      rt.leave();
    }
  } leave_on_return{*this};
  deliver_pending();
  auto remaining = [&] {
    if (left_ns != nullptr) *left_ns = deadline == kNever ? -1 : std::max<std::int64_t>(0, deadline - now());
  };
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      sync_timers();
    }
    const int r = try_now();
    if (r != 0) {
      remaining();
      return r;
    }
    std::int64_t next = kNever;
    {
      std::lock_guard lock(mutex_);
      if (clock_->now() >= deadline) {
        remaining();
        return 0;
      }
      next = std::min(deadline, earliest_timer());
    }
    if (next == kNever) {  // only real I/O left: virtual time stands still meanwhile
      warn_blocking(what);
      return block();
    }
    if (advance(next, false) == EINTR) {
      remaining();
      errno = EINTR;
      return -1;
    }
  }
}

}  // namespace hil::bridge
