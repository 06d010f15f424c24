// SPDX-License-Identifier: MIT
#include "bridge/preload/preload_runtime.hpp"
#include "bridge/preload/user_memory.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/syscall.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#if !HIL_CLIENT_ONLY
#include "bridge/in_process/in_process_engine.hpp"
#endif
#include "bridge/real_libc.hpp"
#include "bridge/socket_transport.hpp"

namespace hil::bridge {

namespace wire = protocol::wire;

// Initial-exec TLS: the preload is loaded at program start, so its thread-locals can live in the
// static TLS block and cost one load each (no __tls_get_addr on every bridge call).
__attribute__((tls_model("initial-exec"))) thread_local bool t_in_runtime = false;
__attribute__((tls_model("initial-exec"))) thread_local bool t_slept = false;

namespace {

constexpr const char* kForeignEngine =
    "another process of this run hosts the in-process engine (the first one to make a bridge "
    "call); use "
    "--engine served for a controller of several processes";

void say(const std::string& msg) {
  const std::string line = "hil-bridge: " + msg + "\n";
  ::syscall(SYS_write, STDERR_FILENO, line.data(), line.size());
}

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? v : "";
}

void fatal_handler(int sig);

}  // namespace

PreloadRuntime& PreloadRuntime::get() {
  static PreloadRuntime* r = new PreloadRuntime;  // leaked: calls may arrive during exit
  return *r;
}

PreloadRuntime::PreloadRuntime() {
  connect_ = env("HIL_CONNECT");
  scenario_ = env("HIL_SCENARIO");
  run_dir_ = env("HIL_RUN_DIR");
  time_ = env("HIL_TIME");
  report_path_ = env("HIL_REPORT");
  parent_pid_ = static_cast<pid_t>(std::atoi(env("HIL_PARENT_PID").c_str()));
  parent_fd_ = env("HIL_PARENT_FD").empty() ? -1 : std::atoi(env("HIL_PARENT_FD").c_str());
  fingerprint_ = env("HIL_SCENARIO_FINGERPRINT");
  start_ns_ = env("HIL_START_NS").empty() ? -1 : std::atoll(env("HIL_START_NS").c_str());
  pace_ = env("HIL_PACE").empty() ? 0.0 : std::atof(env("HIL_PACE").c_str());
  if (!(pace_ >= 0.0 && pace_ <= 1e6)) pace_ = 0.0;
  want_virtual_ = time_ == "virtual" && (!connect_.empty() || !scenario_.empty());
}

std::string PreloadRuntime::describe() {
  std::lock_guard lock(mutex_);
#if !HIL_CLIENT_ONLY
  if (in_process_) return in_process_->describe();
#endif
  return connect_.empty() ? std::string("no engine (HIL_CONNECT and HIL_SCENARIO unset)")
                          : connect_;
}

bool PreloadRuntime::activate() {
  std::lock_guard lock(mutex_);
  return activate_locked();
}

bool PreloadRuntime::activate_locked() {
  if (foreign_) return false;
  if (activated_ && base_ != nullptr && (hosts_in_process() || socket_->hello())) return true;
  if (activation_failed_) return false;
  InRuntime guard;
  if (connect_.empty() && !scenario_.empty()) {
    if (!hosts_in_process() && !start_in_process()) return false;
  } else if (!connect_.empty()) {
    if (!socket_) socket_ = std::make_unique<SocketTransport>(connect_);
    if (!socket_->hello()) {
      std::string error;
      if (const int rc = socket_->connect(error); rc != 0) {
        // A server that answered and refused (a token, a limit) said why; one that is not
        // there may not have been started.
        const bool absent = rc == ECONNREFUSED || rc == ENOENT || rc == EHOSTUNREACH;
        if (!reported_unreachable_) say(absent ? error + " (is `hil serve` running?)" : error);
        reported_unreachable_ = true;
        if (want_virtual_) {
          // A virtual clock with no engine behind it would leave the controller in wall time.
          say("virtual time needs the emulator; stopping");
          ::_exit(2);
        }
        return false;
      }
      hello_ = *socket_->hello();
      base_ = socket_.get();
      if (owner_pid_ == 0) owner_pid_ = ::getpid();
      if (!report_claimed_) claim_report();  // the first client process of the run reports
    }
  } else {
    return false;
  }
  activated_ = true;
  const bool engine_virtual = hello_->time.mode == wire::TimeConfig::kVirtual;
  if (engine_virtual && !clock_) {
    clock_.emplace(hello_->time);
    pace_real_ns_ = real::monotonic_ns();  // paced from here (TimeConfig::pace)
  }
  want_virtual_ = engine_virtual;
  return true;
}

bool PreloadRuntime::hosts_in_process() const {
#if HIL_CLIENT_ONLY
  return false;
#else
  return in_process_ != nullptr;
#endif
}

bool PreloadRuntime::start_in_process() {
#if HIL_CLIENT_ONLY
  engine_error_ =
      "this is a client-only build of the preload (HIL_CLIENT_ONLY): it has no engine of its own; "
      "set HIL_CONNECT to the address of a `hil serve`";
  say(engine_error_);
  write_report();
  activation_failed_ = true;
  want_virtual_ = false;
  return false;
#else
  // One in-process engine per run: the first process of the run to make a bridge call hosts
  // it; another (a program started before that call, or by a wrapper) would write the same
  // run directory.
  if (!claim_report()) {
    // Its clocks and sleeps fall back to libc; only a device call it makes (hello(), call())
    // is refused, and recorded for the verdict (a helper such as `sleep` is not).
    foreign_engine_ = true;
    activation_failed_ = true;
    want_virtual_ = false;
    return false;
  }
  try {
    in_process_ = std::make_unique<InProcessEngine>(
        InProcessConfig{scenario_, run_dir_, time_, fingerprint_, start_ns_, pace_});
  } catch (const std::exception& e) {
    say(fmt::format("cannot start the in-process engine: {}", e.what()));
    engine_error_ = e.what();
    write_report();  // now: the controller may fail at once, and die before its exit
    activation_failed_ = true;
    want_virtual_ = false;
    return false;
  }
  // This process hosts the run; programs it starts must not start another one (under hil
  // run the claim refuses them, with a message; without it they find no scenario).
  if (report_path_.empty()) {
    ::unsetenv("HIL_SCENARIO");
    ::unsetenv("HIL_RUN_DIR");
    ::unsetenv("HIL_SCENARIO_FINGERPRINT");
  }
  owner_pid_ = ::getpid();
  base_ = in_process_.get();
  hello_ = in_process_->hello();
  install_fatal_handlers();
  return true;
#endif
}

const wire::HelloReply* PreloadRuntime::hello(std::string& error) {
  std::lock_guard lock(mutex_);
  if (!activate_locked()) {
    error = refuse_device_call();
    return nullptr;
  }
  return &*hello_;
}

bool PreloadRuntime::virtual_time() {
  std::lock_guard lock(mutex_);
  return activate_locked() && clock_.has_value();
}

// --- bridge-call bookkeeping ----------------------------------------------------------------

void PreloadRuntime::enter(const char* what) {
  (void)what;
  VThread* me = self();
  if (me == nullptr || running_ != me) {
    // A thread that does not hold the baton (a signal handler inside a wait): served at the
    // current time, not charged.
    collect_due();
    return;
  }
  ++me->progress;
  if (clock_->fixed_cost()) {
    clock_->charge_call();
  } else {
    const std::int64_t cpu = real::thread_cpu_ns();
    if (me->last_cpu >= 0) clock_->charge_cpu(cpu - me->last_cpu);
    me->last_cpu = cpu;
  }
  collect_due();
}

void PreloadRuntime::leave() {
  VThread* me = self();
  if (me == nullptr || running_ != me) return;
  ++generation_;  // back to the program's own code: other threads' polls must look again
  if (!clock_->fixed_cost()) me->last_cpu = real::thread_cpu_ns();
}

int PreloadRuntime::take_stop() {
  const int sig = clock_->take_due_signal();
  if (sig != 0) stops_.emplace_back(sig, clock_->now());
  return sig;
}

void PreloadRuntime::collect_due() {
  while (const int sig = take_stop()) {
    VThread* target = main_thread();
    VThread* me = self();
    if (target == nullptr || target == me || me == nullptr) {
      pending_.push_back(sig);
      continue;
    }
    // The stop signal is for the main thread; if it waits, it runs next to take it.
    target->pending_stop = sig;
    if (target->state == VThread::State::kWaiting) {
      target->state = VThread::State::kReady;
      target->ready_at = clock_->now();
      target->wake = Wake::kSignal;
    }
  }
}

void PreloadRuntime::note(const std::string& text) {
  std::lock_guard lock(mutex_);
  if (std::find(notes_.begin(), notes_.end(), text) != notes_.end()) return;
  notes_.push_back(text);
  say(text);
}

void PreloadRuntime::warn_blocking(const char* what) {
  note(
      fmt::format("virtual time: {} waits for real I/O with no timeout; virtual time stands still "
                  "until it arrives",
                  what));
}

void PreloadRuntime::send_note(const char* kind, const std::string& detail) {
  if (!activated_ || base_ == nullptr || finalized_) return;
  wire::Frame request{
      0, wire::Note{clock_ ? static_cast<std::uint64_t>(clock_->now()) : wire::kServerClock, kind,
                    detail.substr(0, 4000)}};
  wire::Frame reply;
  std::string error;
  InRuntime guard;
  base_->call(request, reply, std::chrono::milliseconds(2000), error);
}

void PreloadRuntime::record(const char* kind, std::uint64_t key, const std::string& detail) {
  std::lock_guard lock(mutex_);
  ++recorded_totals_[kind];
  Recorded& r = recorded_[{kind, key}];
  ++r.count;
  const std::int64_t now = clock_ ? clock_->now() : real::monotonic_ns();
  if (r.count > 10 && r.last_ns >= 0 && now - r.last_ns < 1'000'000'000) return;
  r.last_ns = now;
  send_note(kind, r.count > 10 ? fmt::format("{} [{} so far; after 10, one event per second]",
                                             detail, r.count)
                               : detail);
}

void PreloadRuntime::check_parent() {
  if (parent_fd_ < 0 || (++calls_ & 0xFF) != 0) return;
  const std::int64_t now = real::monotonic_ns();
  if (now - last_parent_check_ns_ < 500'000'000) return;
  last_parent_check_ns_ = now;
  // hil run holds the pipe's only write end: end of file (or an error) means it is gone, whatever
  // process (a shell wrapper, `timeout`) stands between it and this one.
  pollfd p{parent_fd_, POLLIN, 0};
  if (real::poll(&p, 1, 0) == 0) return;
  say(fmt::format("hil run (pid {}) is gone; ending the run here", parent_pid_));
  finalize();
  ::_exit(3);
}

bool PreloadRuntime::deliver(int sig, bool* restart) {
  if (restart != nullptr) *restart = false;
  if (sig == SIGKILL) {
    say("virtual time: the controller ignored SIGINT and SIGTERM; killing it");
    finalize();
    ::raise(SIGKILL);
  }
  struct sigaction sa {};
  ::sigaction(sig, nullptr, &sa);
  sigset_t blocked;
  ::pthread_sigmask(SIG_BLOCK, nullptr, &blocked);
  const bool is_blocked = sigismember(&blocked, sig) == 1;
  if ((sa.sa_flags & SA_SIGINFO) == 0 && sa.sa_handler == SIG_IGN) return false;
  const bool ours = (sa.sa_flags & SA_SIGINFO) == 0 &&
                    (sa.sa_handler == SIG_DFL || sa.sa_handler == fatal_handler);
  if (ours && !is_blocked)
    finalize();  // the default action ends the process: write the files first
  ::raise(sig);
  if (restart != nullptr) *restart = (sa.sa_flags & SA_RESTART) != 0;
  return !is_blocked;
}

void PreloadRuntime::deliver_pending() {
  if (!clock_) return;
  if (live_ > 1) {
    // The end of a bridge call, with the front end's own locks released: a waiting thread whose
    // time has come runs first.
    std::lock_guard lock(mutex_);
    VThread* me = self();
    if (me != nullptr && running_ == me) {
      const bool cpu = !clock_->fixed_cost();
      maybe_yield();
      if (cpu) me->last_cpu = real::thread_cpu_ns();  // the wait for the baton is not its CPU time
    }
  }
  for (;;) {
    int sig = 0;
    {
      std::lock_guard lock(mutex_);
      VThread* me = self();
      if (me != nullptr && me->pending_stop != 0) {
        sig = me->pending_stop;
        me->pending_stop = 0;
      } else if (!pending_.empty() && (me == nullptr || me == main_thread())) {
        sig = pending_.front();
        pending_.erase(pending_.begin());
      } else {
        return;
      }
    }
    deliver(sig, nullptr);
  }
}

// --- clock -----------------------------------------------------------------------------------

std::int64_t PreloadRuntime::now() {
  std::lock_guard lock(mutex_);
  return clock_ ? clock_->now() : 0;
}

std::int64_t PreloadRuntime::engine_time(ClockKind kind, std::int64_t value) {
  std::lock_guard lock(mutex_);
  return clock_->engine_time(kind, value);
}

std::int64_t PreloadRuntime::read_clock(ClockKind kind) {
  std::int64_t value = 0;
  {
    std::lock_guard lock(mutex_);
    enter("clock_gettime");
    leave();
    value = clock_->reading(kind, clock_->now());
  }
  deliver_pending();
  return value;
}

std::int64_t PreloadRuntime::monotonic_ns() {
  if (!virtual_time()) return real::monotonic_ns();
  std::lock_guard lock(mutex_);
  return clock_->reading(ClockKind::kMonotonic, clock_->now());
}

int PreloadRuntime::sleep_until(std::int64_t deadline, const char* what) {
  {
    std::lock_guard lock(mutex_);
    enter(what);
  }
  deliver_pending();
  const int rc =
      wait_deadline(deadline, WaitKind::kSleep, what, false) == WaitEnd::kInterrupted ? EINTR : 0;
  std::lock_guard lock(mutex_);
  leave();
  return rc;
}

int PreloadRuntime::sleep_for(std::int64_t ns, std::int64_t* left, const char* what) {
  std::int64_t deadline = 0;
  {
    std::lock_guard lock(mutex_);
    enter(what);
    deadline = clock_->now() + ns;
  }
  deliver_pending();
  const int rc =
      wait_deadline(deadline, WaitKind::kSleep, what, false) == WaitEnd::kInterrupted ? EINTR : 0;
  std::lock_guard lock(mutex_);
  if (left != nullptr) *left = std::max<std::int64_t>(0, deadline - clock_->now());
  leave();
  return rc;
}

void PreloadRuntime::wait_until_monotonic(std::int64_t deadline_ns) {
  if (!virtual_time()) {
    real::hold_until(deadline_ns, 150'000);
    return;
  }
  std::int64_t deadline = 0;
  {
    std::lock_guard lock(mutex_);
    enter("DAQmx wait");
    deadline = clock_->engine_time(ClockKind::kMonotonic, deadline_ns);
  }
  // Called with the DAQmx library's lock held: other threads calling DAQmx meanwhile wait on it
  // (a scheduled mutex wait); stop signals wait for deliver_pending().
  while (wait_deadline(deadline, WaitKind::kSleep, "DAQmx wait", true) != WaitEnd::kReached &&
         now() < deadline) {
  }
  std::lock_guard lock(mutex_);
  leave();
}

int PreloadRuntime::wait_interruptible(std::int64_t deadline_ns) {
  if (!virtual_time()) {
    t_slept = true;
    const timespec ts{static_cast<time_t>(deadline_ns / 1'000'000'000),
                      static_cast<long>(deadline_ns % 1'000'000'000)};
    // (the system call itself: a handler that runs meanwhile ends it with EINTR; the read it
    // stands for is restarted if every handler the program has is SA_RESTART, as the kernel
    // restarts a read for such a handler)
    const long r = ::syscall(SYS_clock_nanosleep, CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    if (r == 0 || errno != EINTR) return 0;
    for (int sig = 1; sig < SIGRTMAX; ++sig) {
      struct sigaction sa {};
      if (::sigaction(sig, nullptr, &sa) != 0) continue;
      const bool handler = (sa.sa_flags & SA_SIGINFO) != 0 ||
                           (sa.sa_handler != SIG_DFL && sa.sa_handler != SIG_IGN &&
                            sa.sa_handler != fatal_handler);  // (the bridge's own: the end)
      if (handler && (sa.sa_flags & SA_RESTART) == 0) return EINTR;
    }
    return 0;
  }
  std::int64_t deadline = 0;
  {
    std::lock_guard lock(mutex_);
    enter("comedi read");
    deadline = clock_->engine_time(ClockKind::kMonotonic, deadline_ns);
  }
  deliver_pending();
  // Restartable: a handler with SA_RESTART does not end it (the kernel restarts the read).
  const int rc =
      wait_deadline(deadline, WaitKind::kSleep, "comedi read", true) == WaitEnd::kInterrupted
          ? EINTR
          : 0;
  std::lock_guard lock(mutex_);
  leave();
  return rc;
}

// --- requests ----------------------------------------------------------------------------------

void PreloadRuntime::charge_timeout(wire::Frame& reply, std::chrono::milliseconds timeout) {
  // A transfer the adapter gave up on (an injected timeout, docs/faults.md) returns after the
  // fd's I2C_TIMEOUT, as i2c-dev's does: held in wall time, charged in virtual time.
  auto* r = std::get_if<wire::I2cReply>(&reply.body);
  if (r == nullptr || r->status != protocol::I2cStatus::kTimeout) return;
  const auto ns = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count());
  r->hold_ns = std::max(r->hold_ns, ns);
}

int PreloadRuntime::call(wire::Frame& request, wire::Frame& reply,
                         std::chrono::milliseconds timeout, std::string& error) {
  std::lock_guard lock(mutex_);
  if (!activate_locked()) {
    error = refuse_device_call();
    return EIO;
  }
  check_parent();
  if (!clock_) {
    InRuntime guard;
    // Wall time: the waits the bridge sees are the real sleeps it passes on (loop_cpu).
    const std::uint8_t slept = std::exchange(t_slept, false) ? 1 : 0;
    if (auto* i2c = std::get_if<wire::I2cTransfer>(&request.body)) i2c->after_wait = slept;
    if (auto* daq = std::get_if<wire::DaqRequest>(&request.body)) daq->after_wait = slept;
    const std::int64_t start = real::monotonic_ns();
    const int rc = base_->call(request, reply, timeout, error);
    if (rc == 0) charge_timeout(reply, timeout);
    // A DAQ reply's hold (a loop fault's extra CPU) is waited out here; an I2C reply's by the
    // I2C session, which holds it for the bus time too.
    if (auto* r = rc == 0 ? std::get_if<wire::DaqReply>(&reply.body) : nullptr;
        r != nullptr && r->hold_ns > 0) {
      real::hold_until(start + static_cast<std::int64_t>(r->hold_ns));
      r->hold_ns = 0;
    }
    return rc;
  }
  const char* what = std::holds_alternative<wire::DaqRequest>(request.body) ? "a DAQmx function"
                                                                            : "an I2C transfer";
  enter(what);
  const auto t = static_cast<std::uint64_t>(clock_->now());
  // This thread's first call since it waited (a thread the runtime does not know: the clock's).
  VThread* me = self();
  const bool clock_waited = clock_->take_waited();
  const std::uint8_t waited =
      (me != nullptr ? std::exchange(me->waited, false) : clock_waited) ? 1 : 0;
  stamp(request, t, waited);
  // Paced (hil run --pace): a request at engine time t waits for real time to catch up.
  if (const double pace = clock_->config().pace; pace > 0.0) {
    const double ahead =
        static_cast<double>(clock_->now() - static_cast<std::int64_t>(clock_->config().now_ns)) /
        pace;
    real::hold_until(pace_real_ns_ + static_cast<std::int64_t>(ahead), 0);
  }
  int rc = 0;
  {
    InRuntime guard;
    rc = base_->call(request, reply, timeout, error);
  }
  if (rc == 0) {
    charge_timeout(reply, timeout);
    if (auto* r = std::get_if<wire::I2cReply>(&reply.body)) {
      auto hold = static_cast<std::int64_t>(r->hold_ns);
      // Any hold (an injected timeout, a delay, a loop fault) ends at most at the run's stop: it
      // must not carry the controller's clock (and the World) past the end.
      const std::int64_t stop = clock_->next_stop();
      if (stop != kNever) hold = std::clamp<std::int64_t>(stop - clock_->now(), 0, hold);
      clock_->advance_by(hold);  // the bus time, on the controller's clock
      r->hold_ns = 0;
    }
    if (auto* r = std::get_if<wire::DaqReply>(&reply.body)) {
      auto hold = static_cast<std::int64_t>(r->hold_ns);  // a loop fault's share
      const std::int64_t stop = clock_->next_stop();
      if (stop != kNever) hold = std::clamp<std::int64_t>(stop - clock_->now(), 0, hold);
      clock_->advance_by(hold);
      r->hold_ns = 0;
    }
  }
  collect_due();
  leave();
  return rc;
}

// --- timers ------------------------------------------------------------------------------------

namespace {
/// A timer's identity as a wait object.
const void* timer_object(int fd) {
  return reinterpret_cast<const void*>(static_cast<std::intptr_t>(fd) + 1);
}
}  // namespace

int PreloadRuntime::timer_create(clockid_t id, int flags) {
  const ClockKind kind = classify(id);
  if (kind == ClockKind::kReal || kind == ClockKind::kTai ||
      (flags & ~(TFD_NONBLOCK | TFD_CLOEXEC)) != 0) {
    errno = EINVAL;
    return -1;
  }
  const int fd = ::eventfd(0, EFD_NONBLOCK | ((flags & TFD_CLOEXEC) != 0 ? EFD_CLOEXEC : 0));
  if (fd < 0) return -1;
  std::lock_guard lock(mutex_);
  enter("timerfd_create");
  Timer t;
  t.kind = kind;
  t.nonblock = (flags & TFD_NONBLOCK) != 0;
  timers_[fd] = t;
  timer_count_.store(static_cast<int>(timers_.size()), std::memory_order_release);
  leave();
  return fd;
}

bool PreloadRuntime::is_timer(int fd) {
  if (!has_timers()) return false;
  std::lock_guard lock(mutex_);
  return timers_.contains(fd);
}

void PreloadRuntime::timer_forget(int fd) {
  if (!has_timers()) return;
  std::lock_guard lock(mutex_);
  timers_.erase(fd);
  timer_count_.store(static_cast<int>(timers_.size()), std::memory_order_release);
}

std::uint64_t PreloadRuntime::expirations(Timer& t) {
  const std::int64_t now = clock_->now();
  if (t.next == kNever || now < t.next) return 0;
  std::uint64_t n = 1;
  if (t.interval > 0) {
    n += static_cast<std::uint64_t>((now - t.next) / t.interval);
    t.next += static_cast<std::int64_t>(n) * t.interval;
  } else {
    t.next = kNever;
  }
  return n;
}

void PreloadRuntime::sync_timers() {
  const std::int64_t now = clock_->now();
  for (auto& [fd, t] : timers_) {
    if (!t.signalled && t.next != kNever && t.next <= now) {
      ::eventfd_write(fd, 1);  // the kernel now reports it readable to poll/select/epoll
      t.signalled = true;
    }
  }
}

std::int64_t PreloadRuntime::earliest_timer() {
  std::int64_t e = kNever;
  for (const auto& [fd, t] : timers_)
    if (t.next > clock_->now()) e = std::min(e, t.next);
  return e;
}

namespace {
void clear_eventfd(int fd) {
  eventfd_t v = 0;
  ::eventfd_read(fd, &v);
}
itimerspec remaining_of(std::int64_t next, std::int64_t interval, std::int64_t now) {
  itimerspec out{};
  out.it_interval = to_timespec(interval);
  if (next == kNever) return out;
  std::int64_t left = next - now;
  if (left <= 0) left = interval > 0 ? interval - ((now - next) % interval) : 0;
  if (left == 0 && interval == 0) left = 1;  // expired, not yet read: the kernel reports 1 ns
  out.it_value = to_timespec(left);
  return out;
}
}  // namespace

int PreloadRuntime::timer_gettime(int fd, itimerspec* value) {
  std::lock_guard lock(mutex_);
  const auto it = timers_.find(fd);
  if (it == timers_.end()) {
    errno = EBADF;
    return -1;
  }
  if (value == nullptr) {
    errno = EFAULT;
    return -1;
  }
  enter("timerfd_gettime");
  *value = remaining_of(it->second.next, it->second.interval, clock_->now());
  leave();
  return 0;
}

int PreloadRuntime::timer_settime(int fd, int flags, const itimerspec* value, itimerspec* old) {
  std::lock_guard lock(mutex_);
  const auto it = timers_.find(fd);
  if (it == timers_.end()) {
    errno = EBADF;
    return -1;
  }
  if (value == nullptr) {
    errno = EFAULT;
    return -1;
  }
  if ((flags & ~(TFD_TIMER_ABSTIME | TFD_TIMER_CANCEL_ON_SET)) != 0 ||
      !valid_interval(value->it_value) || !valid_interval(value->it_interval)) {
    errno = EINVAL;
    return -1;
  }
  enter("timerfd_settime");
  Timer& t = it->second;
  if (old != nullptr) *old = remaining_of(t.next, t.interval, clock_->now());
  const std::int64_t v = to_ns(value->it_value);
  if (v == 0)
    t.next = kNever;
  else if ((flags & TFD_TIMER_ABSTIME) != 0)
    t.next = std::max(clock_->engine_time(t.kind, v), std::int64_t{0});
  else
    t.next = clock_->now() + v;
  t.interval = to_ns(value->it_interval);
  if (t.signalled) clear_eventfd(fd);
  t.signalled = false;
  notify(WaitKind::kTimer, timer_object(fd),
         true);  // a reader of this timer waits for a new expiry
  leave();
  return 0;
}

long PreloadRuntime::timer_read(int fd, void* buf, std::size_t count) {
  if (count < sizeof(std::uint64_t)) return -EINVAL;
  {
    std::lock_guard lock(mutex_);
    enter("read(timerfd)");
  }
  struct Leave {
    PreloadRuntime& rt;
    ~Leave() {
      std::lock_guard lock(rt.mutex_);
      rt.leave();
    }
  } leave_on_return{*this};
  deliver_pending();
  for (;;) {
    std::int64_t next = kNever;
    {
      std::lock_guard lock(mutex_);
      const auto it = timers_.find(fd);
      if (it == timers_.end()) return -EBADF;
      Timer& t = it->second;
      if (const std::uint64_t n = expirations(t); n > 0) {
        if (t.signalled) clear_eventfd(fd);
        t.signalled = false;
        std::memcpy(buf, &n, sizeof n);
        return sizeof n;
      }
      if (t.nonblock) return -EAGAIN;
      next = t.next;
    }
    if (next == kNever && live_ <= 1) {
      // A disarmed timer never expires: block as the kernel would, until a signal.
      pollfd p{fd, POLLIN, 0};
      real::poll(&p, 1, -1);
      return -EINTR;
    }
    // A scheduled wait for the expiry (alone, the clock moves there); with other threads one of
    // them may re-arm the timer meanwhile, which wakes this read to look again.
    if (live_ <= 1) {
      if (wait_deadline(next, WaitKind::kTimer, "read(timerfd)", true) == WaitEnd::kInterrupted)
        return -EINTR;
    } else if (block(WaitKind::kTimer, timer_object(fd), next, "read(timerfd)", true) ==
               Wake::kSignal) {
      return -EINTR;
    }
  }
}

std::optional<int> PreloadRuntime::timer_fcntl(int fd, int cmd, unsigned long arg) {
  if (cmd != F_SETFL && cmd != F_GETFL) return std::nullopt;
  std::lock_guard lock(mutex_);
  const auto it = timers_.find(fd);
  if (it == timers_.end()) return std::nullopt;
  if (cmd == F_SETFL) {
    it->second.nonblock = (arg & O_NONBLOCK) != 0;
    return std::nullopt;  // the caller sets the flags with O_NONBLOCK kept on the eventfd
  }
  return it->second.nonblock ? 0 : O_NONBLOCK;  // bits to clear from the real F_GETFL result
}

// --- end of run ----------------------------------------------------------------------------------

void PreloadRuntime::finalize() {
  std::lock_guard lock(mutex_);
  if (finalized_ || foreign_ || owner_pid_ != ::getpid() || base_ == nullptr) return;
  finalized_ = true;
  InRuntime guard;
#if !HIL_CLIENT_ONLY
  if (in_process_) {
    in_process_->finish(clock_ ? std::optional<std::int64_t>(clock_->now()) : std::nullopt);
    write_report();
    return;
  }
#endif
  if (socket_ && clock_ && socket_->hello()) {
    wire::Frame request{0, wire::Sync{static_cast<std::uint64_t>(clock_->now())}};
    wire::Frame reply;
    std::string error;
    socket_->call(request, reply, std::chrono::milliseconds(2000), error);
  }
  write_report();
}

std::string PreloadRuntime::refuse_device_call() {
  if (foreign_engine_ && !foreign_noted_) {
    foreign_noted_ = true;
    say(kForeignEngine);
    note_foreign_process();
  }
  if (foreign_)
    return "the in-process engine belongs to the parent process (this one was forked from it)";
  if (foreign_engine_) return kForeignEngine;
  return "no emulator to reach (" + describe() + ")";
}

void PreloadRuntime::note_foreign_process() {
  // hil run reads these lines into the verdict (refused): this process's device calls all fail.
  if (report_path_.empty()) return;
  char name[64] = "?";
  if (FILE* f = std::fopen("/proc/self/comm", "re")) {
    if (std::fgets(name, sizeof name, f) != nullptr) name[std::strcspn(name, "\n")] = 0;
    std::fclose(f);
  }
  const std::string line = fmt::format("{} {}\n", ::getpid(), name);
  const int fd =
      ::open((report_path_ + ".refused").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return;
  if (::write(fd, line.data(), line.size()) < 0) {
    // nothing more to do: stderr already says it
  }
  ::close(fd);
}

bool PreloadRuntime::claim_report() {
  if (report_path_.empty()) return true;  // not under hil run: nobody else to share the run with
  const std::string claim = report_path_ + ".owner";
  const int fd = ::open(claim.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::write(fd, pid.data(), pid.size()) < 0) {
    // (the claim is the file's existence; its content is for people)
  }
  ::close(fd);
  report_claimed_ = true;
  return true;
}

void PreloadRuntime::before_exec(const char* call, const char* path) {
  if (t_in_runtime) return;
  bool hosts = false;
  {
    std::lock_guard lock(mutex_);
    hosts = hosts_in_process() && !foreign_ && !finalized_ && owner_pid_ == ::getpid();
    if (!hosts && report_claimed_ && !report_path_.empty() && !foreign_) {
      // Served: the next image is the same controller. This image's report stands until that
      // one claims the report afresh and writes its own at its end.
      write_report();
      ::unlink((report_path_ + ".owner").c_str());
      report_claimed_ = false;
    }
  }
  if (!hosts) return;
  std::string target;
  if (path == nullptr || !user::string(path, target, 4096)) target = "?";
  refuse_run(
      fmt::format(
          "the controller replaced itself with {} ({}) after the run had started: the in-process "
          "engine and the run's state would end with this program image. Run it with --engine "
          "served "
          "(every image then is a client of one engine), or exec before the first bridge call",
          target, call),
      "docs/verdict.md");
}

void PreloadRuntime::write_report() {
  // One report per run: the process that claimed it (not a program it started, which inherited
  // the variable).
  if (report_path_.empty() || !report_claimed_) return;
  nlohmann::json j{
      {"pid", ::getpid()}, {"engine", describe()}, {"virtual_time", clock_.has_value()}};
  nlohmann::json stops = nlohmann::json::array();
  for (const auto& [sig, t] : stops_) {
    const char* abbrev = ::sigabbrev_np(sig);
    stops.push_back({{"signal", std::string("SIG") + (abbrev != nullptr ? abbrev : "?")},
                     {"number", sig},
                     {"t_s", static_cast<double>(t) * 1e-9}});
  }
  j["stop_signals"] = stops;
  j["notes"] = notes_;
  j["refused"] = refused_.empty() ? nlohmann::json(nullptr) : nlohmann::json(refused_);
  if (!engine_error_.empty()) j["engine_error"] = engine_error_;
  j["recorded"] = recorded_totals_;
  j["threads"] = threads_.size();
  if (clock_) j["end_s"] = static_cast<double>(clock_->now()) * 1e-9;
  const std::string text = j.dump(2) + "\n", tmp = report_path_ + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return;
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  if (ok)
    ::rename(tmp.c_str(), report_path_.c_str());
  else
    ::unlink(tmp.c_str());
}

void PreloadRuntime::after_fork_child() {
  mutex_.reset_after_fork();
  // The child must not share the parent's connection (replies would interleave), and it must not
  // drive the parent's in-process engine (the run directory is the parent's).
  if (socket_) socket_->abandon();
  if (hosts_in_process()) foreign_ = true;
  // Only the forking thread lives on: it is the child's main thread and holds the baton.
  VThread* me = self();
  threads_.erase(std::remove_if(threads_.begin(), threads_.end(),
                                [&](const auto& t) { return t.get() != me; }),
                 threads_.end());
  if (me != nullptr) {
    me->index = 1;
    me->tid = real::gettid();
    me->state = VThread::State::kRunning;
    pthread_cond_t fresh = PTHREAD_COND_INITIALIZER;
    me->cv = fresh;
  }
  running_ = me;
  live_ = me != nullptr ? 1 : 0;
  watchdog_started_ = false;
  cond_waiters_ = 0;
  mutex_waiters_ = 0;
}

namespace {

void fatal_handler(int sig) {
  PreloadRuntime::get().finalize();
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

}  // namespace

void PreloadRuntime::install_fatal_handlers() {
  // Signals whose default action ends the process: write the run's files first. A handler the
  // program installs later replaces ours (its own exit path then ends the run normally).
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE, SIGALRM, SIGUSR1, SIGUSR2, SIGABRT,
                  SIGSEGV, SIGBUS, SIGFPE, SIGILL}) {
    struct sigaction old {};
    if (::sigaction(sig, nullptr, &old) != 0) continue;
    if ((old.sa_flags & SA_SIGINFO) != 0 || old.sa_handler != SIG_DFL) continue;
    struct sigaction sa {};
    sa.sa_handler = fatal_handler;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;
    ::sigaction(sig, &sa, nullptr);
  }
}

}  // namespace hil::bridge

extern "C" __attribute__((visibility("default"))) hil::bridge::Runtime* hil_bridge_runtime_v1() {
  return &hil::bridge::PreloadRuntime::get();
}
