// SPDX-License-Identifier: MIT
// Inside libnidaqmx.so.1: the state of tasks and channels, the emulator connection, channel-name
// parsing, task start/stop, reads and scaling. The C entry points are in api_tasks.cpp and
// api_properties.cpp. Internal: nothing here is exported from the library.
#pragma once

#include <time.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bridge/daqmx/NIDAQmx.h"
#include "bridge/runtime.hpp"
#include "protocol/daq.hpp"
#include "protocol/emulator_wire.hpp"

namespace hil::daqmx {

namespace wire = hil::protocol::wire;
// The DAQ vocabulary of the wire requests (protocol/daq.hpp; `daq` is the request function).
using hil::protocol::daq::AiTerminal;
using hil::protocol::daq::ChannelKind;
using hil::protocol::daq::CountDirection;
using hil::protocol::daq::CounterMode;
using hil::protocol::daq::IndexPhase;
namespace daq_status = hil::protocol::daq::status;

/// A DAQmx failure: status code and the extended message.
struct Failure {
  int32 code;
  std::string message;
  bool from_engine = false;  ///< the emulator refused the request (it recorded the event itself)
  bool link_lost = false;  ///< the emulator could not be reached or did not answer: nobody to tell
};

/// DAQmxGetExtendedErrorInfo: the message of the calling thread's last failing call.
extern thread_local std::string g_extended;

enum class ChanType { kAi, kAo, kCi, kDi, kDo };
enum class CiKind { kAngular, kLinear, kEdges };

struct Channel {
  ChanType type = ChanType::kAi;
  std::string name, physical, device;
  std::uint8_t index = 0;
  // AI / AO
  AiTerminal terminal = AiTerminal::kRse;
  std::uint8_t range = 0;
  int32 terminal_config = DAQmx_Val_Cfg_Default;
  double min = -10, max = 10;
  // CI
  CiKind ci = CiKind::kAngular;
  int32 decoding = DAQmx_Val_X4, units = DAQmx_Val_Degrees, z_phase = DAQmx_Val_AHighBHigh;
  bool z_enable = false;
  double z_value = 0, initial = 0, dist_per_pulse = 0;
  uInt32 pulses_per_rev = 0, initial_count = 0;
  int32 edge = DAQmx_Val_Rising, direction = DAQmx_Val_CountUp;
  std::uint8_t pfi[3] = {8, 10, 9};
  // DI / DO: lines [line_lo, line_lo + line_count) of port 0, one value bit per line
  std::uint8_t line_lo = 0, line_count = 8;
  std::string description;  ///< DAQmx_ChanDescr
};

/// The software events a task has registered (DAQmxRegisterEveryNSamplesEvent, …DoneEvent),
/// delivered by a thread of the library on the run's clock (api_events.cpp).
struct Events {
  DAQmxEveryNSamplesEventCallbackPtr every_n = nullptr;
  uInt32 n = 0;
  void* every_n_data = nullptr;
  DAQmxDoneEventCallbackPtr done = nullptr;
  void* done_data = nullptr;
  /// Bumped by every start and stop: the delivery thread of an earlier run of the task ends.
  std::uint64_t generation = 0;
};

struct Task {
  std::string name;
  std::vector<Channel> channels;
  bool timed = false;
  int32 mode = DAQmx_Val_FiniteSamps;
  double rate = 0;
  std::string source;
  uInt64 samples = 0;
  bool running = false, implicit = false, done = false;
  std::uint32_t acquisition = 0;
  std::uint64_t scans_read = 0;
  std::int64_t t0 = 0;  ///< the run's CLOCK_MONOTONIC when the task started (ns)
  std::int64_t last_edge = 0;
  int32 edge = DAQmx_Val_Rising;  ///< the sample clock's active edge
  // Read properties (DAQmx_Read_*): where a read starts, and whether it starts the task.
  int32 read_relative_to = DAQmx_Val_CurrReadPos;
  int32 read_offset = 0;
  bool read_auto_start = true, read_all_available = false;
  int32 read_wait_mode = DAQmx_Val_WaitForInterrupt;
  double read_sleep_time = 0.001;
  /// Scans fetched from the board (to find where a read starts) and not yet read, and the last
  /// scans returned (a read may start at one of them again).
  std::vector<std::uint32_t> unread, returned;
  std::string overrun;  ///< the board overwrote unread scans: every read fails until a restart
  /// The channels as created: what DAQmxResetChanAttribute goes back to.
  std::vector<Channel> created;
  Events events;
};

struct Library {
  std::mutex mutex;
  std::map<std::uintptr_t, Task> tasks;
  std::uintptr_t next_handle = 0x1000;
  std::set<std::pair<std::string, int>> counters_in_use;
};

/// The process-wide state (never destroyed: calls may come from atexit handlers).
Library& lib();

/// The bridge runtime of this process (libhil_preload.so), or nullptr if it is not loaded.
hil::bridge::Runtime* runtime();
/// The run's CLOCK_MONOTONIC in ns (virtual in virtual-time mode).
std::int64_t mono_ns();
std::int64_t ns_of(const timespec& t);
/// Sleeps until the run's CLOCK_MONOTONIC reaches `deadline` (virtual: moves the clock there).
void wait_until(std::int64_t deadline);
/// A DAQmx timeout in nanoseconds: −1 (DAQmx_Val_WaitInfinitely) or more than 10^6 s is for
/// ever (nullopt); another negative value or NaN is an error naming `what`.
std::optional<std::int64_t> timeout_ns(double timeout, const char* what);

/// How long a DAQ request waits for the engine unless the call says otherwise.
inline constexpr std::chrono::milliseconds kDaqCallTimeout{5000};
/// The emulator's answer to one DAQ request, waited for at most `timeout` of wall time (a hung
/// server costs the call that long; reads pass what is left of their DAQmx timeout); throws
/// Failure on an error status or a lost link.
wire::DaqReply daq(wire::DaqRequest request, std::chrono::milliseconds timeout = kDaqCallTimeout);
const std::vector<wire::BoardInfo>& boards();
/// The board named `name`, or Failure −200220 listing the known ones.
const wire::BoardInfo& board(const std::string& name);

std::vector<std::string> split_list(const std::string& s);
struct Physical {
  std::string device, kind;
  int index = 0;
};
/// "Dev1/ai0", "Dev1/ai0:3", comma lists → one entry per channel with `prefix` (ai, ctr, …).
std::vector<Physical> parse_physical(const char* text, const char* prefix, int count);
std::uint8_t parse_pfi(const char* terminal, const std::string& device);
std::string channel_name(const char* assigned, const std::string& physical, std::size_t i,
                         std::size_t n);

Task& task_of(TaskHandle h);
Channel& channel_of(Task& t, const char* name);
void add_channel(Task& t, Channel c);
wire::DaqChannelSpec spec_of(const Channel& c);
/// Counts → channel units, and back (the Z reload value).
double scale_counter(const Channel& c, std::uint32_t raw);
std::uint32_t counts_of(const Channel& c, double value);
double ai_volts(const Channel& c, std::uint32_t raw);
void start(Task& t, bool implicit);
/// What DAQmxStartTask refuses, checked without starting (DAQmxTaskControl Verify, Commit).
void verify(const Task& t);
/// DAQmxIsTaskDone: not running, or a finite acquisition whose last sample is due.
bool is_done(Task& t);
/// DAQmxCfgSampClkTiming's checks and effect; `whole` false: one timing attribute set on its
/// own (a rate not yet set and a finite count of 0 are left to DAQmxStartTask to refuse).
void set_sample_clock(Task& t, const std::string& source, double rate, int32 edge, int32 mode,
                      uInt64 samples, bool whole = true);
void stop(Task& t);
/// Checks the task's registered events against its timing (DAQmxStartTask's errors).
void verify_events(const Task& t);
/// Starts the thread that delivers the running task's events (none registered: nothing).
void start_events(Task& t);
/// Raw scans for a read of `n` samples per channel (−1 = auto), interleaved by scan.
std::vector<std::uint32_t> read_raw(Task& t, int32 n, double timeout, std::size_t& scans);
void require_type(const Task& t, ChanType type, const char* what);
/// Fetches what the board has acquired for a clocked task into its unread scans; how many scans
/// are unread (0 for a task without a buffer).
std::uint64_t fetch_available(Task& t);
/// How many scans the board has acquired for a clocked task since it started, taking none (the
/// board's buffer stays as the program left it, so it overflows as it would); an overrun is kept
/// as fetch_scans keeps it.
std::uint64_t acquired_scans(Task& t);
/// Up to `count` scans of the task's acquisition (an overrun is kept: see Task::overrun).
std::vector<std::uint32_t> fetch_scans(Task& t, std::uint64_t count,
                                       std::chrono::milliseconds timeout);
/// "Dev1/ai0, Dev1/ai1, …": a device's `n` physical channels of one kind (NI's list format).
std::string list_of(const std::string& device, const char* kind, int n);
/// The task's channel names as NI lists them ("a, b").
std::string channel_names(const Task& t);
/// The NI-DAQmx version the emulated driver reports (docs/references/devices.md §3.6).
inline constexpr uInt32 kNidaqMajor = 25, kNidaqMinor = 5, kNidaqUpdate = 0;
/// NI string-property convention: size 0 → bytes needed; too small → truncated + warning.
int32 put_string(const std::string& s, char* data, uInt32 size);

template <typename T, typename Convert>
void deliver(Task& t, const std::vector<std::uint32_t>& raw, std::size_t scans,
             bool group_by_channel, T* array, uInt32 size, int32* read, Convert convert) {
  const std::size_t width = t.channels.size();
  if (array == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "readArray is NULL"};
  if (static_cast<std::size_t>(size) < scans * width)
    throw Failure{
        DAQmxErrorReadBufferTooSmall,
        fmt::format(
            "Buffer is too small to fit read data: {} samples for {} scans of {} channel(s).", size,
            scans, width)};
  for (std::size_t s = 0; s < scans; ++s)
    for (std::size_t c = 0; c < width; ++c) {
      const std::size_t at = group_by_channel ? c * scans + s : s * width + c;
      array[at] = convert(t.channels[c], raw[s * width + c]);
    }
  if (read != nullptr) *read = static_cast<int32>(scans);
}

/// Runs `body`, turning failures (and anything unexpected) into a status code; never throws.
template <typename F>
int32 guarded(const char* function, F&& body) noexcept {
  // Stop signals that came due in virtual time are raised once the library's lock is released.
  struct Deliver {
    ~Deliver() {
      if (hil::bridge::Runtime* rt = runtime()) rt->deliver_pending();
    }
  } deliver;
  try {
    std::lock_guard lock(lib().mutex);
    const int32 status = body();
    return status;
  } catch (const Failure& f) {
    g_extended = fmt::format("{}\nStatus Code: {}\nFunction: {}", f.message, f.code, function);
    // Visible in the run's events, as the emulator's own refusals are (those it records itself).
    // Not when the engine is out of reach: telling it would only wait for it once more.
    if (hil::bridge::Runtime* rt = runtime();
        rt != nullptr && !f.from_engine && !f.link_lost && f.code < 0)
      rt->record("daqmx_error",
                 std::hash<std::string_view>{}(function) ^ static_cast<std::uint32_t>(f.code),
                 fmt::format("{} returned {}: {}", function, f.code,
                             f.message.substr(0, f.message.find('\n'))));
    return f.code;
  } catch (const std::exception& e) {
    g_extended = fmt::format("hil-bridge NI-DAQmx internal error in {}: {}", function, e.what());
    return DAQmxErrorDevCannotBeAccessed;
  } catch (...) {
    g_extended = fmt::format("hil-bridge NI-DAQmx internal error in {}", function);
    return DAQmxErrorDevCannotBeAccessed;
  }
}

template <typename T>
T& out(T* p, const char* what) {
  if (p == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, fmt::format("{} is NULL", what)};
  return *p;
}

}  // namespace hil::daqmx

// Every entry point is declared extern "C" by NIDAQmx.h; definitions only add visibility.
#define HIL_EXPORT extern "C" __attribute__((visibility("default")))
