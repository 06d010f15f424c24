// SPDX-License-Identifier: MIT
// The pthread interposers of libhil_preload.so: in virtual time the controller's threads are
// scheduled by the runtime (preload_runtime.hpp), so thread start and end, joins, mutex contention
// and condition-variable waits (with virtual timeouts) are bridge waits. Otherwise, and for threads
// the runtime does not schedule, every call is libc's.
#include <errno.h>
#include <pthread.h>
#include <time.h>

#include "bridge/preload/preload_runtime.hpp"
#include "bridge/preload/real_sync.hpp"
#include "bridge/real_libc.hpp"

#define HIL_EXPORT extern "C" __attribute__((visibility("default")))

using namespace hil::bridge;

namespace {

/// The runtime if the calling thread's pthread calls are scheduled, else nullptr.
PreloadRuntime* scheduling() {
  if (t_in_runtime) return nullptr;
  PreloadRuntime& rt = PreloadRuntime::get();
  if (!rt.schedules_threads()) return nullptr;
  if (rt.self() == nullptr) return nullptr;
  return &rt;
}

struct Start {
  void* (*fn)(void*);
  void* arg;
  VThread* thread;
};

void* trampoline(void* p) {
  Start start = *static_cast<Start*>(p);
  delete static_cast<Start*>(p);
  PreloadRuntime& rt = PreloadRuntime::get();
  rt.thread_begin(start.thread);
  void* result = start.fn(start.arg);
  rt.thread_end(start.thread);
  return result;
}

const auto real_create =
    real::next<int (*)(pthread_t*, const pthread_attr_t*, void* (*)(void*), void*)>(
        "pthread_create");
const auto real_join = real::next<int (*)(pthread_t, void**)>("pthread_join");
const auto real_exit = real::next<void (*)(void*)>("pthread_exit");
const auto real_mutex_timedlock =
    real::next<int (*)(pthread_mutex_t*, const timespec*)>("pthread_mutex_timedlock");
const auto real_mutex_clocklock =
    real::next<int (*)(pthread_mutex_t*, clockid_t, const timespec*)>("pthread_mutex_clocklock");
const auto real_cond_timedwait =
    reinterpret_cast<int (*)(pthread_cond_t*, pthread_mutex_t*, const timespec*)>(
        dlvsym(RTLD_NEXT, "pthread_cond_timedwait", "GLIBC_2.3.2"));
const auto real_cond_clockwait =
    real::next<int (*)(pthread_cond_t*, pthread_mutex_t*, clockid_t, const timespec*)>(
        "pthread_cond_clockwait");

/// The engine time of an absolute timeout on `clock`, or -1 for an invalid timespec.
std::int64_t deadline_of(PreloadRuntime& rt, clockid_t clock, const timespec* abstime) {
  if (abstime == nullptr || abstime->tv_nsec < 0 || abstime->tv_nsec >= 1'000'000'000) return -1;
  const ClockKind kind = classify(clock);
  if (kind == ClockKind::kReal) return -1;
  return std::max<std::int64_t>(0, rt.engine_time(kind, to_ns(*abstime)));
}

/// The clock a condition variable's timed waits use: glibc keeps it in bit 1 of __wrefs
/// (pthread_condattr_setclock; 0 = CLOCK_REALTIME, the default).
clockid_t cond_clock(const pthread_cond_t* c) {
  return (c->__data.__wrefs & 2u) != 0 ? CLOCK_MONOTONIC : CLOCK_REALTIME;
}

/// Takes `m` for a scheduled thread: contention is a bridge wait until the holder unlocks
/// (or `deadline`, if finite: then ETIMEDOUT).
int lock_scheduled(PreloadRuntime& rt, pthread_mutex_t* m, std::int64_t deadline,
                   const char* what) {
  for (;;) {
    const int r = real::pthread().mutex_trylock(m);
    if (r != EBUSY) return r;
    // Held by this thread itself (an error-checking or normal mutex locked twice): libc says what
    // happens (EDEADLK, or the program's own deadlock).
    if (m->__data.__owner == rt.self()->tid) return real::pthread().mutex_lock(m);
    if (deadline != kNever && rt.now() >= deadline) return ETIMEDOUT;
    rt.block(WaitKind::kMutex, m, deadline, what, true);
  }
}

int unlock_scheduled(PreloadRuntime* rt, pthread_mutex_t* m) {
  const int r = real::pthread().mutex_unlock(m);
  if (rt != nullptr && r == 0 && rt->has_waiters(WaitKind::kMutex))
    rt->notify(WaitKind::kMutex, m, false);
  return r;
}

int cond_wait_scheduled(PreloadRuntime& rt, pthread_cond_t* c, pthread_mutex_t* m,
                        std::int64_t deadline, const char* what) {
  const int u = unlock_scheduled(&rt, m);
  if (u != 0) return u;  // not the owner (EPERM)
  Wake w = Wake::kNotified;
  // A stop signal's handler does not end a condition-variable wait; the wait goes on.
  do {
    w = rt.block(WaitKind::kCond, c, deadline, what, true);
  } while (w == Wake::kSignal);
  const int l = lock_scheduled(rt, m, kNever, what);
  if (l != 0) return l;
  return w == Wake::kDeadline ? ETIMEDOUT : 0;
}

}  // namespace

// --- threads
// ---------------------------------------------------------------------------------------

HIL_EXPORT int pthread_create(pthread_t* thread, const pthread_attr_t* attr, void* (*fn)(void*),
                              void* arg) {
  PreloadRuntime& rt = PreloadRuntime::get();
  if (t_in_runtime || !rt.schedules_threads()) return real_create(thread, attr, fn, arg);
  rt.activate();  // the engine says whether this run's time is virtual at all
  PreloadRuntime* s = scheduling();
  VThread* t = s != nullptr ? s->thread_prepare() : nullptr;
  if (t == nullptr) return real_create(thread, attr, fn, arg);
  auto* start = new Start{fn, arg, t};
  const int r = real_create(thread, attr, trampoline, start);
  if (r != 0) {
    rt.thread_abandon(t);
    delete start;
    return r;
  }
  rt.thread_created(t, *thread);  // before the creator can join it
  return 0;
}

HIL_EXPORT void pthread_exit(void* value) {
  if (PreloadRuntime* rt = scheduling()) rt->thread_end(rt->self());
  real_exit(value);
  __builtin_unreachable();
}

HIL_EXPORT int pthread_join(pthread_t thread, void** value) {
  if (PreloadRuntime* rt = scheduling()) {
    if (VThread* t = rt->thread_of(thread)) {
      if (t == rt->self()) return EDEADLK;
      while (t->state != VThread::State::kExited)
        rt->block(WaitKind::kJoin, t, kNever, "pthread_join", true);
    }
  }
  return real_join(thread, value);
}

HIL_EXPORT int pthread_timedjoin_np(pthread_t thread, void** value, const timespec* abstime) {
  static const auto real_fn =
      real::next<int (*)(pthread_t, void**, const timespec*)>("pthread_timedjoin_np");
  if (PreloadRuntime* rt = scheduling()) {
    if (VThread* t = rt->thread_of(thread)) {
      const std::int64_t deadline = deadline_of(*rt, CLOCK_REALTIME, abstime);
      if (deadline < 0) return EINVAL;
      while (t->state != VThread::State::kExited) {
        if (rt->now() >= deadline) return ETIMEDOUT;
        rt->block(WaitKind::kJoin, t, deadline, "pthread_timedjoin_np", true);
      }
      return real_join(thread, value);
    }
  }
  return real_fn(thread, value, abstime);
}

HIL_EXPORT int pthread_clockjoin_np(pthread_t thread, void** value, clockid_t clock,
                                    const timespec* abstime) {
  static const auto real_fn =
      real::next<int (*)(pthread_t, void**, clockid_t, const timespec*)>("pthread_clockjoin_np");
  if (PreloadRuntime* rt = scheduling()) {
    if (VThread* t = rt->thread_of(thread)) {
      const std::int64_t deadline = abstime == nullptr ? kNever : deadline_of(*rt, clock, abstime);
      if (deadline < 0) return EINVAL;
      while (t->state != VThread::State::kExited) {
        if (rt->now() >= deadline) return ETIMEDOUT;
        rt->block(WaitKind::kJoin, t, deadline, "pthread_clockjoin_np", true);
      }
      return real_join(thread, value);
    }
  }
  return real_fn(thread, value, clock, abstime);
}

// --- mutexes -------------------------------------------------------------------------------------

HIL_EXPORT int pthread_mutex_lock(pthread_mutex_t* m) {
  if (PreloadRuntime* rt = scheduling())
    return lock_scheduled(*rt, m, kNever, "pthread_mutex_lock");
  return real::pthread().mutex_lock(m);
}

HIL_EXPORT int pthread_mutex_timedlock(pthread_mutex_t* m, const timespec* abstime) {
  if (PreloadRuntime* rt = scheduling()) {
    const std::int64_t deadline = deadline_of(*rt, CLOCK_REALTIME, abstime);
    if (deadline < 0) return EINVAL;
    return lock_scheduled(*rt, m, deadline, "pthread_mutex_timedlock");
  }
  return real_mutex_timedlock(m, abstime);
}

HIL_EXPORT int pthread_mutex_clocklock(pthread_mutex_t* m, clockid_t clock,
                                       const timespec* abstime) {
  if (PreloadRuntime* rt = scheduling()) {
    const std::int64_t deadline = deadline_of(*rt, clock, abstime);
    if (deadline < 0) return EINVAL;
    return lock_scheduled(*rt, m, deadline, "pthread_mutex_clocklock");
  }
  return real_mutex_clocklock(m, clock, abstime);
}

HIL_EXPORT int pthread_mutex_unlock(pthread_mutex_t* m) {
  return unlock_scheduled(scheduling(), m);
}

// --- condition variables ------------------------------------------------------------------------

HIL_EXPORT int pthread_cond_wait(pthread_cond_t* c, pthread_mutex_t* m) {
  if (PreloadRuntime* rt = scheduling())
    return cond_wait_scheduled(*rt, c, m, kNever, "pthread_cond_wait");
  return real::pthread().cond_wait(c, m);
}

HIL_EXPORT int pthread_cond_timedwait(pthread_cond_t* c, pthread_mutex_t* m,
                                      const timespec* abstime) {
  if (PreloadRuntime* rt = scheduling()) {
    const std::int64_t deadline = deadline_of(*rt, cond_clock(c), abstime);
    if (deadline < 0) return EINVAL;
    return cond_wait_scheduled(*rt, c, m, deadline, "pthread_cond_timedwait");
  }
  return real_cond_timedwait(c, m, abstime);
}

HIL_EXPORT int pthread_cond_clockwait(pthread_cond_t* c, pthread_mutex_t* m, clockid_t clock,
                                      const timespec* abstime) {
  if (PreloadRuntime* rt = scheduling()) {
    const std::int64_t deadline = deadline_of(*rt, clock, abstime);
    if (deadline < 0) return EINVAL;
    return cond_wait_scheduled(*rt, c, m, deadline, "pthread_cond_clockwait");
  }
  return real_cond_clockwait(c, m, clock, abstime);
}

HIL_EXPORT int pthread_cond_signal(pthread_cond_t* c) {
  PreloadRuntime* rt = scheduling();
  if (rt != nullptr && rt->has_waiters(WaitKind::kCond)) rt->notify(WaitKind::kCond, c, false);
  return real::pthread().cond_signal(c);  // a waiter the runtime does not schedule
}

HIL_EXPORT int pthread_cond_broadcast(pthread_cond_t* c) {
  PreloadRuntime* rt = scheduling();
  if (rt != nullptr && rt->has_waiters(WaitKind::kCond)) rt->notify(WaitKind::kCond, c, true);
  return real::pthread().cond_broadcast(c);
}
