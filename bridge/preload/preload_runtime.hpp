// SPDX-License-Identifier: MIT
// libhil_preload.so's Runtime (bridge/runtime.hpp): the engine connection of this process, the
// virtual clock, the scheduler of the controller's threads in virtual time, bridge-call
// bookkeeping (CPU-time charging, stop signals), virtual timerfds, the bridge report. Internal
// to the preload; the interposers are in preload.cpp (devices), virtual_time.cpp (time) and
// threads.cpp (pthreads).
//
// Threads in virtual time (docs/virtual-time.md "Threads"): every thread of the program is known
// to the runtime (pthread_create is interposed) and one of them at a time runs (holds the
// "baton"). A thread gives it up only in a bridge wait (a sleep, a timeout, a condition-variable
// or mutex wait, a join) or when a waiting thread's time has come at one of its bridge calls.
// Virtual time advances only when every known thread waits: the earliest deadline is served
// next, ties by thread creation order. So a run is a function of the program and the scenario,
// not of the host's scheduler.
#pragma once

#include <pthread.h>
#include <sys/types.h>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bridge/preload/real_sync.hpp"
#include "bridge/runtime.hpp"
#include "bridge/virtual_clock.hpp"

namespace hil::bridge {

class SocketTransport;
class InProcessEngine;

/// Set while the runtime itself runs (building the engine, serving a request): interposed calls
/// made from inside go straight to libc.
extern __attribute__((tls_model("initial-exec"))) thread_local bool t_in_runtime;
/// Wall-clock mode: the thread slept (a real clock_nanosleep, nanosleep, usleep or sleep) since
/// its last bridge call, so its next one is its first after a wait (WIRE.md `after_wait`).
extern __attribute__((tls_model("initial-exec"))) thread_local bool t_slept;
struct VThread;
/// The calling thread's scheduler record (nullptr until it is known).
extern __attribute__((tls_model("initial-exec"))) thread_local VThread* t_thread;

struct InRuntime {
  bool was = t_in_runtime;
  InRuntime() { t_in_runtime = true; }
  ~InRuntime() { t_in_runtime = was; }
  InRuntime(const InRuntime&) = delete;
  InRuntime& operator=(const InRuntime&) = delete;
};

/// What a thread waits for in a bridge wait.
enum class WaitKind : std::uint8_t {
  kSleep,  ///< a deadline only (sleeps, DAQmx sample clocks)
  kPoll,   ///< poll/select/epoll: also rechecked when another thread has run
  kTimer,  ///< read() of a virtual timerfd (woken when the timer is re-armed)
  kCond,   ///< a condition variable
  kMutex,  ///< a mutex another thread holds
  kJoin,   ///< another thread's end
};

/// Why a thread was given the baton back in a bridge wait.
enum class Wake : std::uint8_t {
  kDeadline,  ///< its deadline came
  kNotified,  ///< the object it waits on was signalled / unlocked / ended
  kSignal,    ///< a stop signal of the run is for it (raised in its own context)
  kRecheck,   ///< (poll) other threads ran: look at the file descriptors again
  kOutside,   ///< (poll) nothing else can happen in virtual time: wait in the kernel
};
/// How a deadline wait ended.
enum class WaitEnd : std::uint8_t { kReached, kInterrupted, kRecheck, kOutside };

/// One thread of the controller as the scheduler sees it.
struct VThread {
  enum class State : std::uint8_t { kRunning, kReady, kWaiting, kOutside, kExited };
  int index = 0;  ///< 1 = the main thread, then in creation order
  pid_t tid = 0;
  pthread_t handle{};
  State state = State::kReady;
  std::int64_t ready_at = 0;   ///< kReady: when it became ready (the order of ready threads)
  std::int64_t deadline = 0;   ///< kWaiting: when the wait times out (kNever: no timeout)
  std::uint64_t wait_seq = 0;  ///< order of waiters on one object
  WaitKind kind = WaitKind::kSleep;
  const void* object = nullptr;  ///< the condition variable, mutex or thread waited on
  const char* what = "";         ///< the call, for messages
  Wake wake = Wake::kDeadline;
  std::uint64_t checked_generation = 0;  ///< kPoll: the world it last checked
  std::int64_t last_cpu = -1;            ///< measured CPU mode: its CPU clock after its last call
  std::uint64_t progress = 0;            ///< bridge calls entered (the watchdog's heartbeat)
  pthread_cond_t cv = PTHREAD_COND_INITIALIZER;
  int pending_stop = 0;  ///< a stop signal to raise in this thread at its next chance
  /// It came back from a wait (a sleep, timer, poll or condition variable) since its last bridge
  /// call: its next one is its first after a wait (WIRE.md `after_wait`; loop faults).
  bool waited = false;
};

class PreloadRuntime final : public Runtime {
 public:
  static PreloadRuntime& get();

  // Runtime
  const protocol::wire::HelloReply* hello(std::string& error) override;
  int call(protocol::wire::Frame& request, protocol::wire::Frame& reply,
           std::chrono::milliseconds timeout, std::string& error) override;
  bool virtual_time() override;
  std::int64_t monotonic_ns() override;
  void wait_until_monotonic(std::int64_t deadline_ns) override;
  int wait_interruptible(std::int64_t deadline_ns) override;
  void deliver_pending() override;
  std::string describe() override;
  void record(const char* kind, std::uint64_t key, const std::string& detail) override;

  /// True if this process's time calls are to be served virtually (HIL_TIME=virtual with an
  /// engine configured); cheap, read on every interposed time call.
  [[nodiscard]] bool time_is_virtual() const {
    return want_virtual_.load(std::memory_order_relaxed);
  }
  /// An engine is configured: HIL_CONNECT or HIL_SCENARIO was set when the library loaded.
  [[nodiscard]] bool configured() const {
    return !connect_.empty() || !scenario_.empty() || foreign_engine_;
  }
  /// Starts the engine / connects if not yet done. False (with a message printed) if there is none.
  bool activate();

  // --- virtual clock, for the interposers (each is a whole bridge call) -------------------
  /// Clock `kind` now; charges the calling thread if it holds the baton (reads from a thread
  /// that does not, e.g. inside a signal handler, are free).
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
  /// repeated as timers expire, and when other threads have run, until something is ready or
  /// `timeout_ns` (< 0: none) passes. `block` makes the real call without a timeout (nothing
  /// virtual left to wait for): the thread then waits outside virtual time.
  template <typename Try, typename Block>
  int wait(std::int64_t timeout_ns, const char* what, Try try_now, Block block,
           std::int64_t* left_ns = nullptr);

  // --- threads (threads.cpp interposers) ------------------------------------------------------
  /// True if pthread calls are to be scheduled (virtual time, and the calling thread is known).
  [[nodiscard]] bool schedules_threads() const {
    return want_virtual_.load(std::memory_order_relaxed);
  }
  /// The calling thread's record, nullptr if the runtime does not schedule it.
  [[nodiscard]] VThread* self() const {
    if (t_thread != nullptr || !want_virtual_.load(std::memory_order_relaxed)) [[likely]]
      return t_thread;
    return register_self();
  }
  /// pthread_create: a record for the new thread, ready at the creator's time. nullptr if not
  /// scheduled (then create it as libc would).
  VThread* thread_prepare();
  void thread_abandon(VThread* t);                    ///< pthread_create failed
  void thread_created(VThread* t, pthread_t handle);  ///< pthread_create succeeded
  /// In the new thread, before its start routine: waits until it is scheduled.
  void thread_begin(VThread* t);
  /// The thread's start routine returned or it called pthread_exit: wakes its joiners, passes on.
  void thread_end(VThread* t);
  /// A bridge wait of the calling thread on `object` (nullptr for a plain deadline). Returns why
  /// it ended. A stop signal for this thread is raised inside; the wait goes on unless a handler
  /// ran (then kSignal), or the handler has SA_RESTART and the wait is `restartable`.
  Wake block(WaitKind kind, const void* object, std::int64_t deadline, const char* what,
             bool restartable = false);
  /// Wakes the first (or every) thread waiting on `object`; they run when the caller waits.
  void notify(WaitKind kind, const void* object, bool all);
  /// Is any thread waiting on a mutex or condition variable (cheap check before notify)?
  [[nodiscard]] bool has_waiters(WaitKind kind) const;
  /// The thread record of a pthread_t, nullptr if unknown or exited.
  [[nodiscard]] VThread* thread_of(pthread_t handle);
  /// Waits (outside the scheduler) in a real blocking call: gives the baton up first, takes it back
  /// after.
  template <typename F>
  auto outside(const char* what, F&& f) -> decltype(f());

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
  /// The program is about to replace itself (`call`: execve, execvp, …, with `path`). A process
  /// that hosts the in-process engine ends the run here, refused (the engine and the run's
  /// state would die with the image); a served client lets the next image report the run.
  void before_exec(const char* call, const char* path);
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
  /// self() for a thread not yet known: the main thread registers on its first call.
  VThread* register_self() const;
  /// Bridge-call bookkeeping (mutex held): charge the caller's CPU time, collect due stops.
  void enter(const char* what);
  void leave();
  /// At the end of a bridge call: if a waiting thread's time has come, let it run first.
  void maybe_yield();
  void collect_due();  // mutex held
  /// The stop signal due now (recorded for the report), or 0.
  int take_stop();
  /// Waits until engine time `deadline` (mutex not held): alone, by moving the clock there; with
  /// other threads, as a scheduled wait. kInterrupted if a stop signal's handler ran
  /// (`restartable`: unless it has SA_RESTART).
  WaitEnd wait_deadline(std::int64_t deadline, WaitKind kind, const char* what, bool restartable);
  // Scheduler internals (mutex held).
  VThread* main_thread();
  void register_main();
  /// Hands the baton to the next thread (the caller has stopped running); advances the clock
  /// if every thread waits. Refuses (exits) on a deadlock.
  void schedule_next();
  void run(VThread* t, Wake why);
  /// The thread whose time has come first at `now` (its key: when it became ready or its
  /// deadline), nullptr if none; and handing the baton to it.
  VThread* first_due(std::int64_t now, std::int64_t* key);
  void run_due(VThread* t);
  void wait_for_baton(VThread* t);
  [[nodiscard]] std::string threads_text() const;
  void start_watchdog();
  void watchdog_loop();
  [[noreturn]] void refuse(const std::string& why);
  /// Ends the run as refused (INVALID): `why` in the report and on stderr, with the page of the
  /// docs that says more.
  [[noreturn]] void refuse_run(const std::string& why, const char* doc);
  /// Says once that a wait blocks on real I/O with no virtual deadline.
  void warn_blocking(const char* what);
  /// Raises `sig` now; true if a handler ran (the interrupted call reports EINTR).
  bool deliver(int sig, bool* restart);
  std::uint64_t expirations(Timer& t);
  void sync_timers();
  std::int64_t earliest_timer();
  void install_fatal_handlers();
  /// HIL_REPORT: what the bridge did for the run (refusal, stop signals, notes), as JSON.
  /// Claims the run's bridge report (HIL_REPORT.owner, created exclusively): false if another
  /// process of the run holds it.
  bool claim_report();
  /// A process of the run that may not host the engine (another does) leaves its pid and name
  /// in the report's ".refused" file for hil run's verdict.
  void note_foreign_process();
  /// A device call that cannot be served: why (the error it fails with). In a process refused
  /// the engine, the first one also says so and records it for the verdict.
  std::string refuse_device_call();
  /// An I2C reply whose adapter timed out is held (wall) or charged (virtual) for `timeout`.
  static void charge_timeout(protocol::wire::Frame& reply, std::chrono::milliseconds timeout);
  void write_report();
  /// Every 0.5 s of wall time (checked every 256 calls): if `hil run` (HIL_PARENT_PID) is gone,
  /// end the run here rather than outlive it.
  void check_parent();

  mutable real::RecursiveMutex mutex_;
  std::string connect_, scenario_, run_dir_, time_, fingerprint_, report_path_;
  pid_t parent_pid_ = 0;
  int parent_fd_ = -1;             // HIL_PARENT_FD: end of file when hil run is gone
  double pace_ = 0.0;              // HIL_PACE (in-process engine; a served one says it in Hello)
  std::int64_t pace_real_ns_ = 0;  // CLOCK_MONOTONIC when the virtual clock was made
  std::int64_t start_ns_ = -1;     // HIL_START_NS: CLOCK_MONOTONIC when the run started (wall time)
  bool foreign_engine_ = false;    // another process of the run hosts the in-process engine
  bool foreign_noted_ = false;     // its first device call was refused and recorded
  bool report_claimed_ = false;    // this process writes the run's bridge report (HIL_REPORT)
  std::uint64_t calls_ = 0;
  std::int64_t last_parent_check_ns_ = 0;
  std::vector<std::string> notes_;
  std::vector<std::pair<int, std::int64_t>> stops_;  // signal, engine time
  std::string refused_;
  std::string engine_error_;  ///< why the in-process engine could not start (for the verdict)
  struct Recorded {
    std::uint64_t count = 0;
    std::int64_t last_ns = -1;  // when it was last sent (engine time; wall time in wall mode)
  };
  std::map<std::pair<std::string, std::uint64_t>, Recorded> recorded_;
  std::map<std::string, std::uint64_t> recorded_totals_;
  /// Sends a Note to the engine (mutex held); failures are ignored (the report still counts it).
  void send_note(const char* kind, const std::string& detail);
  std::vector<int> pending_;  // stop signals for the main thread, raised at its next chance
  std::atomic<bool> want_virtual_{false};
  bool activated_ = false, activation_failed_ = false, foreign_ = false, finalized_ = false;
  bool reported_unreachable_ = false;
  pid_t owner_pid_ = 0;
  std::unique_ptr<SocketTransport> socket_;
#if !HIL_CLIENT_ONLY
  std::unique_ptr<InProcessEngine> in_process_;  // none in a client-only build
#endif
  /// Starts this run's engine in the process (HIL_SCENARIO without HIL_CONNECT); mutex held.
  bool start_in_process();
  [[nodiscard]] bool hosts_in_process() const;
  Transport* base_ = nullptr;
  std::optional<protocol::wire::HelloReply> hello_;
  std::optional<VirtualClock> clock_;
  std::map<int, Timer> timers_;
  std::atomic<int> timer_count_{0};

  // The scheduler.
  std::vector<std::unique_ptr<VThread>> threads_;  // by index - 1; exited ones stay (joins)
  VThread* running_ = nullptr;
  int live_ = 0;  // threads not exited
  std::uint64_t wait_seq_ = 0;
  std::uint64_t generation_ = 1;  // bumped whenever a thread goes back to its own code
  std::atomic<int> cond_waiters_{0}, mutex_waiters_{0};
  bool watchdog_started_ = false;
};

// --- templates ------------------------------------------------------------------------------

template <typename F>
auto PreloadRuntime::outside(const char* what, F&& f) -> decltype(f()) {
  VThread* me = nullptr;
  {
    std::lock_guard lock(mutex_);
    me = self();
    if (me != nullptr && running_ == me && live_ > 1) {
      me->state = VThread::State::kOutside;
      me->what = what;
      running_ = nullptr;
      schedule_next();
    } else {
      me = nullptr;  // alone: nothing else could run meanwhile
    }
  }
  auto result = f();
  if (me != nullptr) {
    std::lock_guard lock(mutex_);
    me->state = VThread::State::kReady;
    me->ready_at = clock_ ? clock_->now() : 0;
    if (running_ == nullptr) run(me, Wake::kNotified);
    wait_for_baton(me);
  }
  return result;
}

template <typename Try, typename Block>
int PreloadRuntime::wait(std::int64_t timeout_ns, const char* what, Try try_now, Block block,
                         std::int64_t* left_ns) {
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
    if (left_ns != nullptr)
      *left_ns = deadline == kNever ? -1 : std::max<std::int64_t>(0, deadline - now());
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
    bool alone = true;
    {
      std::lock_guard lock(mutex_);
      if (clock_->now() >= deadline) {
        remaining();
        return 0;
      }
      next = std::min(deadline, earliest_timer());
      alone = live_ <= 1;
    }
    if (next == kNever && alone) {  // only real I/O left: virtual time stands still meanwhile
      warn_blocking(what);
      return outside(what, block);
    }
    const WaitEnd end = wait_deadline(next, WaitKind::kPoll, what, false);
    if (end == WaitEnd::kInterrupted) {
      remaining();
      errno = EINTR;
      return -1;
    }
    if (end == WaitEnd::kOutside) {  // every other thread waits with no deadline: so must this one
      warn_blocking(what);
      return outside(what, block);
    }
  }
}

}  // namespace hil::bridge
