// SPDX-License-Identifier: MIT
// NI-DAQmx software events: DAQmxRegisterEveryNSamplesEvent and DAQmxRegisterDoneEvent. A thread
// of the library (one per running task with events) waits on the run's clock until the next N
// samples are due, looks at what the board has acquired, and calls the program's function
// without the library's lock held (the callback reads, as NI's examples do). In virtual time the
// thread is one of the program's (the preload schedules it), so callbacks come at the instants
// the samples are acquired, deterministically.
#include <cmath>
#include <thread>

#include "bridge/daqmx/library.hpp"

namespace hil::daqmx {

namespace {

bool buffered(const Task& t) { return t.timed && t.mode != DAQmx_Val_HWTimedSinglePoint; }

/// What the thread does next: call every-N, call done, wait until `deadline`, or end.
struct Step {
  enum Kind { kEnd, kEveryN, kDone, kWait } kind = kEnd;
  std::int64_t deadline = 0;
  int32 status = 0;
  DAQmxEveryNSamplesEventCallbackPtr every_n = nullptr;
  DAQmxDoneEventCallbackPtr done = nullptr;
  void* data = nullptr;
  uInt32 n = 0;
};

/// Under the library's lock: the next step for the task `key` of run `generation`.
Step next_step(std::uintptr_t key, std::uint64_t generation, std::uint64_t& delivered,
               bool& done_sent) {
  Step s;
  const auto it = lib().tasks.find(key);
  if (it == lib().tasks.end() || it->second.events.generation != generation) return s;
  Task& t = it->second;
  const Events& e = t.events;
  std::uint64_t acquired = 0;
  if (t.running) {
    try {
      // (taking nothing from the board: its buffer overflows as the program's reads let it)
      acquired = acquired_scans(t);
    } catch (const Failure& f) {  // the acquisition failed (an overrun): the done event says so
      if (e.done == nullptr || done_sent) return s;
      done_sent = true;
      return Step{Step::kDone, 0, f.code, nullptr, e.done, e.done_data, 0};
    }
  } else if (!t.done) {
    return s;  // stopped by the program: no more events
  } else {
    acquired = t.samples;
  }
  const bool finite = t.mode == DAQmx_Val_FiniteSamps;
  if (finite) acquired = std::min<std::uint64_t>(acquired, t.samples);
  if (e.every_n != nullptr && acquired >= delivered + e.n) {
    delivered += e.n;
    return Step{Step::kEveryN, 0, 0, e.every_n, nullptr, e.every_n_data, e.n};
  }
  if (finite && acquired >= t.samples) {
    if (e.done == nullptr || done_sent) return s;
    done_sent = true;
    return Step{Step::kDone, 0, 0, nullptr, e.done, e.done_data, 0};
  }
  s.kind = Step::kWait;
  if (e.every_n == nullptr && !finite) {
    // A continuous task's done event comes only with an error: looked for every 10 ms.
    s.deadline = mono_ns() + 10'000'000;
    return s;
  }
  // The instant the scan that completes the next event is due (the first comes a period in).
  const std::uint64_t target = e.every_n != nullptr ? delivered + e.n : t.samples;
  s.deadline =
      t.t0 + static_cast<std::int64_t>(std::ceil(static_cast<double>(target) * 1e9 / t.rate));
  return s;
}

void deliver_events(std::uintptr_t key, std::uint64_t generation) {
  std::uint64_t delivered = 0;
  bool done_sent = false;
  auto* handle = reinterpret_cast<TaskHandle>(key);
  for (;;) {
    Step s;
    {
      std::lock_guard lock(lib().mutex);
      try {
        s = next_step(key, generation, delivered, done_sent);
      } catch (...) {
        return;
      }
    }
    switch (s.kind) {
      case Step::kEnd:
        return;
      case Step::kEveryN:
        s.every_n(handle, DAQmx_Val_Acquired_Into_Buffer, s.n, s.data);
        break;
      case Step::kDone:
        s.done(handle, s.status, s.data);
        if (s.status != 0) return;
        break;
      case Step::kWait:
        wait_until(s.deadline);
        break;
    }
  }
}

std::uintptr_t key_of(const Task& t) {
  for (const auto& [key, task] : lib().tasks)
    if (&task == &t) return key;
  return 0;
}

}  // namespace

void verify_events(const Task& t) {
  const Events& e = t.events;
  if (e.every_n == nullptr) return;
  if (!buffered(t) || t.channels.front().type == ChanType::kAo ||
      t.channels.front().type == ChanType::kDo)
    throw Failure{DAQmxErrorEveryNSamplesAcqIntoBufferEventNotSupportedByDevice,
                  fmt::format("Every N Samples Acquired Into Buffer event is not supported by "
                              "the task: it needs a buffered input task (sample clock timing, "
                              "finite or continuous samples).\nTask Name: {}",
                              t.name)};
  if (t.mode == DAQmx_Val_ContSamps && std::max<uInt64>(t.samples, 1000) % e.n != 0)
    throw Failure{
        DAQmxErrorBufferSizeNotMultipleOfEveryNSampsEventIntervalWhenDMA,
        fmt::format("The buffer size ({} samples per channel) is not a multiple of the "
                    "Every N Samples event interval ({}), as DMA requires.\nTask Name: {}",
                    std::max<uInt64>(t.samples, 1000), e.n, t.name)};
}

void start_events(Task& t) {
  ++t.events.generation;
  if ((t.events.every_n == nullptr && t.events.done == nullptr) || !buffered(t)) return;
  const std::uintptr_t key = key_of(t);
  if (key == 0) return;
  std::thread(deliver_events, key, t.events.generation).detach();
}

/// What both registrations refuse: a running task, and options (synchronous callbacks).
void check_registrable(const Task& t, uInt32 options) {
  if (t.running)
    throw Failure{DAQmxErrorCannotRegisterDAQmxSoftwareEventWhileTaskIsRunning,
                  fmt::format("DAQmx software events cannot be registered or unregistered while "
                              "the task is running.\nTask Name: {}",
                              t.name)};
  if (options != 0)
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("Requested value is not a supported value for this property.\n"
                              "Property: options\nRequested Value: {}\nYou Can Select: 0 "
                              "(synchronous event callbacks are not emulated)\nTask Name: {}",
                              options, t.name)};
}

}  // namespace hil::daqmx

using namespace hil::daqmx;

HIL_EXPORT int32 DAQmxRegisterEveryNSamplesEvent(TaskHandle h, int32 type, uInt32 nSamples,
                                                 uInt32 options,
                                                 DAQmxEveryNSamplesEventCallbackPtr callback,
                                                 void* data) {
  return guarded("DAQmxRegisterEveryNSamplesEvent", [&] {
    Task& t = task_of(h);
    check_registrable(t, options);
    if (type == DAQmx_Val_Transferred_From_Buffer)
      throw Failure{DAQmxErrorEveryNSampsTransferredFromBufferEventNotSupportedByDevice,
                    fmt::format("Every N Samples Transferred From Buffer event is not supported: "
                                "no output of the emulated PCI-6221 is buffered.\nTask Name: {}",
                                t.name)};
    if (type != DAQmx_Val_Acquired_Into_Buffer)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("Requested value is not a supported value for this property.\n"
                                "Property: everyNsamplesEventType\nRequested Value: {}\nYou Can "
                                "Select: DAQmx_Val_Acquired_Into_Buffer (1)\nTask Name: {}",
                                type, t.name)};
    if (callback != nullptr && nSamples == 0)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("Requested value is not a supported value for this property.\n"
                                "Property: nSamples\nRequested Value: 0\nTask Name: {}",
                                t.name)};
    t.events.every_n = callback;  // NULL unregisters
    t.events.n = nSamples;
    t.events.every_n_data = data;
    return 0;
  });
}

HIL_EXPORT int32 DAQmxRegisterDoneEvent(TaskHandle h, uInt32 options,
                                        DAQmxDoneEventCallbackPtr callback, void* data) {
  return guarded("DAQmxRegisterDoneEvent", [&] {
    Task& t = task_of(h);
    check_registrable(t, options);
    t.events.done = callback;
    t.events.done_data = data;
    return 0;
  });
}
