// SPDX-License-Identifier: MIT
// The scheduler of the controller's threads in virtual time (preload_runtime.hpp,
// docs/virtual-time.md "Threads"): one thread runs at a time; waits are served in deadline
// order, then thread creation order; what cannot be served deterministically is refused, named,
// every time.
#include <fcntl.h>
#include <signal.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

#include <fmt/format.h>

#include "bridge/preload/preload_runtime.hpp"
#include "bridge/real_libc.hpp"

namespace hil::bridge {

__attribute__((tls_model("initial-exec"))) thread_local VThread* t_thread = nullptr;

namespace {

void say(const std::string& msg) {
  const std::string line = "hil-bridge: " + msg + "\n";
  ::syscall(SYS_write, STDERR_FILENO, line.data(), line.size());
}

using State = VThread::State;

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::string s;
  std::getline(in, s, '\0');
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

/// The name of a system call a blocked thread is in (x86-64 and AArch64 numbers of the usual ones).
std::string syscall_name(long nr) {
#if defined(__x86_64__)
  switch (nr) {
    case 0:
      return "read";
    case 1:
      return "write";
    case 7:
      return "poll";
    case 23:
      return "select";
    case 35:
      return "nanosleep";
    case 43:
      return "accept";
    case 45:
      return "recvfrom";
    case 47:
      return "recvmsg";
    case 61:
      return "wait4";
    case 202:
      return "futex";
    case 230:
      return "clock_nanosleep";
    case 232:
      return "epoll_wait";
    case 270:
      return "pselect6";
    case 271:
      return "ppoll";
    case 281:
      return "epoll_pwait";
    case 288:
      return "accept4";
  }
#elif defined(__aarch64__)
  switch (nr) {
    case 63:
      return "read";
    case 64:
      return "write";
    case 98:
      return "futex";
    case 101:
      return "nanosleep";
    case 115:
      return "clock_nanosleep";
    case 202:
      return "accept";
    case 207:
      return "recvfrom";
    case 212:
      return "recvmsg";
    case 73:
      return "ppoll";
    case 72:
      return "pselect6";
    case 22:
      return "epoll_pwait";
  }
#endif
  return fmt::format("system call {}", nr);
}

}  // namespace

// --- thread records ----------------------------------------------------------------------------

void PreloadRuntime::register_main() {
  auto t = std::make_unique<VThread>();
  t->index = 1;
  t->tid = real::gettid();
  t->handle = ::pthread_self();
  t->state = State::kRunning;
  t_thread = t.get();
  running_ = t.get();
  threads_.push_back(std::move(t));
  live_ = 1;
}

VThread* PreloadRuntime::register_self() const {
  // The first scheduled call of the process is the main thread's (pthread_create registers it
  // before any other thread exists).
  auto& rt = const_cast<PreloadRuntime&>(*this);
  std::lock_guard lock(mutex_);
  if (t_thread == nullptr && rt.threads_.empty() && real::gettid() == ::getpid())
    rt.register_main();
  return t_thread;
}

VThread* PreloadRuntime::main_thread() {
  for (const auto& t : threads_)
    if (t->state != State::kExited) return t.get();
  return nullptr;
}

VThread* PreloadRuntime::thread_of(pthread_t handle) {
  std::lock_guard lock(mutex_);
  // The newest first: libc reuses a joined thread's handle for the next thread it creates.
  for (auto it = threads_.rbegin(); it != threads_.rend(); ++it)
    if ((*it)->index > 0 && ::pthread_equal((*it)->handle, handle)) return it->get();
  return nullptr;
}

VThread* PreloadRuntime::thread_prepare() {
  std::lock_guard lock(mutex_);
  VThread* me = self();
  if (me == nullptr || !clock_) return nullptr;
  auto t = std::make_unique<VThread>();
  t->index = static_cast<int>(threads_.size()) + 1;
  t->state = State::kReady;
  t->ready_at = clock_->now();
  t->wake = Wake::kNotified;
  VThread* raw = t.get();
  threads_.push_back(std::move(t));
  ++live_;
  if (!watchdog_started_) start_watchdog();
  return raw;
}

void PreloadRuntime::thread_abandon(VThread* t) {
  std::lock_guard lock(mutex_);
  t->state = State::kExited;
  t->index = -t->index;  // never matched by thread_of
  --live_;
}

void PreloadRuntime::thread_created(VThread* t, pthread_t handle) {
  std::lock_guard lock(mutex_);
  t->handle = handle;
}

void PreloadRuntime::thread_begin(VThread* t) {
  std::lock_guard lock(mutex_);
  t_thread = t;
  t->tid = real::gettid();
  t->handle = ::pthread_self();
  wait_for_baton(t);
  if (!clock_->fixed_cost()) t->last_cpu = real::thread_cpu_ns();
  ++generation_;
}

void PreloadRuntime::thread_end(VThread* t) {
  std::lock_guard lock(mutex_);
  if (t->state == State::kExited) return;
  notify(WaitKind::kJoin, t, true);
  t->state = State::kExited;
  --live_;
  t_thread = nullptr;  // its thread-local destructors run unscheduled
  if (running_ == t) {
    running_ = nullptr;
    schedule_next();
  }
}

// --- waits ---------------------------------------------------------------------------------------

bool PreloadRuntime::has_waiters(WaitKind kind) const {
  if (kind == WaitKind::kCond) return cond_waiters_.load(std::memory_order_relaxed) > 0;
  if (kind == WaitKind::kMutex) return mutex_waiters_.load(std::memory_order_relaxed) > 0;
  return true;
}

void PreloadRuntime::notify(WaitKind kind, const void* object, bool all) {
  std::lock_guard lock(mutex_);
  if (!clock_) return;
  for (;;) {
    VThread* first = nullptr;
    for (const auto& t : threads_)
      if (t->state == State::kWaiting && t->kind == kind && t->object == object &&
          (first == nullptr || t->wait_seq < first->wait_seq))
        first = t.get();
    if (first == nullptr) return;
    first->state = State::kReady;
    first->ready_at = clock_->now();
    first->wake = Wake::kNotified;
    if (!all) return;
  }
}

Wake PreloadRuntime::block(WaitKind kind, const void* object, std::int64_t deadline,
                           const char* what, bool restartable) {
  for (;;) {
    Wake w = Wake::kDeadline;
    int sig = 0;
    {
      std::lock_guard lock(mutex_);
      VThread* me = self();
      if (me == nullptr || !clock_) return Wake::kDeadline;
      me->state = State::kWaiting;
      me->kind = kind;
      me->object = object;
      me->deadline = deadline;
      me->what = what;
      me->wait_seq = ++wait_seq_;
      me->checked_generation = generation_;
      if (kind == WaitKind::kCond) ++cond_waiters_;
      if (kind == WaitKind::kMutex) ++mutex_waiters_;
      if (running_ == me) running_ = nullptr;
      schedule_next();
      wait_for_baton(me);
      if (kind == WaitKind::kCond) --cond_waiters_;
      if (kind == WaitKind::kMutex) --mutex_waiters_;
      w = me->wake;
      if (kind != WaitKind::kMutex && kind != WaitKind::kJoin) me->waited = true;
      if (w == Wake::kSignal) {
        sig = me->pending_stop;
        me->pending_stop = 0;
      }
    }
    if (w != Wake::kSignal) return w;
    bool restart = false;
    if (sig != 0 && deliver(sig, &restart) && !(restartable && restart)) return Wake::kSignal;
    // No handler ran (or it restarts the call): keep waiting, unless the deadline has passed.
    if (now() >= deadline) return Wake::kDeadline;
  }
}

WaitEnd PreloadRuntime::wait_deadline(std::int64_t deadline, WaitKind kind, const char* what,
                                      bool restartable) {
  bool alone = true;
  {
    std::lock_guard lock(mutex_);
    VThread* me = self();
    alone = me == nullptr || live_ <= 1;
  }
  if (alone) {
    // One thread: the clock moves to the deadline through the stop times, raising their signals.
    for (;;) {
      int sig = 0;
      {
        std::lock_guard lock(mutex_);
        const std::int64_t stop = clock_->next_stop();
        if (deadline <= stop) {
          if (deadline == kNever) return WaitEnd::kOutside;
          if (VThread* me = self(); me != nullptr && deadline > clock_->now()) me->waited = true;
          clock_->advance_to(deadline);
          return WaitEnd::kReached;
        }
        clock_->advance_to(stop);
        sig = take_stop();
      }
      bool restart = false;
      if (sig != 0 && deliver(sig, &restart) && !(restartable && restart))
        return WaitEnd::kInterrupted;
    }
  }
  switch (block(kind, nullptr, deadline, what, restartable)) {
    case Wake::kDeadline:
      return WaitEnd::kReached;
    case Wake::kSignal:
      return WaitEnd::kInterrupted;
    case Wake::kOutside:
      return WaitEnd::kOutside;
    case Wake::kNotified:
    case Wake::kRecheck:
      return WaitEnd::kRecheck;
  }
  return WaitEnd::kReached;
}

// --- handing over
// ---------------------------------------------------------------------------------

void PreloadRuntime::run(VThread* t, Wake why) {
  t->state = State::kRunning;
  t->wake = why;
  running_ = t;
  real::pthread().cond_signal(&t->cv);
}

void PreloadRuntime::wait_for_baton(VThread* t) {
  while (running_ != t) mutex_.wait(t->cv);
}

VThread* PreloadRuntime::first_due(std::int64_t now, std::int64_t* key_out) {
  // The thread whose time has come first: ready ones by when they became ready, waiting ones
  // whose deadline has passed by their deadline; ties by creation order.
  VThread* best = nullptr;
  std::int64_t best_key = 0;
  for (const auto& t : threads_) {
    std::int64_t key = 0;
    if (t->state == State::kReady)
      key = t->ready_at;
    else if (t->state == State::kWaiting && t->deadline <= now)
      key = t->deadline;
    else
      continue;
    if (best == nullptr || key < best_key || (key == best_key && t->index < best->index)) {
      best = t.get();
      best_key = key;
    }
  }
  if (key_out != nullptr) *key_out = best_key;
  return best;
}

void PreloadRuntime::run_due(VThread* t) {
  run(t, t->state == State::kReady ? t->wake : Wake::kDeadline);
}

void PreloadRuntime::maybe_yield() {
  if (live_ <= 1) return;
  VThread* me = running_;
  const std::int64_t now = clock_->now();
  std::int64_t key = 0;
  VThread* best = first_due(now, &key);
  if (best == nullptr || key > now || (key == now && best->index > me->index)) return;
  me->state = State::kReady;
  me->ready_at = now;
  me->wake = Wake::kNotified;
  run_due(best);
  wait_for_baton(me);
}

void PreloadRuntime::schedule_next() {
  if (live_ <= 0) return;  // every thread has ended: nothing to run (the process is exiting)
  for (;;) {
    // 1. A thread ready now (or whose deadline has passed): the earliest, ties by creation order.
    if (VThread* best = first_due(clock_->now(), nullptr)) return run_due(best);
    // 2. A poll/select/epoll that has not looked since another thread ran: it looks now.
    for (const auto& t : threads_)
      if (t->state == State::kWaiting && t->kind == WaitKind::kPoll &&
          t->checked_generation < generation_)
        return run(t.get(), Wake::kRecheck);
    // Every live thread waits on another (condition variable, mutex, join) with no timeout:
    // nothing the program does can wake any of them (a signal handler must not signal a
    // condition variable), so the run's stop signals would only hide a deadlock.
    {
      bool all_sync = live_ > 0;
      for (const auto& t : threads_) {
        if (t->state == State::kExited) continue;
        const bool sync =
            t->kind == WaitKind::kCond || t->kind == WaitKind::kMutex || t->kind == WaitKind::kJoin;
        if (t->state != State::kWaiting || t->deadline != kNever || !sync) all_sync = false;
      }
      if (all_sync)
        refuse("a deadlock: every thread waits with no timeout (" + threads_text() +
               "), and nothing in the program can wake any of them");
    }
    // 3. Time moves on to the earliest deadline, or to the run's next stop signal.
    VThread* earliest = nullptr;
    for (const auto& t : threads_)
      if (t->state == State::kWaiting && t->deadline != kNever &&
          (earliest == nullptr || t->deadline < earliest->deadline ||
           (t->deadline == earliest->deadline && t->index < earliest->index)))
        earliest = t.get();
    const std::int64_t stop = clock_->next_stop();
    if (stop != kNever && (earliest == nullptr || stop < earliest->deadline)) {
      clock_->advance_to(stop);
      const int sig = take_stop();
      VThread* target = main_thread();
      if (sig == 0 || target == nullptr) continue;
      if (target->state == State::kOutside) {
        // In a real blocking call: the kernel interrupts it (the default action ends the run).
        struct sigaction sa {};
        ::sigaction(sig, nullptr, &sa);
        if ((sa.sa_flags & SA_SIGINFO) == 0 && sa.sa_handler == SIG_DFL) finalize();
        ::syscall(SYS_tgkill, ::getpid(), target->tid, sig);
        continue;
      }
      target->pending_stop = sig;
      return run(target, Wake::kSignal);
    }
    if (earliest != nullptr) {
      clock_->advance_to(earliest->deadline);
      return run(earliest, Wake::kDeadline);
    }
    // 4. No deadline anywhere: a thread in a real blocking call may still come back; a poll on
    //    real descriptors may still become ready in the kernel.
    for (const auto& t : threads_)
      if (t->state == State::kOutside) return;  // the baton waits for it
    for (const auto& t : threads_)
      if (t->state == State::kWaiting && t->kind == WaitKind::kPoll)
        return run(t.get(), Wake::kOutside);
    // 5. Every thread waits for another, with no timeout: the program is deadlocked.
    refuse("every thread waits with no timeout (" + threads_text() +
           "): nothing in the program or the run can wake any of them");
  }
}

std::string PreloadRuntime::threads_text() const {
  std::string out;
  for (const auto& t : threads_) {
    if (t->state == State::kExited) continue;
    const std::string name = read_file(fmt::format("/proc/self/task/{}/comm", t->tid));
    std::string what;
    switch (t->state) {
      case State::kRunning:
        what = "running";
        break;
      case State::kReady:
        what = "ready to run";
        break;
      case State::kOutside:
        what = fmt::format("in {} outside virtual time", t->what);
        break;
      case State::kWaiting: {
        std::string on;
        if (t->kind == WaitKind::kJoin)
          on = fmt::format(" for thread {}", static_cast<const VThread*>(t->object)->index);
        what = fmt::format("in {}{}", t->what, on);
        if (t->deadline != kNever)
          what += fmt::format(" until t = {:.6f} s", static_cast<double>(t->deadline) * 1e-9);
        break;
      }
      case State::kExited:
        break;
    }
    out += fmt::format("{}thread {} ({}) {}", out.empty() ? "" : "; ", t->index, name, what);
  }
  return out;
}

// --- what cannot be served -----------------------------------------------------------------------

void PreloadRuntime::refuse(const std::string& why) {
  refuse_run("virtual time: " + why, "docs/virtual-time.md \"Threads\"");
}

void PreloadRuntime::refuse_run(const std::string& why, const char* doc) {
  {
    std::lock_guard lock(mutex_);
    refused_ = why;
    send_note("refused", refused_);
  }
  say(fmt::format("{}. Stopping the controller ({}).", refused_, doc));
  finalize();
  // What the program printed so far is part of what the user needs to see why: flush its
  // standard streams, unless another thread holds one (a blocked thread may: never wait).
  for (FILE* f : {stdout, stderr}) {
    if (::ftrylockfile(f) != 0) continue;
    ::fflush_unlocked(f);
    ::funlockfile(f);
  }
  ::_exit(70);
}

void PreloadRuntime::start_watchdog() {
  watchdog_started_ = true;
  static const auto real_create =
      real::next<int (*)(pthread_t*, const pthread_attr_t*, void* (*)(void*), void*)>(
          "pthread_create");
  pthread_t handle;
  InRuntime guard;  // the watchdog is not one of the controller's threads
  real_create(
      &handle, nullptr,
      [](void*) -> void* {
        t_in_runtime = true;
        PreloadRuntime::get().watchdog_loop();
        return nullptr;
      },
      nullptr);
  ::pthread_detach(handle);
}

void PreloadRuntime::watchdog_loop() {
  // The thread that holds the baton blocked in the kernel outside the bridge (a semaphore, a
  // barrier, a read of a pipe…) while others wait on the clock: nothing will ever wake it.
  // Seen as the same thread, in the same system call, with no bridge call, for 0.3 s.
  std::uint64_t last_progress = 0;
  int last_index = 0, strikes = 0;
  for (;;) {
    const timespec tick{0, 100'000'000};
    real::clock_nanosleep(CLOCK_MONOTONIC, 0, &tick, nullptr);
    std::string why;
    {
      std::lock_guard lock(mutex_);
      VThread* r = running_;
      bool others_wait = false;
      for (const auto& t : threads_)
        if (t.get() != r && (t->state == State::kWaiting || t->state == State::kReady))
          others_wait = true;
      if (r == nullptr || !others_wait || r->state != State::kRunning) {
        strikes = 0;
        continue;
      }
      const std::string stat = read_file(fmt::format("/proc/self/task/{}/stat", r->tid));
      const auto paren = stat.rfind(") ");
      const char state =
          paren != std::string::npos && paren + 2 < stat.size() ? stat[paren + 2] : 'R';
      const std::string sc = read_file(fmt::format("/proc/self/task/{}/syscall", r->tid));
      const bool in_syscall = !sc.empty() && sc != "running" && (state == 'S' || state == 'D');
      if (!in_syscall || r->progress != last_progress || r->index != last_index) {
        last_progress = r->progress;
        last_index = r->index;
        strikes = 0;
        continue;
      }
      if (++strikes < 3) continue;
      const long nr = std::strtol(sc.c_str(), nullptr, 10);
      std::string call = syscall_name(nr);
      const std::string thread = fmt::format(
          "thread {} ({})", r->index, read_file(fmt::format("/proc/self/task/{}/comm", r->tid)));
      if (call != "futex") {
        // Real I/O (a socket, a pipe, a device): its data comes in wall time and may still come;
        // meanwhile virtual time stands still. Said once; hil run's watchdog ends a run that
        // never moves again (hung).
        const long fd = std::strtol(sc.c_str() + sc.find(' '), nullptr, 0);
        char link[256];
        const long n = ::syscall(SYS_readlinkat, AT_FDCWD,
                                 fmt::format("/proc/self/fd/{}", fd).c_str(), link, sizeof link);
        const bool ec = n <= 0;
        const std::string what =
            ec ? std::string() : std::string(link, static_cast<std::size_t>(n));
        why = fmt::format(
            "virtual time: {} blocks in {} on real I/O ({}) while it holds the run's virtual CPU: "
            "the other "
            "threads and virtual time wait until its data comes (use poll with a timeout on it)",
            thread, call, ec ? std::string("a descriptor") : what.substr(0, what.find(':')));
        strikes = 0;
        last_progress = ~std::uint64_t{0};
      } else {
        why = fmt::format(
            "{} is blocked in a futex wait (sem_wait, pthread_barrier_wait, pthread_rwlock_*, "
            "pthread_spin_*, or a raw futex: not scheduled in virtual time) outside the bridge "
            "while it "
            "holds the run's virtual CPU; {}",
            thread, threads_text());
      }
    }
    if (why.rfind("virtual time: ", 0) == 0) {
      note(why);
      continue;
    }
    refuse(why);
  }
}

}  // namespace hil::bridge
