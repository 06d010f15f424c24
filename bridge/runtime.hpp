// SPDX-License-Identifier: MIT
// The bridge runtime of one controller process: its engine (in-process or a `hil serve` socket,
// chosen by environment), its clock (virtual or wall) and the bookkeeping of bridge calls. Lives
// in libhil_preload.so; the drop-in libnidaqmx.so.1 finds it with dlsym(RTLD_DEFAULT,
// "hil_bridge_runtime_v1"), so both front ends share one connection and one clock.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "bridge/transport.hpp"
#include "protocol/emulator_wire.hpp"

namespace hil::bridge {

class Runtime {
 public:
  Runtime() = default;
  virtual ~Runtime() = default;
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  /// The engine's self-description, connecting (or starting the in-process engine) on first use;
  /// nullptr with `error` set if there is none to reach.
  virtual const protocol::wire::HelloReply* hello(std::string& error) = 0;
  /// One request/reply with the engine as a bridge call: in virtual time the request is stamped
  /// with the controller's clock, the controller is charged for its CPU time since the last
  /// bridge call, and the reply's hold time is added to its clock. Returns 0 or an errno.
  virtual int call(protocol::wire::Frame& request, protocol::wire::Frame& reply,
                   std::chrono::milliseconds timeout, std::string& error) = 0;
  [[nodiscard]] virtual bool virtual_time() = 0;
  /// CLOCK_MONOTONIC as the controller sees it (virtual or real); not a bridge call.
  virtual std::int64_t monotonic_ns() = 0;
  /// A bridge call that returns when CLOCK_MONOTONIC reaches `deadline_ns` (virtual: at once,
  /// with the clock moved there; wall: sleep, then spin the last 150 µs).
  virtual void wait_until_monotonic(std::int64_t deadline_ns) = 0;
  /// The same wait as the kernel's interruptible sleep: 0 at the deadline, EINTR as soon as a
  /// signal handler has run (a signal from outside, or a stop signal of the run). comedi's read.
  virtual int wait_interruptible(std::int64_t deadline_ns) = 0;
  /// Raises the stop signals that came due during bridge calls (SIGINT at the end of a
  /// virtual-time run). Front ends call it after releasing their own locks, so a handler may
  /// use the bridge again.
  virtual void deliver_pending() = 0;
  /// "unix:/tmp/x.sock", "in-process engine (scenarios/maglev.toml)".
  [[nodiscard]] virtual std::string describe() = 0;
  /// Records something the bridge did for the run's events (kind "daqmx_error"): the first 10
  /// per `key`, then one per second of engine time, each with the count so far; every one is
  /// counted in the bridge report. Not a bridge call (no charge, no wait).
  virtual void record(const char* kind, std::uint64_t key, const std::string& detail) = 0;
};

}  // namespace hil::bridge

/// The process's runtime (never nullptr; exported by libhil_preload.so).
extern "C" hil::bridge::Runtime* hil_bridge_runtime_v1();
