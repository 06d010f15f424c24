// SPDX-License-Identifier: MIT
// libnidaqmx.so.1: the NI-DAQmx C API subset of NIDAQmx.h over the hil-bridge transport.
// Tasks, channels, timing and scaling live here (as in NI's driver); the emulator holds the
// boards (codes, counters, sample clocks). One process-wide mutex; no exception leaves a C call.
#include "bridge/daqmx/NIDAQmx.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bridge/socket_transport.hpp"
#include "protocol/emulator_wire.hpp"

namespace {

namespace wire = hil::protocol::wire;

constexpr double kAiRangesV[4] = {10.0, 5.0, 1.0, 0.2};
constexpr std::uint8_t kDefaultPfi[2][3] = {{8, 10, 9}, {3, 11, 4}};  // A, B, Z of ctr0, ctr1
constexpr double kPi = std::numbers::pi;

/// A DAQmx failure: status code and the extended message.
struct Failure {
  int32 code;
  std::string message;
};

thread_local std::string g_extended;  // DAQmxGetExtendedErrorInfo: the last failing call

enum class ChanType { kAi, kAo, kCi, kDi, kDo };
enum class CiKind { kAngular, kLinear, kEdges };

struct Channel {
  ChanType type = ChanType::kAi;
  std::string name, physical, device;
  std::uint8_t index = 0;
  // AI / AO
  std::uint8_t terminal = 0, range = 0;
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
  timespec t0{};
  std::int64_t last_edge = 0;
};

struct Library {
  std::mutex mutex;
  std::unique_ptr<hil::bridge::SocketTransport> transport;
  std::map<std::uintptr_t, Task> tasks;
  std::uintptr_t next_handle = 0x1000;
  std::set<std::pair<std::string, int>> counters_in_use;
};

Library& lib() {
  static Library* l = new Library;  // never destroyed: calls may come from atexit handlers
  return *l;
}

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
std::int64_t ns_of(const timespec& t) { return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec; }

/// Sleeps until CLOCK_MONOTONIC reaches `deadline` (sleep, then spin the last 200 µs).
void wait_until(std::int64_t deadline) {
  for (;;) {
    const std::int64_t now = mono_ns();
    if (now >= deadline) return;
    if (deadline - now > 200'000) {
      const std::int64_t until = deadline - 150'000;
      timespec ts{static_cast<time_t>(until / 1'000'000'000), static_cast<long>(until % 1'000'000'000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    }
  }
}

// --- emulator access ----------------------------------------------------------------------

hil::bridge::SocketTransport& transport() {
  Library& l = lib();
  if (!l.transport) {
    const char* connect = std::getenv("HIL_CONNECT");
    if (connect == nullptr || *connect == '\0')
      throw Failure{DAQmxErrorDevCannotBeAccessed,
                    "hil-bridge NI-DAQmx: HIL_CONNECT is not set, so there is no emulator to reach; run the program "
                    "under `hil run SCENARIO` or `hil exec --connect unix:PATH -- PROGRAM`"};
    l.transport = std::make_unique<hil::bridge::SocketTransport>(connect);
  }
  std::string error;
  if (l.transport->connect(error) != 0)
    throw Failure{DAQmxErrorDevCannotBeAccessed, fmt::format("hil-bridge NI-DAQmx: emulator at {}: {}",
                                                             l.transport->endpoint(), error)};
  return *l.transport;
}

const std::vector<wire::BoardInfo>& boards() { return transport().hello()->boards; }

const wire::BoardInfo& board(const std::string& name) {
  for (const auto& b : boards())
    if (b.name == name) return b;
  std::string known;
  for (const auto& b : boards()) known += (known.empty() ? "" : ", ") + b.name;
  throw Failure{DAQmxErrorInvalidDeviceID,
                fmt::format("Device identifier is invalid.\nDevice Specified: {}\nSuggested Device(s): {}", name,
                            known.empty() ? "(none in this scenario)" : known)};
}

wire::DaqReply daq(wire::DaqRequest request) {
  hil::bridge::SocketTransport& t = transport();
  wire::Frame reply;
  std::string error;
  if (t.call(wire::Frame{0, std::move(request)}, reply, std::chrono::milliseconds(5000), error) != 0)
    throw Failure{DAQmxErrorDevCannotBeAccessed, fmt::format("hil-bridge NI-DAQmx: emulator at {}: {}", t.endpoint(), error)};
  if (auto* e = std::get_if<wire::ErrorReply>(&reply.body))
    throw Failure{DAQmxErrorDevCannotBeAccessed, "hil-bridge NI-DAQmx: emulator refused: " + e->message};
  auto* r = std::get_if<wire::DaqReply>(&reply.body);
  if (r == nullptr) throw Failure{DAQmxErrorDevCannotBeAccessed, "hil-bridge NI-DAQmx: unexpected reply from the emulator"};
  if (r->status != 0) throw Failure{r->status, r->message};
  return std::move(*r);
}

// --- names --------------------------------------------------------------------------------

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t");
  const auto e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const auto comma = s.find(',', start);
    const std::string part = trim(s.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (!part.empty()) out.push_back(part);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

struct Physical {
  std::string device, kind;  // kind: "ai", "ao", "ctr", "port0/line", "port0"
  int index = 0;
};

[[noreturn]] void bad_channel(const std::string& text, const std::string& device) {
  throw Failure{DAQmxErrorPhysicalChanDoesNotExist,
                fmt::format("Physical channel specified does not exist on this device.\nPhysical Channel Name: {}\n"
                            "Device: {}", text, device)};
}

/// "Dev1/ai0", "Dev1/ai0:3", lists separated by commas → one entry per channel.
std::vector<Physical> parse_physical(const char* text, const char* prefix, int count) {
  if (text == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "physical channel name is NULL"};
  std::vector<Physical> out;
  for (const std::string& item : split_list(text)) {
    const auto slash = item.find('/');
    const std::string device = item.substr(0, slash == std::string::npos ? item.size() : slash);
    board(device.front() == '/' ? device.substr(1) : device);
    if (slash == std::string::npos) bad_channel(item, device);
    const std::string rest = item.substr(slash + 1);
    const std::string p = prefix;
    if (rest.rfind(p, 0) != 0) bad_channel(item, device);
    const std::string numbers = rest.substr(p.size());
    int first = 0, last = 0;
    char tail = 0;
    if (std::sscanf(numbers.c_str(), "%d:%d%c", &first, &last, &tail) == 2) {
    } else if (std::sscanf(numbers.c_str(), "%d%c", &first, &tail) == 1) {
      last = first;
    } else {
      throw Failure{DAQmxErrorInvalidSyntaxForPhysicalChannelRange,
                    fmt::format("Syntax for a range of objects in the input string is invalid.\nPhysical Channel: {}", item)};
    }
    for (int i = std::min(first, last); i <= std::max(first, last); ++i) {
      if (i < 0 || i >= count) bad_channel(fmt::format("{}/{}{}", device, p, i), device);
      out.push_back({device, p, first <= last ? i : first - (i - std::min(first, last))});
    }
  }
  if (out.empty()) throw Failure{DAQmxErrorPhysicalChanDoesNotExist, "no physical channel given"};
  return out;
}

std::uint8_t parse_pfi(const char* terminal, const std::string& device) {
  if (terminal == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "terminal name is NULL"};
  std::string t = terminal;
  const std::string want = "/" + device + "/PFI";
  int n = -1;
  if (t.rfind(want, 0) == 0) n = std::atoi(t.c_str() + want.size());
  else if (t.rfind("PFI", 0) == 0) n = std::atoi(t.c_str() + 3);
  if (n < 0 || n > 15)
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("Requested value is not a supported value for this property.\nProperty: terminal\n"
                              "Requested Value: {}\nPossible Values: /{}/PFI0 ... /{}/PFI15", t, device, device)};
  return static_cast<std::uint8_t>(n);
}

// --- tasks --------------------------------------------------------------------------------

Task& task_of(TaskHandle h) {
  auto& tasks = lib().tasks;
  const auto it = tasks.find(reinterpret_cast<std::uintptr_t>(h));
  if (it == tasks.end())
    throw Failure{DAQmxErrorInvalidTask, "Task specified is invalid or does not exist (it may have been cleared)."};
  return it->second;
}

Channel& channel_of(Task& t, const char* name) {
  if (name == nullptr || *name == '\0') {
    if (t.channels.size() == 1) return t.channels[0];
    throw Failure{DAQmxErrorInvalidChannel, fmt::format("task \"{}\": name the channel (it has {})", t.name, t.channels.size())};
  }
  for (Channel& c : t.channels)
    if (c.name == name || c.physical == name) return c;
  throw Failure{DAQmxErrorInvalidChannel, fmt::format("Specified channel cannot be found in the task.\nChannel Name: {}\nTask Name: {}", name, t.name)};
}

void add_channel(Task& t, Channel c) {
  if (t.running) throw Failure{DAQmxErrorCannotSetPropertyWhenTaskRunning, fmt::format("task \"{}\" is running", t.name)};
  if (!t.channels.empty() && t.channels.front().type != c.type)
    throw Failure{DAQmxErrorMultiChanTypesInTask, fmt::format("Task cannot contain multiple channel types.\nChannel: {}\nTask Name: {}", c.physical, t.name)};
  if (!t.channels.empty() && t.channels.front().device != c.device)
    throw Failure{DAQmxErrorMultiDevsInTask, fmt::format("This emulated device does not support multidevice tasks.\nChannel: {}\nTask Name: {}", c.physical, t.name)};
  for (const Channel& o : t.channels)
    if (o.name == c.name) throw Failure{DAQmxErrorInvalidChannel, fmt::format("channel name \"{}\" is already in task \"{}\"", c.name, t.name)};
  t.channels.push_back(std::move(c));
}

std::string channel_name(const char* assigned, const std::string& physical, std::size_t i, std::size_t n) {
  if (assigned == nullptr || *assigned == '\0') return physical;
  const auto names = split_list(assigned);
  if (names.size() == n) return names[i];
  return n == 1 ? std::string(assigned) : fmt::format("{}{}", assigned, i);
}

wire::DaqChannelSpec spec_of(const Channel& c) {
  wire::DaqChannelSpec s;
  s.index = c.index;
  switch (c.type) {
    case ChanType::kAi: s.kind = 1; s.terminal = c.terminal; s.range = c.range; break;
    case ChanType::kAo: s.kind = 2; break;
    case ChanType::kCi: s.kind = 3; break;
    case ChanType::kDi:
    case ChanType::kDo: s.kind = 4; s.index = 0; break;
  }
  return s;
}

double decoding_factor(const Channel& c) {
  return c.decoding == DAQmx_Val_X1 ? 1.0 : c.decoding == DAQmx_Val_X2 ? 2.0 : c.decoding == DAQmx_Val_X4 ? 4.0 : 1.0;
}

/// Counts → channel units (devices.md §3.1 encoder scaling).
double scale_counter(const Channel& c, std::uint32_t raw) {
  if (c.ci == CiKind::kEdges) return static_cast<double>(raw);
  const double counts = static_cast<double>(static_cast<std::int32_t>(raw));
  if (c.units == DAQmx_Val_Ticks) return counts;
  const double k = decoding_factor(c);
  if (c.ci == CiKind::kAngular) {
    const double turns = counts / (k * c.pulses_per_rev);
    return c.initial + turns * (c.units == DAQmx_Val_Radians ? 2.0 * kPi : 360.0);
  }
  return c.initial + counts / k * c.dist_per_pulse;
}

/// Channel units → counts (the Z-index reload value).
std::uint32_t counts_of(const Channel& c, double value) {
  if (c.units == DAQmx_Val_Ticks) return static_cast<std::uint32_t>(static_cast<std::int32_t>(std::llround(value)));
  const double k = decoding_factor(c);
  double counts = 0;
  if (c.ci == CiKind::kAngular)
    counts = (value - c.initial) / (c.units == DAQmx_Val_Radians ? 2.0 * kPi : 360.0) * k * c.pulses_per_rev;
  else
    counts = (value - c.initial) / c.dist_per_pulse * k;
  return static_cast<std::uint32_t>(static_cast<std::int32_t>(std::llround(counts)));
}

void release_counters(Task& t) {
  for (const Channel& c : t.channels) {
    if (c.type != ChanType::kCi) continue;
    lib().counters_in_use.erase({c.device, c.index});
    try {
      wire::DaqRequest q;
      q.op = wire::DaqOp::kDisarmCounter;
      q.board = c.device;
      q.channels = {spec_of(c)};
      daq(q);
    } catch (const Failure&) {  // the emulator went away: nothing left to disarm
    }
  }
}

void stop(Task& t) {
  if (!t.running) return;
  if (t.acquisition != 0) {
    try {
      wire::DaqRequest q;
      q.op = wire::DaqOp::kStopClock;
      q.board = t.channels.front().device;
      q.id = t.acquisition;
      daq(q);
    } catch (const Failure&) {
    }
    t.acquisition = 0;
  }
  release_counters(t);
  t.running = false;
  t.implicit = false;
}

void start(Task& t, bool implicit) {
  if (t.running) return;
  if (t.channels.empty())
    throw Failure{DAQmxErrorCanNotPerformOpWhenNoChansInTask, fmt::format("Task \"{}\" contains no channels.", t.name)};
  const Channel& first = t.channels.front();
  const bool counter = first.type == ChanType::kCi;
  if (t.timed && counter && t.source.empty())
    throw Failure{DAQmxErrorExtSampClkSrcNotSpecified,
                  fmt::format("Counter input with sample clock timing needs an external sample clock source (for "
                              "example /{}/ai/SampleClock).\nTask Name: {}", first.device, t.name)};
  if (t.timed && first.type == ChanType::kAo && t.mode != DAQmx_Val_HWTimedSinglePoint)
    throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                  fmt::format("hil-bridge emulates AO as on-demand or hardware-timed single point only.\nTask Name: {}", t.name)};
  if (counter) {
    for (const Channel& c : t.channels)
      if (lib().counters_in_use.contains({c.device, c.index}))
        throw Failure{DAQmxErrorPALResourceReserved,
                      fmt::format("The specified resource is reserved: {} is in use by another task.\nTask Name: {}", c.physical, t.name)};
    for (const Channel& c : t.channels) {
      wire::DaqRequest q;
      q.op = wire::DaqOp::kArmCounter;
      q.board = c.device;
      q.channels = {spec_of(c)};
      wire::DaqCounterSetup& s = q.counter;
      s.a_pfi = c.pfi[0];
      s.b_pfi = c.pfi[1];
      s.z_pfi = c.pfi[2];
      if (c.ci == CiKind::kEdges) {
        s.mode = 6;
        s.direction = c.direction == DAQmx_Val_CountDown ? 1 : c.direction == DAQmx_Val_ExtControlled ? 2 : 0;
        s.falling = c.edge == DAQmx_Val_Falling ? 1 : 0;
        s.initial = c.initial_count;
      } else {
        s.mode = c.decoding == DAQmx_Val_X1 ? 1 : c.decoding == DAQmx_Val_X2 ? 2 : c.decoding == DAQmx_Val_X4 ? 4 : 5;
        s.z_enable = c.z_enable ? 1 : 0;
        s.z_phase = static_cast<std::uint8_t>(c.z_phase - DAQmx_Val_AHighBHigh);
        s.z_value = counts_of(c, c.z_value);
      }
      daq(q);
      lib().counters_in_use.insert({c.device, c.index});
    }
  }
  if (first.type == ChanType::kDo || first.type == ChanType::kDi) {
    std::uint32_t mask = 0;
    for (const Channel& c : t.channels)
      if (c.type == ChanType::kDo) mask |= ((1u << c.line_count) - 1u) << c.line_lo;
    if (first.type == ChanType::kDo) {
      wire::DaqRequest q;
      q.op = wire::DaqOp::kSetDio;
      q.board = first.device;
      q.channels = {{4, 0, 0, 0, mask}};
      daq(q);
    }
  }
  if (t.timed && t.mode != DAQmx_Val_HWTimedSinglePoint) {
    wire::DaqRequest q;
    q.op = wire::DaqOp::kStartClock;
    q.board = first.device;
    for (const Channel& c : t.channels) q.channels.push_back(spec_of(c));
    q.period_ns = static_cast<std::uint64_t>(std::llround(1e9 / t.rate));
    q.count = t.mode == DAQmx_Val_FiniteSamps ? t.samples : 0;
    q.buffer = t.mode == DAQmx_Val_FiniteSamps ? t.samples : std::max<uInt64>(t.samples, 1000);
    t.acquisition = daq(q).id;
  }
  clock_gettime(CLOCK_MONOTONIC, &t.t0);
  t.last_edge = 0;
  t.scans_read = 0;
  t.running = true;
  t.implicit = implicit;
  t.done = false;
}

/// One scan (a value per channel) read now: on-demand and hardware-timed single point.
std::vector<std::uint32_t> sample_now(Task& t) {
  wire::DaqRequest q;
  q.op = wire::DaqOp::kSample;
  q.board = t.channels.front().device;
  for (const Channel& c : t.channels) q.channels.push_back(spec_of(c));
  return daq(q).values;
}

/// Raw scans for a read of `n` samples per channel (−1 = auto), interleaved by scan.
std::vector<std::uint32_t> read_raw(Task& t, int32 n, double timeout, std::size_t& scans) {
  start(t, true);
  const std::size_t width = t.channels.size();
  if (!t.timed || t.mode == DAQmx_Val_HWTimedSinglePoint) {
    const int32 count = n < 0 ? 1 : n;
    std::vector<std::uint32_t> out;
    for (int32 i = 0; i < count; ++i) {
      const auto one = sample_now(t);
      out.insert(out.end(), one.begin(), one.end());
    }
    scans = static_cast<std::size_t>(count);
    return out;
  }
  std::uint64_t want = 0;
  if (n >= 0) want = static_cast<std::uint64_t>(n);
  else if (t.mode == DAQmx_Val_FiniteSamps) want = t.samples - t.scans_read;
  const bool all_available = n < 0 && t.mode == DAQmx_Val_ContSamps;
  if (t.mode == DAQmx_Val_FiniteSamps && t.scans_read + want > t.samples)
    throw Failure{DAQmxErrorSamplesWillNeverBeAvailable,
                  fmt::format("Requested samples will never be available: the finite task \"{}\" acquires {} per channel "
                              "and {} have been read.", t.name, t.samples, t.scans_read)};
  const std::int64_t deadline = timeout < 0 ? INT64_MAX : mono_ns() + static_cast<std::int64_t>(timeout * 1e9);
  std::vector<std::uint32_t> out;
  for (;;) {
    wire::DaqRequest q;
    q.op = wire::DaqOp::kFetch;
    q.board = t.channels.front().device;
    q.id = t.acquisition;
    q.count = all_available ? UINT32_MAX : want - out.size() / width;
    const wire::DaqReply r = daq(q);
    out.insert(out.end(), r.values.begin(), r.values.end());
    if (all_available || out.size() / width >= want) break;
    const std::int64_t now = mono_ns();
    if (now >= deadline) {
      t.scans_read += out.size() / width;
      throw Failure{DAQmxErrorSamplesNotYetAvailable,
                    fmt::format("Some or all of the samples requested have not yet been acquired (timeout {} s).\n"
                                "Samples requested per channel: {}, acquired and read: {}\nTask Name: {}",
                                timeout, want, out.size() / width, t.name)};
    }
    // Sleep until the missing scans are due, in steps of at most 10 ms.
    const double due_ns = static_cast<double>(want - out.size() / width) * 1e9 / t.rate;
    wait_until(std::min(deadline, now + std::clamp(static_cast<std::int64_t>(due_ns), std::int64_t{100'000},
                                                   std::int64_t{10'000'000})));
  }
  scans = out.size() / width;
  t.scans_read += scans;
  if (t.mode == DAQmx_Val_FiniteSamps && t.scans_read >= t.samples) {
    t.done = true;
    if (t.implicit) stop(t);
  }
  return out;
}

template <typename T, typename Convert>
void deliver(Task& t, const std::vector<std::uint32_t>& raw, std::size_t scans, bool group_by_channel, T* array,
             uInt32 size, int32* read, Convert convert) {
  const std::size_t width = t.channels.size();
  if (array == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "readArray is NULL"};
  if (static_cast<std::size_t>(size) < scans * width)
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("Buffer is too small to fit read data: {} samples for {} scans of {} channel(s).", size, scans, width)};
  for (std::size_t s = 0; s < scans; ++s)
    for (std::size_t c = 0; c < width; ++c) {
      const std::size_t at = group_by_channel ? c * scans + s : s * width + c;
      array[at] = convert(t.channels[c], raw[s * width + c]);
    }
  if (read != nullptr) *read = static_cast<int32>(scans);
}

void require_type(const Task& t, ChanType type, const char* what) {
  if (t.channels.empty())
    throw Failure{DAQmxErrorCanNotPerformOpWhenNoChansInTask, fmt::format("Task \"{}\" contains no channels.", t.name)};
  if (t.channels.front().type != type)
    throw Failure{DAQmxErrorInvalidPhysChanType, fmt::format("{} is not supported by the channels in task \"{}\"", what, t.name)};
}

double ai_volts(const Channel&, std::uint32_t raw, std::uint8_t range) {
  return static_cast<double>(static_cast<std::int32_t>(raw)) * 2.0 * kAiRangesV[range] / 65536.0;
}

/// Runs `body`, turning failures (and anything unexpected) into a status code; never throws.
template <typename F>
int32 guarded(const char* function, F&& body) noexcept {
  try {
    std::lock_guard lock(lib().mutex);
    const int32 status = body();
    return status;
  } catch (const Failure& f) {
    g_extended = fmt::format("{}\nStatus Code: {}\nFunction: {}", f.message, f.code, function);
    return f.code;
  } catch (const std::exception& e) {
    g_extended = fmt::format("hil-bridge NI-DAQmx internal error in {}: {}", function, e.what());
    return DAQmxErrorDevCannotBeAccessed;
  } catch (...) {
    g_extended = fmt::format("hil-bridge NI-DAQmx internal error in {}", function);
    return DAQmxErrorDevCannotBeAccessed;
  }
}

/// NI string-property convention: size 0 → bytes needed; too small → truncated + warning.
int32 put_string(const std::string& s, char* data, uInt32 size) {
  const auto needed = static_cast<int32>(s.size() + 1);
  if (size == 0 || data == nullptr) return needed;
  const std::size_t n = std::min<std::size_t>(s.size(), size - 1);
  std::memcpy(data, s.data(), n);
  data[n] = '\0';
  return n < s.size() ? DAQmxWarningCAPIStringTruncatedToFitBuffer : 0;
}

template <typename T>
T& out(T* p, const char* what) {
  if (p == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, fmt::format("{} is NULL", what)};
  return *p;
}

std::string list_of(const std::string& device, const char* kind, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += fmt::format("{}{}/{}{}", i ? ", " : "", device, kind, i);
  return s;
}

const char* describe(int32 code) {
  switch (code) {
    case 0: return "No error.";
    case DAQmxWarningCAPIStringTruncatedToFitBuffer: return "The string has been truncated to fit the buffer.";
    case DAQmxWarningWaitForNextSampClkDetectedMissedSampClk:
    case -209802: return "DAQmxWaitForNextSampleClock detected one or more missed sample clocks since the last call.";
    case DAQmxErrorInvalidAttributeValue: return "Requested value is not a supported value for this property.";
    case DAQmxErrorMinNotLessThanMax: return "Minimum is not less than maximum.";
    case DAQmxErrorInvalidSyntaxForPhysicalChannelRange: return "Syntax for a range of objects in the input string is invalid.";
    case DAQmxErrorInvalidChannel: return "Specified channel cannot be found in the task.";
    case DAQmxErrorInvalidTask: return "Task specified is invalid or does not exist.";
    case DAQmxErrorDuplicateTask: return "Task with the specified name already exists.";
    case DAQmxErrorIncorrectNumChannelsToWrite: return "Incorrect number of channels to write.";
    case DAQmxErrorPhysicalChanDoesNotExist: return "Physical channel specified does not exist on this device.";
    case DAQmxErrorInvalidDeviceID: return "Device identifier is invalid.";
    case DAQmxErrorNULLPtrForC_Api: return "NULL pointer was passed for a required parameter.";
    case DAQmxErrorSamplesWillNeverBeAvailable: return "Requested samples will never be available.";
    case DAQmxErrorSamplesNoLongerAvailable: return "Attempted to read samples that are no longer available.";
    case DAQmxErrorSamplesNotYetAvailable: return "Some or all of the samples requested have not yet been acquired.";
    case DAQmxErrorExtSampClkSrcNotSpecified: return "External sample clock source must be specified for this application.";
    case DAQmxErrorInvalidPhysChanType: return "Physical channel type is not valid for this operation.";
    case DAQmxErrorAttributeNotSupportedInTaskContext: return "Specified property is not supported by the device or is not applicable to the task.";
    case DAQmxErrorCannotReadWhenAutoStartFalseAndTaskNotRunningOrCommitted: return "Cannot read when auto start is false and the task is not running or committed.";
    case DAQmxErrorOperationTimedOut: return "The operation timed out.";
    case DAQmxErrorCannotPerformOpWhenTaskNotRunning: return "Cannot perform this operation when the task is not running.";
    case DAQmxErrorCanNotPerformOpWhenNoChansInTask: return "Cannot perform this operation because the task contains no channels.";
    case DAQmxErrorOneChanReadForMultiChanTask: return "A single-channel read was called on a task with more than one channel.";
    case DAQmxErrorWriteNumChansMismatch: return "The number of channels in the write does not match the task.";
    case DAQmxErrorCannotSetPropertyWhenTaskRunning: return "Specified property cannot be set while the task is running.";
    case DAQmxErrorMultiDevsInTask: return "The task contains channels from more than one device.";
    case DAQmxErrorMultiChanTypesInTask: return "Task cannot contain multiple channel types.";
    case DAQmxErrorDevCannotBeAccessed: return "Device cannot be accessed.";
    case DAQmxErrorPALResourceReserved: return "The specified resource is reserved.";
    default: return nullptr;
  }
}

}  // namespace

// Every entry point is declared extern "C" by NIDAQmx.h; definitions only add visibility.
#define HIL_EXPORT extern "C" __attribute__((visibility("default")))

HIL_EXPORT int32 DAQmxCreateTask(const char taskName[], TaskHandle* taskHandle) {
  return guarded("DAQmxCreateTask", [&] {
    TaskHandle& h = out(taskHandle, "taskHandle");
    Library& l = lib();
    std::string name = taskName == nullptr ? "" : taskName;
    if (name.empty()) name = fmt::format("_unnamedTask<{}>", l.next_handle - 0x1000);
    for (const auto& [k, t] : l.tasks)
      if (t.name == name) throw Failure{DAQmxErrorDuplicateTask, fmt::format("Task with the specified name already exists.\nTask Name: {}", name)};
    const std::uintptr_t id = l.next_handle++;
    l.tasks[id].name = name;
    h = reinterpret_cast<TaskHandle>(id);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxStartTask(TaskHandle h) {
  return guarded("DAQmxStartTask", [&] {
    Task& t = task_of(h);
    if (t.running) return 0;
    start(t, false);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxStopTask(TaskHandle h) {
  return guarded("DAQmxStopTask", [&] {
    stop(task_of(h));
    return 0;
  });
}

HIL_EXPORT int32 DAQmxClearTask(TaskHandle h) {
  return guarded("DAQmxClearTask", [&] {
    Task& t = task_of(h);
    stop(t);
    lib().tasks.erase(reinterpret_cast<std::uintptr_t>(h));
    return 0;
  });
}

HIL_EXPORT int32 DAQmxTaskControl(TaskHandle h, int32 action) {
  return guarded("DAQmxTaskControl", [&] {
    Task& t = task_of(h);
    switch (action) {
      case DAQmx_Val_Task_Start: start(t, false); return 0;
      case DAQmx_Val_Task_Stop:
      case DAQmx_Val_Task_Abort:
      case DAQmx_Val_Task_Unreserve: stop(t); return 0;
      case DAQmx_Val_Task_Verify:
      case DAQmx_Val_Task_Commit:
      case DAQmx_Val_Task_Reserve:
        if (t.channels.empty())
          throw Failure{DAQmxErrorCanNotPerformOpWhenNoChansInTask, fmt::format("Task \"{}\" contains no channels.", t.name)};
        return 0;
      default:
        throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("DAQmxTaskControl: unknown action {}", action)};
    }
  });
}

HIL_EXPORT int32 DAQmxIsTaskDone(TaskHandle h, bool32* isTaskDone) {
  return guarded("DAQmxIsTaskDone", [&] {
    Task& t = task_of(h);
    bool32& d = out(isTaskDone, "isTaskDone");
    if (t.running && t.timed && t.mode == DAQmx_Val_FiniteSamps && !t.done) {
      const double elapsed = static_cast<double>(mono_ns() - ns_of(t.t0)) * 1e-9;
      if (elapsed * t.rate >= static_cast<double>(t.samples)) t.done = true;
    }
    d = (!t.running || t.done) ? 1 : 0;
    return 0;
  });
}

HIL_EXPORT int32 DAQmxWaitUntilTaskDone(TaskHandle h, float64 timeToWait) {
  return guarded("DAQmxWaitUntilTaskDone", [&] {
    Task& t = task_of(h);
    if (!t.running || !t.timed || t.mode != DAQmx_Val_FiniteSamps) return 0;
    const std::int64_t end = ns_of(t.t0) + static_cast<std::int64_t>(std::ceil(static_cast<double>(t.samples) / t.rate * 1e9));
    if (timeToWait >= 0 && mono_ns() + static_cast<std::int64_t>(timeToWait * 1e9) < end) {
      wait_until(mono_ns() + static_cast<std::int64_t>(timeToWait * 1e9));
      throw Failure{DAQmxErrorOperationTimedOut, fmt::format("Wait Until Done did not indicate that the task was done within the specified timeout.\nTask Name: {}", t.name)};
    }
    wait_until(end);
    t.done = true;
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCreateAIVoltageChan(TaskHandle h, const char physicalChannel[], const char nameToAssignToChannel[],
                                          int32 terminalConfig, float64 minVal, float64 maxVal, int32 units,
                                          const char[]) {
  return guarded("DAQmxCreateAIVoltageChan", [&] {
    Task& t = task_of(h);
    if (units != DAQmx_Val_Volts)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("units {}: only DAQmx_Val_Volts is emulated", units)};
    if (!(minVal < maxVal))
      throw Failure{DAQmxErrorMinNotLessThanMax, fmt::format("Minimum is not less than maximum.\nMinimum: {}\nMaximum: {}\nChannel: {}", minVal, maxVal, physicalChannel ? physicalChannel : "")};
    std::uint8_t terminal = 0;
    switch (terminalConfig) {
      case DAQmx_Val_Cfg_Default:
      case DAQmx_Val_RSE: terminal = 0; break;
      case DAQmx_Val_NRSE: terminal = 1; break;
      case DAQmx_Val_Diff: terminal = 2; break;
      default: throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("terminal configuration {} is not supported by the PCI-6221 (RSE, NRSE, Diff)", terminalConfig)};
    }
    const auto phys = parse_physical(physicalChannel, "ai", terminal == 2 ? 8 : 16);
    const double need = std::max(std::abs(minVal), std::abs(maxVal));
    int range = -1;
    for (int r = 3; r >= 0; --r)
      if (need <= kAiRangesV[r] + 1e-12) { range = r; break; }
    if (range < 0)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("Requested value is not a supported value for this property.\nProperty: AI.Max/AI.Min\n"
                                "Requested Value: {} .. {} V\nYou can select: -10 .. 10 V, -5 .. 5 V, -1 .. 1 V, -0.2 .. 0.2 V\n"
                                "Channel Name: {}", minVal, maxVal, physicalChannel)};
    std::vector<Channel> made;
    for (std::size_t i = 0; i < phys.size(); ++i) {
      Channel c;
      c.type = ChanType::kAi;
      c.device = phys[i].device;
      c.index = static_cast<std::uint8_t>(phys[i].index);
      c.physical = fmt::format("{}/ai{}", c.device, c.index);
      c.name = channel_name(nameToAssignToChannel, c.physical, i, phys.size());
      c.terminal = terminal;
      c.terminal_config = terminalConfig == DAQmx_Val_Cfg_Default ? DAQmx_Val_RSE : terminalConfig;
      c.range = static_cast<std::uint8_t>(range);
      c.min = minVal;
      c.max = maxVal;
      add_channel(t, c);
    }
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCreateAOVoltageChan(TaskHandle h, const char physicalChannel[], const char nameToAssignToChannel[],
                                          float64 minVal, float64 maxVal, int32 units, const char[]) {
  return guarded("DAQmxCreateAOVoltageChan", [&] {
    Task& t = task_of(h);
    if (units != DAQmx_Val_Volts)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("units {}: only DAQmx_Val_Volts is emulated", units)};
    if (!(minVal < maxVal))
      throw Failure{DAQmxErrorMinNotLessThanMax, fmt::format("Minimum is not less than maximum.\nMinimum: {}\nMaximum: {}", minVal, maxVal)};
    const auto phys = parse_physical(physicalChannel, "ao", 2);
    if (minVal < -10.0 - 1e-12 || maxVal > 10.0 + 1e-12)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("Requested value is not a supported value for this property.\nProperty: AO.Max/AO.Min\n"
                                "Requested Value: {} .. {} V\nYou can select: -10 .. 10 V\nChannel Name: {}", minVal, maxVal, physicalChannel)};
    for (std::size_t i = 0; i < phys.size(); ++i) {
      Channel c;
      c.type = ChanType::kAo;
      c.device = phys[i].device;
      c.index = static_cast<std::uint8_t>(phys[i].index);
      c.physical = fmt::format("{}/ao{}", c.device, c.index);
      c.name = channel_name(nameToAssignToChannel, c.physical, i, phys.size());
      c.min = minVal;
      c.max = maxVal;
      add_channel(t, c);
    }
    return 0;
  });
}

namespace {
Channel counter_channel(const char* counter, const char* name) {
  const auto phys = parse_physical(counter, "ctr", 2);
  if (phys.size() != 1) throw Failure{DAQmxErrorInvalidAttributeValue, "a counter channel names one counter"};
  Channel c;
  c.type = ChanType::kCi;
  c.device = phys[0].device;
  c.index = static_cast<std::uint8_t>(phys[0].index);
  c.physical = fmt::format("{}/ctr{}", c.device, c.index);
  c.name = channel_name(name, c.physical, 0, 1);
  std::copy(std::begin(kDefaultPfi[c.index]), std::end(kDefaultPfi[c.index]), c.pfi);
  return c;
}
void check_encoder(const Channel& c, int32 decoding, int32 z_phase) {
  if (decoding != DAQmx_Val_X1 && decoding != DAQmx_Val_X2 && decoding != DAQmx_Val_X4 && decoding != DAQmx_Val_TwoPulseCounting)
    throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("decoding type {} is not X1, X2, X4 or two-pulse\nChannel Name: {}", decoding, c.physical)};
  if (z_phase < DAQmx_Val_AHighBHigh || z_phase > DAQmx_Val_ALowBLow)
    throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("Z index phase {} is not one of AHighBHigh .. ALowBLow\nChannel Name: {}", z_phase, c.physical)};
}
}  // namespace

HIL_EXPORT int32 DAQmxCreateCIAngEncoderChan(TaskHandle h, const char counter[], const char nameToAssignToChannel[],
                                             int32 decodingType, bool32 ZidxEnable, float64 ZidxVal, int32 ZidxPhase,
                                             int32 units, uInt32 pulsesPerRev, float64 initialAngle, const char[]) {
  return guarded("DAQmxCreateCIAngEncoderChan", [&] {
    Task& t = task_of(h);
    Channel c = counter_channel(counter, nameToAssignToChannel);
    check_encoder(c, decodingType, ZidxPhase);
    if (units != DAQmx_Val_Degrees && units != DAQmx_Val_Radians && units != DAQmx_Val_Ticks)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("units {} are not Degrees, Radians or Ticks\nChannel Name: {}", units, c.physical)};
    if (pulsesPerRev == 0) throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("pulsesPerRev must be > 0\nChannel Name: {}", c.physical)};
    c.ci = CiKind::kAngular;
    c.decoding = decodingType;
    c.z_enable = ZidxEnable != 0;
    c.z_value = ZidxVal;
    c.z_phase = ZidxPhase;
    c.units = units;
    c.pulses_per_rev = pulsesPerRev;
    c.initial = initialAngle;
    add_channel(t, c);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCreateCILinEncoderChan(TaskHandle h, const char counter[], const char nameToAssignToChannel[],
                                             int32 decodingType, bool32 ZidxEnable, float64 ZidxVal, int32 ZidxPhase,
                                             int32 units, float64 distPerPulse, float64 initialPos, const char[]) {
  return guarded("DAQmxCreateCILinEncoderChan", [&] {
    Task& t = task_of(h);
    Channel c = counter_channel(counter, nameToAssignToChannel);
    check_encoder(c, decodingType, ZidxPhase);
    if (units != DAQmx_Val_Meters && units != DAQmx_Val_Inches && units != DAQmx_Val_Ticks)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("units {} are not Meters, Inches or Ticks\nChannel Name: {}", units, c.physical)};
    if (!(distPerPulse > 0)) throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("distPerPulse must be > 0\nChannel Name: {}", c.physical)};
    c.ci = CiKind::kLinear;
    c.decoding = decodingType;
    c.z_enable = ZidxEnable != 0;
    c.z_value = ZidxVal;
    c.z_phase = ZidxPhase;
    c.units = units;
    c.dist_per_pulse = distPerPulse;
    c.initial = initialPos;
    add_channel(t, c);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCreateCICountEdgesChan(TaskHandle h, const char counter[], const char nameToAssignToChannel[],
                                             int32 edge, uInt32 initialCount, int32 countDirection) {
  return guarded("DAQmxCreateCICountEdgesChan", [&] {
    Task& t = task_of(h);
    Channel c = counter_channel(counter, nameToAssignToChannel);
    if (edge != DAQmx_Val_Rising && edge != DAQmx_Val_Falling)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("edge {} is not Rising or Falling\nChannel Name: {}", edge, c.physical)};
    if (countDirection != DAQmx_Val_CountUp && countDirection != DAQmx_Val_CountDown && countDirection != DAQmx_Val_ExtControlled)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("count direction {} is not CountUp, CountDown or ExtControlled\nChannel Name: {}", countDirection, c.physical)};
    c.ci = CiKind::kEdges;
    c.edge = edge;
    c.initial_count = initialCount;
    c.direction = countDirection;
    c.units = DAQmx_Val_Ticks;
    add_channel(t, c);
    return 0;
  });
}

namespace {
int32 create_digital(TaskHandle h, const char lines[], const char name[], ChanType type) {
  Task& t = task_of(h);
  if (lines == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "lines is NULL"};
  const std::string text = lines;
  // "Dev1/port0" (all 8 lines as one channel) or "Dev1/port0/line0:7".
  const auto slash = text.find('/');
  const std::string device = text.substr(0, slash);
  board(device);
  Channel c;
  c.type = type;
  c.device = device;
  c.physical = text;
  if (text != device + "/port0") {
    const auto lines_of = parse_physical(text.c_str(), "port0/line", 8);
    int lo = 8, hi = -1;
    for (const Physical& p : lines_of) {
      lo = std::min(lo, p.index);
      hi = std::max(hi, p.index);
    }
    if (static_cast<std::size_t>(hi - lo + 1) != lines_of.size())
      throw Failure{DAQmxErrorInvalidSyntaxForPhysicalChannelRange, fmt::format("lines \"{}\" must be one contiguous range", text)};
    c.line_lo = static_cast<std::uint8_t>(lo);
    c.line_count = static_cast<std::uint8_t>(hi - lo + 1);
  }
  c.name = channel_name(name, c.physical, 0, 1);
  add_channel(t, c);
  return 0;
}
}  // namespace

HIL_EXPORT int32 DAQmxCreateDIChan(TaskHandle h, const char lines[], const char nameToAssignToLines[], int32) {
  return guarded("DAQmxCreateDIChan", [&] { return create_digital(h, lines, nameToAssignToLines, ChanType::kDi); });
}
HIL_EXPORT int32 DAQmxCreateDOChan(TaskHandle h, const char lines[], const char nameToAssignToLines[], int32) {
  return guarded("DAQmxCreateDOChan", [&] { return create_digital(h, lines, nameToAssignToLines, ChanType::kDo); });
}

HIL_EXPORT int32 DAQmxCfgSampClkTiming(TaskHandle h, const char source[], float64 rate, int32 activeEdge,
                                       int32 sampleMode, uInt64 sampsPerChanToAcquire) {
  return guarded("DAQmxCfgSampClkTiming", [&] {
    Task& t = task_of(h);
    if (t.running) throw Failure{DAQmxErrorCannotSetPropertyWhenTaskRunning, fmt::format("Task \"{}\" is running.", t.name)};
    if (sampleMode != DAQmx_Val_FiniteSamps && sampleMode != DAQmx_Val_ContSamps && sampleMode != DAQmx_Val_HWTimedSinglePoint)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("sample mode {} is not FiniteSamps, ContSamps or HWTimedSinglePoint", sampleMode)};
    if (activeEdge != DAQmx_Val_Rising && activeEdge != DAQmx_Val_Falling)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("active edge {} is not Rising or Falling", activeEdge)};
    if (!(rate > 0) || rate > 250'000)
      throw Failure{DAQmxErrorInvalidAttributeValue, fmt::format("Requested value is not a supported value for this property.\nProperty: SampClk.Rate\nRequested Value: {}\nYou can select: up to 250000 S/s (PCI-6221 AI aggregate)\nTask Name: {}", rate, t.name)};
    if (sampleMode == DAQmx_Val_FiniteSamps && sampsPerChanToAcquire == 0)
      throw Failure{DAQmxErrorInvalidAttributeValue, "a finite acquisition needs sampsPerChanToAcquire > 0"};
    t.timed = true;
    t.mode = sampleMode;
    t.rate = rate;
    t.source = source == nullptr ? "" : source;
    t.samples = sampsPerChanToAcquire;
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCfgImplicitTiming(TaskHandle h, int32 sampleMode, uInt64 sampsPerChanToAcquire) {
  return guarded("DAQmxCfgImplicitTiming", [&] {
    Task& t = task_of(h);
    (void)sampleMode;
    (void)sampsPerChanToAcquire;
    throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                  fmt::format("Implicit timing (counter output / buffered period measurement) is not emulated.\nTask Name: {}", t.name)};
    return 0;
  });
}

HIL_EXPORT int32 DAQmxWaitForNextSampleClock(TaskHandle h, float64 timeout, bool32* isLate) {
  return guarded("DAQmxWaitForNextSampleClock", [&] {
    Task& t = task_of(h);
    bool32& late = out(isLate, "isLate");
    if (!t.timed || t.mode != DAQmx_Val_HWTimedSinglePoint)
      throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                    fmt::format("DAQmxWaitForNextSampleClock needs hardware-timed single-point timing.\nTask Name: {}", t.name)};
    start(t, true);
    const double period = 1e9 / t.rate;
    const std::int64_t t0 = ns_of(t.t0), now = mono_ns();
    const auto current = static_cast<std::int64_t>(std::floor(static_cast<double>(now - t0) / period));
    if (current > t.last_edge) {
      // The next edge passed before this call: the loop missed one or more clocks.
      late = 1;
      t.last_edge = current;
      return 0;
    }
    const std::int64_t edge = t0 + static_cast<std::int64_t>(std::llround(static_cast<double>(t.last_edge + 1) * period));
    if (timeout >= 0 && edge - now > static_cast<std::int64_t>(timeout * 1e9)) {
      wait_until(now + static_cast<std::int64_t>(timeout * 1e9));
      throw Failure{DAQmxErrorOperationTimedOut, fmt::format("Wait for the next sample clock timed out after {} s.\nTask Name: {}", timeout, t.name)};
    }
    wait_until(edge);
    t.last_edge += 1;
    late = 0;
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadAnalogF64(TaskHandle h, int32 numSampsPerChan, float64 timeout, bool32 fillMode,
                                    float64 readArray[], uInt32 arraySizeInSamps, int32* sampsPerChanRead, bool32*) {
  return guarded("DAQmxReadAnalogF64", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kAi, "DAQmxReadAnalogF64");
    if (sampsPerChanRead != nullptr) *sampsPerChanRead = 0;
    std::size_t scans = 0;
    const auto raw = read_raw(t, numSampsPerChan, timeout, scans);
    deliver(t, raw, scans, fillMode == DAQmx_Val_GroupByChannel, readArray, arraySizeInSamps, sampsPerChanRead,
            [](const Channel& c, std::uint32_t v) { return ai_volts(c, v, c.range); });
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadAnalogScalarF64(TaskHandle h, float64 timeout, float64* value, bool32*) {
  return guarded("DAQmxReadAnalogScalarF64", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kAi, "DAQmxReadAnalogScalarF64");
    double& v = out(value, "value");
    if (t.channels.size() != 1)
      throw Failure{DAQmxErrorOneChanReadForMultiChanTask, fmt::format("Task \"{}\" has {} channels.", t.name, t.channels.size())};
    std::size_t scans = 0;
    const auto raw = read_raw(t, 1, timeout, scans);
    v = ai_volts(t.channels[0], raw.at(0), t.channels[0].range);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadCounterF64(TaskHandle h, int32 numSampsPerChan, float64 timeout, float64 readArray[],
                                     uInt32 arraySizeInSamps, int32* sampsPerChanRead, bool32*) {
  return guarded("DAQmxReadCounterF64", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kCi, "DAQmxReadCounterF64");
    if (sampsPerChanRead != nullptr) *sampsPerChanRead = 0;
    std::size_t scans = 0;
    const auto raw = read_raw(t, numSampsPerChan, timeout, scans);
    deliver(t, raw, scans, true, readArray, arraySizeInSamps, sampsPerChanRead, scale_counter);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadCounterScalarF64(TaskHandle h, float64 timeout, float64* value, bool32*) {
  return guarded("DAQmxReadCounterScalarF64", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kCi, "DAQmxReadCounterScalarF64");
    double& v = out(value, "value");
    if (t.channels.size() != 1)
      throw Failure{DAQmxErrorOneChanReadForMultiChanTask, fmt::format("Task \"{}\" has {} channels.", t.name, t.channels.size())};
    std::size_t scans = 0;
    const auto raw = read_raw(t, 1, timeout, scans);
    v = scale_counter(t.channels[0], raw.at(0));
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadCounterU32(TaskHandle h, int32 numSampsPerChan, float64 timeout, uInt32 readArray[],
                                     uInt32 arraySizeInSamps, int32* sampsPerChanRead, bool32*) {
  return guarded("DAQmxReadCounterU32", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kCi, "DAQmxReadCounterU32");
    if (sampsPerChanRead != nullptr) *sampsPerChanRead = 0;
    std::size_t scans = 0;
    const auto raw = read_raw(t, numSampsPerChan, timeout, scans);
    deliver(t, raw, scans, true, readArray, arraySizeInSamps, sampsPerChanRead,
            [](const Channel&, std::uint32_t v) { return v; });
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadCounterScalarU32(TaskHandle h, float64 timeout, uInt32* value, bool32*) {
  return guarded("DAQmxReadCounterScalarU32", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kCi, "DAQmxReadCounterScalarU32");
    uInt32& v = out(value, "value");
    if (t.channels.size() != 1)
      throw Failure{DAQmxErrorOneChanReadForMultiChanTask, fmt::format("Task \"{}\" has {} channels.", t.name, t.channels.size())};
    std::size_t scans = 0;
    v = read_raw(t, 1, timeout, scans).at(0);
    return 0;
  });
}

namespace {
std::uint32_t digital_value(const Channel& c, std::uint32_t port) {
  return (port >> c.line_lo) & ((1u << c.line_count) - 1u);
}
}  // namespace

HIL_EXPORT int32 DAQmxReadDigitalU32(TaskHandle h, int32 numSampsPerChan, float64 timeout, bool32 fillMode,
                                     uInt32 readArray[], uInt32 arraySizeInSamps, int32* sampsPerChanRead, bool32*) {
  return guarded("DAQmxReadDigitalU32", [&] {
    Task& t = task_of(h);
    if (t.channels.empty() || (t.channels[0].type != ChanType::kDi && t.channels[0].type != ChanType::kDo))
      throw Failure{DAQmxErrorInvalidPhysChanType, fmt::format("Task \"{}\" has no digital channels.", t.name)};
    std::size_t scans = 0;
    const auto raw = read_raw(t, numSampsPerChan, timeout, scans);
    deliver(t, raw, scans, fillMode == DAQmx_Val_GroupByChannel, readArray, arraySizeInSamps, sampsPerChanRead, digital_value);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadDigitalScalarU32(TaskHandle h, float64 timeout, uInt32* value, bool32* reserved) {
  int32 read = 0;
  uInt32 v = 0;
  const int32 st = DAQmxReadDigitalU32(h, 1, timeout, DAQmx_Val_GroupByChannel, &v, 1, &read, reserved);
  if (st >= 0 && value != nullptr) *value = v;
  return st;
}

namespace {
void write_outputs(Task& t, const std::vector<wire::DaqChannelSpec>& specs, bool autoStart) {
  if (!t.running) {
    if (!autoStart)
      throw Failure{DAQmxErrorCannotPerformOpWhenTaskNotRunning,
                    fmt::format("The task \"{}\" is not running and autoStart is false.", t.name)};
    start(t, true);
  }
  wire::DaqRequest q;
  q.op = wire::DaqOp::kWrite;
  q.board = t.channels.front().device;
  q.channels = specs;
  daq(q);
}
}  // namespace

HIL_EXPORT int32 DAQmxWriteAnalogF64(TaskHandle h, int32 numSampsPerChan, bool32 autoStart, float64, bool32 dataLayout,
                                     const float64 writeArray[], int32* sampsPerChanWritten, bool32*) {
  return guarded("DAQmxWriteAnalogF64", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kAo, "DAQmxWriteAnalogF64");
    if (writeArray == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "writeArray is NULL"};
    if (numSampsPerChan < 1) throw Failure{DAQmxErrorInvalidAttributeValue, "numSampsPerChan must be >= 1"};
    if (sampsPerChanWritten != nullptr) *sampsPerChanWritten = 0;
    const std::size_t width = t.channels.size(), n = static_cast<std::size_t>(numSampsPerChan);
    // On-demand and single-point tasks update the outputs once per sample, in order.
    for (std::size_t s = 0; s < n; ++s) {
      std::vector<wire::DaqChannelSpec> specs;
      for (std::size_t c = 0; c < width; ++c) {
        const double v = writeArray[dataLayout == DAQmx_Val_GroupByChannel ? c * n + s : s * width + c];
        const Channel& ch = t.channels[c];
        if (!(v >= ch.min - 1e-9 && v <= ch.max + 1e-9))
          throw Failure{DAQmxErrorInvalidAttributeValue,
                        fmt::format("Requested value is outside the channel's range.\nValue: {}\nRange: {} .. {} V\nChannel Name: {}", v, ch.min, ch.max, ch.name)};
        wire::DaqChannelSpec sp = spec_of(ch);
        const double code = std::clamp(std::round(v / (20.0 / 65536.0)), -32768.0, 32767.0);
        sp.value = static_cast<std::uint32_t>(static_cast<std::int32_t>(code));
        specs.push_back(sp);
      }
      write_outputs(t, specs, autoStart != 0);
      if (sampsPerChanWritten != nullptr) *sampsPerChanWritten = static_cast<int32>(s + 1);
    }
    return 0;
  });
}

HIL_EXPORT int32 DAQmxWriteAnalogScalarF64(TaskHandle h, bool32 autoStart, float64 timeout, float64 value, bool32* reserved) {
  {
    std::lock_guard lock(lib().mutex);
    const auto it = lib().tasks.find(reinterpret_cast<std::uintptr_t>(h));
    if (it != lib().tasks.end() && it->second.channels.size() > 1) {
      g_extended = fmt::format("A single-channel write was called on task \"{}\" with {} channels.", it->second.name, it->second.channels.size());
      return DAQmxErrorWriteNumChansMismatch;
    }
  }
  return DAQmxWriteAnalogF64(h, 1, autoStart, timeout, DAQmx_Val_GroupByChannel, &value, nullptr, reserved);
}

HIL_EXPORT int32 DAQmxWriteDigitalU32(TaskHandle h, int32 numSampsPerChan, bool32 autoStart, float64, bool32 dataLayout,
                                      const uInt32 writeArray[], int32* sampsPerChanWritten, bool32*) {
  return guarded("DAQmxWriteDigitalU32", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kDo, "DAQmxWriteDigitalU32");
    if (writeArray == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "writeArray is NULL"};
    const std::size_t width = t.channels.size(), n = static_cast<std::size_t>(std::max(numSampsPerChan, 1));
    for (std::size_t s = 0; s < n; ++s) {
      std::uint32_t port = 0;
      for (std::size_t c = 0; c < width; ++c) {
        const std::uint32_t v = writeArray[dataLayout == DAQmx_Val_GroupByChannel ? c * n + s : s * width + c];
        const Channel& ch = t.channels[c];
        port |= (v & ((1u << ch.line_count) - 1u)) << ch.line_lo;
      }
      write_outputs(t, {{4, 0, 0, 0, port}}, autoStart != 0);
      if (sampsPerChanWritten != nullptr) *sampsPerChanWritten = static_cast<int32>(s + 1);
    }
    return 0;
  });
}

HIL_EXPORT int32 DAQmxWriteDigitalScalarU32(TaskHandle h, bool32 autoStart, float64 timeout, uInt32 value, bool32* reserved) {
  return DAQmxWriteDigitalU32(h, 1, autoStart, timeout, DAQmx_Val_GroupByChannel, &value, nullptr, reserved);
}

HIL_EXPORT int32 DAQmxGetErrorString(int32 errorCode, char errorString[], uInt32 bufferSize) {
  const char* d = describe(errorCode);
  const std::string text = d != nullptr ? d : fmt::format("Unknown status code {} (not emulated by hil-bridge).", errorCode);
  return put_string(text, errorString, bufferSize);
}

HIL_EXPORT int32 DAQmxGetExtendedErrorInfo(char errorString[], uInt32 bufferSize) {
  return put_string(g_extended, errorString, bufferSize);
}

HIL_EXPORT int32 DAQmxResetDevice(const char deviceName[]) {
  return guarded("DAQmxResetDevice", [&] {
    if (deviceName == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "deviceName is NULL"};
    board(deviceName);
    for (auto& [id, t] : lib().tasks)
      if (!t.channels.empty() && t.channels.front().device == deviceName) {
        stop(t);
      }
    wire::DaqRequest q;
    q.op = wire::DaqOp::kReset;
    q.board = deviceName;
    daq(q);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxGetSysDevNames(char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetSysDevNames", [&] {
    std::string s;
    for (const auto& b : boards()) s += (s.empty() ? "" : ", ") + b.name;
    return put_string(s, data, bufferSize);
  });
}

// The emulated driver reports itself as NI-DAQmx 25.5.0 (the version devices.md §3.6 lists).
HIL_EXPORT int32 DAQmxGetSysNIDAQMajorVersion(uInt32* data) {
  return guarded("DAQmxGetSysNIDAQMajorVersion", [&] { out(data, "data") = 25; return 0; });
}
HIL_EXPORT int32 DAQmxGetSysNIDAQMinorVersion(uInt32* data) {
  return guarded("DAQmxGetSysNIDAQMinorVersion", [&] { out(data, "data") = 5; return 0; });
}
HIL_EXPORT int32 DAQmxGetSysNIDAQUpdateVersion(uInt32* data) {
  return guarded("DAQmxGetSysNIDAQUpdateVersion", [&] { out(data, "data") = 0; return 0; });
}

namespace {
const wire::BoardInfo& device_arg(const char* device) {
  if (device == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "device is NULL"};
  return board(device);
}
}  // namespace

HIL_EXPORT int32 DAQmxGetDevProductType(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevProductType", [&] { return put_string(device_arg(device).product_type, data, bufferSize); });
}
HIL_EXPORT int32 DAQmxGetDevProductCategory(const char device[], int32* data) {
  return guarded("DAQmxGetDevProductCategory", [&] {
    device_arg(device);
    out(data, "data") = DAQmx_Val_MSeriesDAQ;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetDevProductNum(const char device[], uInt32* data) {
  return guarded("DAQmxGetDevProductNum", [&] {
    device_arg(device);
    out(data, "data") = 0x70AF;  // PCI device ID of the PCI-6221 (devices.md §3.1)
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetDevSerialNum(const char device[], uInt32* data) {
  return guarded("DAQmxGetDevSerialNum", [&] { out(data, "data") = device_arg(device).serial_number; return 0; });
}
HIL_EXPORT int32 DAQmxGetDevAIPhysicalChans(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevAIPhysicalChans", [&] { return put_string(list_of(device_arg(device).name, "ai", 16), data, bufferSize); });
}
HIL_EXPORT int32 DAQmxGetDevAOPhysicalChans(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevAOPhysicalChans", [&] { return put_string(list_of(device_arg(device).name, "ao", 2), data, bufferSize); });
}
HIL_EXPORT int32 DAQmxGetDevCIPhysicalChans(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevCIPhysicalChans", [&] { return put_string(list_of(device_arg(device).name, "ctr", 2), data, bufferSize); });
}
HIL_EXPORT int32 DAQmxGetDevDILines(const char device[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetDevDILines", [&] { return put_string(list_of(device_arg(device).name, "port0/line", 8), data, bufferSize); });
}

HIL_EXPORT int32 DAQmxGetTaskName(TaskHandle h, char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetTaskName", [&] { return put_string(task_of(h).name, data, bufferSize); });
}
HIL_EXPORT int32 DAQmxGetTaskNumChans(TaskHandle h, uInt32* data) {
  return guarded("DAQmxGetTaskNumChans", [&] { out(data, "data") = static_cast<uInt32>(task_of(h).channels.size()); return 0; });
}
HIL_EXPORT int32 DAQmxGetTaskChannels(TaskHandle h, char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetTaskChannels", [&] {
    std::string s;
    for (const Channel& c : task_of(h).channels) s += (s.empty() ? "" : ", ") + c.name;
    return put_string(s, data, bufferSize);
  });
}
HIL_EXPORT int32 DAQmxGetTaskNumDevices(TaskHandle h, uInt32* data) {
  return guarded("DAQmxGetTaskNumDevices", [&] { out(data, "data") = task_of(h).channels.empty() ? 0u : 1u; return 0; });
}
HIL_EXPORT int32 DAQmxGetTaskDevices(TaskHandle h, char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetTaskDevices", [&] {
    const Task& t = task_of(h);
    return put_string(t.channels.empty() ? "" : t.channels.front().device, data, bufferSize);
  });
}

HIL_EXPORT int32 DAQmxGetChanType(TaskHandle h, const char channel[], int32* data) {
  return guarded("DAQmxGetChanType", [&] {
    const Channel& c = channel_of(task_of(h), channel);
    static constexpr int32 kTypes[] = {DAQmx_Val_AI, DAQmx_Val_AO, DAQmx_Val_CI, DAQmx_Val_DI, DAQmx_Val_DO};
    out(data, "data") = kTypes[static_cast<int>(c.type)];
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetPhysicalChanName(TaskHandle h, const char channel[], char* data, uInt32 bufferSize) {
  return guarded("DAQmxGetPhysicalChanName", [&] { return put_string(channel_of(task_of(h), channel).physical, data, bufferSize); });
}

namespace {
template <typename T, typename Get>
int32 channel_property(const char* fn, TaskHandle h, const char* channel, T* data, ChanType type, Get get) {
  return guarded(fn, [&] {
    const Channel& c = channel_of(task_of(h), channel);
    if (c.type != type)
      throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext, fmt::format("{} does not apply to channel {}", fn, c.name)};
    out(data, "data") = get(c);
    return 0;
  });
}
}  // namespace

HIL_EXPORT int32 DAQmxGetAIMax(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAIMax", h, channel, data, ChanType::kAi, [](const Channel& c) { return c.max; });
}
HIL_EXPORT int32 DAQmxGetAIMin(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAIMin", h, channel, data, ChanType::kAi, [](const Channel& c) { return c.min; });
}
HIL_EXPORT int32 DAQmxGetAIRngHigh(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAIRngHigh", h, channel, data, ChanType::kAi, [](const Channel& c) { return kAiRangesV[c.range]; });
}
HIL_EXPORT int32 DAQmxGetAIRngLow(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAIRngLow", h, channel, data, ChanType::kAi, [](const Channel& c) { return -kAiRangesV[c.range]; });
}
HIL_EXPORT int32 DAQmxGetAITermCfg(TaskHandle h, const char channel[], int32* data) {
  return channel_property("DAQmxGetAITermCfg", h, channel, data, ChanType::kAi, [](const Channel& c) { return c.terminal_config; });
}
HIL_EXPORT int32 DAQmxGetAOMax(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAOMax", h, channel, data, ChanType::kAo, [](const Channel& c) { return c.max; });
}
HIL_EXPORT int32 DAQmxGetAOMin(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetAOMin", h, channel, data, ChanType::kAo, [](const Channel& c) { return c.min; });
}
HIL_EXPORT int32 DAQmxGetCIEncoderDecodingType(TaskHandle h, const char channel[], int32* data) {
  return channel_property("DAQmxGetCIEncoderDecodingType", h, channel, data, ChanType::kCi, [](const Channel& c) { return c.decoding; });
}
HIL_EXPORT int32 DAQmxGetCIAngEncoderPulsesPerRev(TaskHandle h, const char channel[], uInt32* data) {
  return channel_property("DAQmxGetCIAngEncoderPulsesPerRev", h, channel, data, ChanType::kCi, [](const Channel& c) { return c.pulses_per_rev; });
}
HIL_EXPORT int32 DAQmxGetCILinEncoderDistPerPulse(TaskHandle h, const char channel[], float64* data) {
  return channel_property("DAQmxGetCILinEncoderDistPerPulse", h, channel, data, ChanType::kCi, [](const Channel& c) { return c.dist_per_pulse; });
}

namespace {
int32 get_term(const char* fn, TaskHandle h, const char* channel, int which, char* data, uInt32 size) {
  return guarded(fn, [&] {
    const Channel& c = channel_of(task_of(h), channel);
    return put_string(fmt::format("/{}/PFI{}", c.device, c.pfi[which]), data, size);
  });
}
int32 set_term(const char* fn, TaskHandle h, const char* channel, int which, const char* terminal) {
  return guarded(fn, [&] {
    Task& t = task_of(h);
    Channel& c = channel_of(t, channel);
    if (t.running) throw Failure{DAQmxErrorCannotSetPropertyWhenTaskRunning, fmt::format("Task \"{}\" is running.", t.name)};
    c.pfi[which] = parse_pfi(terminal, c.device);
    return 0;
  });
}
}  // namespace

HIL_EXPORT int32 DAQmxGetCIEncoderAInputTerm(TaskHandle h, const char channel[], char* data, uInt32 bufferSize) {
  return get_term("DAQmxGetCIEncoderAInputTerm", h, channel, 0, data, bufferSize);
}
HIL_EXPORT int32 DAQmxGetCIEncoderBInputTerm(TaskHandle h, const char channel[], char* data, uInt32 bufferSize) {
  return get_term("DAQmxGetCIEncoderBInputTerm", h, channel, 1, data, bufferSize);
}
HIL_EXPORT int32 DAQmxGetCIEncoderZInputTerm(TaskHandle h, const char channel[], char* data, uInt32 bufferSize) {
  return get_term("DAQmxGetCIEncoderZInputTerm", h, channel, 2, data, bufferSize);
}
HIL_EXPORT int32 DAQmxSetCIEncoderAInputTerm(TaskHandle h, const char channel[], const char data[]) {
  return set_term("DAQmxSetCIEncoderAInputTerm", h, channel, 0, data);
}
HIL_EXPORT int32 DAQmxSetCIEncoderBInputTerm(TaskHandle h, const char channel[], const char data[]) {
  return set_term("DAQmxSetCIEncoderBInputTerm", h, channel, 1, data);
}
HIL_EXPORT int32 DAQmxSetCIEncoderZInputTerm(TaskHandle h, const char channel[], const char data[]) {
  return set_term("DAQmxSetCIEncoderZInputTerm", h, channel, 2, data);
}

HIL_EXPORT int32 DAQmxGetSampClkRate(TaskHandle h, float64* data) {
  return guarded("DAQmxGetSampClkRate", [&] { out(data, "data") = task_of(h).rate; return 0; });
}
HIL_EXPORT int32 DAQmxGetSampTimingType(TaskHandle h, int32* data) {
  return guarded("DAQmxGetSampTimingType", [&] { out(data, "data") = task_of(h).timed ? DAQmx_Val_SampClk : DAQmx_Val_OnDemand; return 0; });
}
HIL_EXPORT int32 DAQmxGetSampQuantSampMode(TaskHandle h, int32* data) {
  return guarded("DAQmxGetSampQuantSampMode", [&] {
    const Task& t = task_of(h);
    if (!t.timed) throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext, fmt::format("Task \"{}\" is on demand (no sample clock).", t.name)};
    out(data, "data") = t.mode;
    return 0;
  });
}
HIL_EXPORT int32 DAQmxGetSampQuantSampPerChan(TaskHandle h, uInt64* data) {
  return guarded("DAQmxGetSampQuantSampPerChan", [&] { out(data, "data") = task_of(h).samples; return 0; });
}

