// SPDX-License-Identifier: MIT
// libnidaqmx.so.1 internals (library.hpp): tasks, channels, timing and scaling live here, as in
// NI's driver; the emulator holds the boards (codes, counters, sample clocks).
#include "bridge/daqmx/library.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>

#include "protocol/pci6221_facts.hpp"

namespace hil::daqmx {

namespace pci6221 = hil::protocol::pci6221;
constexpr double kPi = std::numbers::pi;

// The board's status codes (protocol/daq.hpp) reach the controller as NI's own.
static_assert(DAQmxErrorInvalidAttributeValue == daq_status::kInvalidAttributeValue);
static_assert(DAQmxErrorInvalidTask == daq_status::kInvalidTask);
static_assert(DAQmxErrorPhysicalChanDoesNotExist == daq_status::kPhysicalChanDoesNotExist);
static_assert(DAQmxErrorInvalidDeviceID == daq_status::kInvalidDeviceId);
static_assert(DAQmxErrorSamplesNoLongerAvailable == daq_status::kSamplesNoLongerAvailable);
static_assert(DAQmxErrorPALResourceReserved == daq_status::kResourceReserved);

thread_local std::string g_extended;

Library& lib() {
  static Library* l = new Library;
  return *l;
}

hil::bridge::Runtime* runtime() {
  // libhil_preload.so (LD_PRELOAD by `hil run` / `hil exec`) owns the engine connection and the
  // clock, shared with the I2C bridge of the same process.
  static hil::bridge::Runtime* const rt = [] {
    using Fn = hil::bridge::Runtime* (*)();
    const auto fn = reinterpret_cast<Fn>(dlsym(RTLD_DEFAULT, "hil_bridge_runtime_v1"));
    return fn != nullptr ? fn() : nullptr;
  }();
  return rt;
}

namespace {
hil::bridge::Runtime& need_runtime() {
  hil::bridge::Runtime* rt = runtime();
  if (rt == nullptr)
    throw Failure{DAQmxErrorDevCannotBeAccessed,
                  "hil-bridge NI-DAQmx: the hil bridge (libhil_preload.so) is not loaded, so there "
                  "is no emulator to "
                  "reach; run the program under `hil run SCENARIO` or `hil exec --connect "
                  "unix:PATH -- PROGRAM`"};
  return *rt;
}
}  // namespace

std::int64_t mono_ns() {
  if (hil::bridge::Runtime* rt = runtime()) return rt->monotonic_ns();
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ns_of(ts);
}
std::int64_t ns_of(const timespec& t) {
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

/// Sleeps until the run's CLOCK_MONOTONIC reaches `deadline` (wall: sleep, then spin the last
/// 150 µs; virtual: the clock moves there).
void wait_until(std::int64_t deadline) { need_runtime().wait_until_monotonic(deadline); }

// --- emulator access ----------------------------------------------------------------------

namespace {
const wire::HelloReply& hello() {
  hil::bridge::Runtime& rt = need_runtime();
  std::string error;
  const wire::HelloReply* h = rt.hello(error);
  if (h == nullptr)
    throw Failure{DAQmxErrorDevCannotBeAccessed, fmt::format("hil-bridge NI-DAQmx: {}", error)};
  return *h;
}
}  // namespace

const std::vector<wire::BoardInfo>& boards() { return hello().boards; }

const wire::BoardInfo& board(const std::string& name) {
  for (const auto& b : boards())
    if (b.name == name) return b;
  std::string known;
  for (const auto& b : boards()) known += (known.empty() ? "" : ", ") + b.name;
  throw Failure{
      DAQmxErrorInvalidDeviceID,
      fmt::format("Device identifier is invalid.\nDevice Specified: {}\nSuggested Device(s): {}",
                  name, known.empty() ? "(none in this scenario)" : known)};
}

wire::DaqReply daq(wire::DaqRequest request, std::chrono::milliseconds timeout) {
  hil::bridge::Runtime& rt = need_runtime();
  wire::Frame frame{0, std::move(request)};
  wire::Frame reply;
  std::string error;
  if (rt.call(frame, reply, timeout, error) != 0)
    throw Failure{DAQmxErrorDevCannotBeAccessed,
                  fmt::format("hil-bridge NI-DAQmx: {}: {}", rt.describe(), error), false, true};
  if (auto* e = std::get_if<wire::ErrorReply>(&reply.body))
    throw Failure{DAQmxErrorDevCannotBeAccessed,
                  "hil-bridge NI-DAQmx: emulator refused: " + e->message};
  auto* r = std::get_if<wire::DaqReply>(&reply.body);
  if (r == nullptr)
    throw Failure{DAQmxErrorDevCannotBeAccessed,
                  "hil-bridge NI-DAQmx: unexpected reply from the emulator"};
  if (r->status != daq_status::kOk) throw Failure{r->status, r->message, true};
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
    const std::string part =
        trim(s.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (!part.empty()) out.push_back(part);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

[[noreturn]] void bad_channel(const std::string& text, const std::string& device) {
  throw Failure{
      DAQmxErrorPhysicalChanDoesNotExist,
      fmt::format(
          "Physical channel specified does not exist on this device.\nPhysical Channel Name: {}\n"
          "Device: {}",
          text, device)};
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
      throw Failure{
          DAQmxErrorInvalidSyntaxForPhysicalChannelRange,
          fmt::format(
              "Syntax for a range of objects in the input string is invalid.\nPhysical Channel: {}",
              item)};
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
  if (t.rfind(want, 0) == 0)
    n = std::atoi(t.c_str() + want.size());
  else if (t.rfind("PFI", 0) == 0)
    n = std::atoi(t.c_str() + 3);
  if (n < 0 || n > 15)
    throw Failure{
        DAQmxErrorInvalidAttributeValue,
        fmt::format(
            "Requested value is not a supported value for this property.\nProperty: terminal\n"
            "Requested Value: {}\nPossible Values: /{}/PFI0 ... /{}/PFI15",
            t, device, device)};
  return static_cast<std::uint8_t>(n);
}

// --- tasks --------------------------------------------------------------------------------

Task& task_of(TaskHandle h) {
  auto& tasks = lib().tasks;
  const auto it = tasks.find(reinterpret_cast<std::uintptr_t>(h));
  if (it == tasks.end())
    throw Failure{DAQmxErrorInvalidTask,
                  "Task specified is invalid or does not exist (it may have been cleared)."};
  return it->second;
}

Channel& channel_of(Task& t, const char* name) {
  if (name == nullptr || *name == '\0') {
    if (t.channels.size() == 1) return t.channels[0];
    throw Failure{DAQmxErrorInvalidChannel, fmt::format("task \"{}\": name the channel (it has {})",
                                                        t.name, t.channels.size())};
  }
  for (Channel& c : t.channels)
    if (c.name == name || c.physical == name) return c;
  throw Failure{
      DAQmxErrorInvalidChannel,
      fmt::format("Specified channel cannot be found in the task.\nChannel Name: {}\nTask Name: {}",
                  name, t.name)};
}

void add_channel(Task& t, Channel c) {
  if (t.running)
    throw Failure{DAQmxErrorCannotSetPropertyWhenTaskRunning,
                  fmt::format("task \"{}\" is running", t.name)};
  if (!t.channels.empty() && t.channels.front().type != c.type)
    throw Failure{
        DAQmxErrorMultiChanTypesInTask,
        fmt::format("Task cannot contain multiple channel types.\nChannel: {}\nTask Name: {}",
                    c.physical, t.name)};
  if (!t.channels.empty() && t.channels.front().device != c.device)
    throw Failure{
        DAQmxErrorMultiDevsInTask,
        fmt::format(
            "This emulated device does not support multidevice tasks.\nChannel: {}\nTask Name: {}",
            c.physical, t.name)};
  for (const Channel& o : t.channels)
    if (o.name == c.name)
      throw Failure{DAQmxErrorInvalidChannel,
                    fmt::format("channel name \"{}\" is already in task \"{}\"", c.name, t.name)};
  t.created.push_back(c);
  t.channels.push_back(std::move(c));
}

std::string channel_name(const char* assigned, const std::string& physical, std::size_t i,
                         std::size_t n) {
  if (assigned == nullptr || *assigned == '\0') return physical;
  const auto names = split_list(assigned);
  if (names.size() == n) return names[i];
  if (names.size() > 1)
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("{} names given (\"{}\") for {} channels: give one name per "
                              "channel, or one name (numbered for each channel)",
                              names.size(), assigned, n)};
  return n == 1 ? std::string(assigned) : fmt::format("{}{}", assigned, i);
}

wire::DaqChannelSpec spec_of(const Channel& c) {
  wire::DaqChannelSpec s;
  s.index = c.index;
  switch (c.type) {
    case ChanType::kAi:
      s.kind = ChannelKind::kAi;
      s.terminal = c.terminal;
      s.range = c.range;
      break;
    case ChanType::kAo:
      s.kind = ChannelKind::kAo;
      break;
    case ChanType::kCi:
      s.kind = ChannelKind::kCounter;
      break;
    case ChanType::kDi:
    case ChanType::kDo:
      s.kind = ChannelKind::kDio;
      s.index = 0;
      break;
  }
  return s;
}

double decoding_factor(const Channel& c) {
  return c.decoding == DAQmx_Val_X1   ? 1.0
         : c.decoding == DAQmx_Val_X2 ? 2.0
         : c.decoding == DAQmx_Val_X4 ? 4.0
                                      : 1.0;
}

/// Counts → channel units (docs/references/devices.md §3.1 encoder scaling).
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
  if (c.units == DAQmx_Val_Ticks)
    return static_cast<std::uint32_t>(static_cast<std::int32_t>(std::llround(value)));
  const double k = decoding_factor(c);
  double counts = 0;
  if (c.ci == CiKind::kAngular)
    counts = (value - c.initial) / (c.units == DAQmx_Val_Radians ? 2.0 * kPi : 360.0) * k *
             c.pulses_per_rev;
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
  // A finite task that completed keeps its done event (a stop that ends it early does not).
  if (!t.done) ++t.events.generation;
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

void verify(const Task& t) {
  if (t.channels.empty())
    throw Failure{DAQmxErrorCanNotPerformOpWhenNoChansInTask,
                  fmt::format("Task \"{}\" contains no channels.", t.name)};
  const Channel& first = t.channels.front();
  const bool counter = first.type == ChanType::kCi;
  // Timing set one attribute at a time: what DAQmxCfgSampClkTiming would have refused.
  if (t.timed && !(t.rate > 0))
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("The task has sample clock timing but no rate: set "
                              "DAQmx_SampClk_Rate.\nTask Name: {}",
                              t.name)};
  if (t.timed && t.mode == DAQmx_Val_FiniteSamps && t.samples == 0)
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("A finite acquisition needs DAQmx_SampQuant_SampPerChan > 0.\nTask "
                              "Name: {}",
                              t.name)};
  if (t.timed && counter && t.source.empty())
    throw Failure{
        DAQmxErrorExtSampClkSrcNotSpecified,
        fmt::format(
            "Counter input with sample clock timing needs an external sample clock source (for "
            "example /{}/ai/SampleClock).\nTask Name: {}",
            first.device, t.name)};
  if (t.timed && first.type == ChanType::kAo && t.mode != DAQmx_Val_HWTimedSinglePoint)
    throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                  fmt::format("hil-bridge emulates AO as on-demand or hardware-timed single point "
                              "only.\nTask Name: {}",
                              t.name)};
}

void start(Task& t, bool implicit) {
  if (t.running) return;
  verify(t);
  verify_events(t);
  const Channel& first = t.channels.front();
  const bool counter = first.type == ChanType::kCi;
  if (counter) {
    for (const Channel& c : t.channels)
      if (lib().counters_in_use.contains({c.device, c.index}))
        throw Failure{
            DAQmxErrorPALResourceReserved,
            fmt::format(
                "The specified resource is reserved: {} is in use by another task.\nTask Name: {}",
                c.physical, t.name)};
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
        s.mode = CounterMode::kCountEdges;
        s.direction = c.direction == DAQmx_Val_CountDown       ? CountDirection::kDown
                      : c.direction == DAQmx_Val_ExtControlled ? CountDirection::kExternal
                                                               : CountDirection::kUp;
        s.falling = c.edge == DAQmx_Val_Falling ? 1 : 0;
        s.initial = c.initial_count;
      } else {
        s.mode = c.decoding == DAQmx_Val_X1   ? CounterMode::kX1
                 : c.decoding == DAQmx_Val_X2 ? CounterMode::kX2
                 : c.decoding == DAQmx_Val_X4 ? CounterMode::kX4
                                              : CounterMode::kTwoPulse;
        s.z_enable = c.z_enable ? 1 : 0;
        s.z_phase = c.z_phase == DAQmx_Val_AHighBLow   ? IndexPhase::kAHighBLow
                    : c.z_phase == DAQmx_Val_ALowBHigh ? IndexPhase::kALowBHigh
                    : c.z_phase == DAQmx_Val_ALowBLow  ? IndexPhase::kALowBLow
                                                       : IndexPhase::kAHighBHigh;
        s.z_value = counts_of(c, c.z_value);
      }
      daq(q);
      lib().counters_in_use.insert({c.device, c.index});
    }
  }
  if (first.type == ChanType::kDo) {
    std::uint32_t mask = 0;
    for (const Channel& c : t.channels) mask |= ((1u << c.line_count) - 1u) << c.line_lo;
    wire::DaqRequest q;
    q.op = wire::DaqOp::kSetDio;
    q.board = first.device;
    q.channels = {{.kind = ChannelKind::kDio, .value = mask}};
    daq(q);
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
  t.t0 = mono_ns();
  t.last_edge = 0;
  t.scans_read = 0;
  t.unread.clear();
  t.returned.clear();
  t.overrun.clear();
  t.running = true;
  t.implicit = implicit;
  t.done = false;
  start_events(t);
}

/// One scan (a value per channel) read now: on-demand and hardware-timed single point.
std::vector<std::uint32_t> sample_now(Task& t) {
  wire::DaqRequest q;
  q.op = wire::DaqOp::kSample;
  q.board = t.channels.front().device;
  for (const Channel& c : t.channels) q.channels.push_back(spec_of(c));
  return daq(q).values;
}

std::optional<std::int64_t> timeout_ns(double timeout, const char* what) {
  if (timeout == -1.0 || timeout > 1e6) return std::nullopt;
  if (!(timeout >= 0))
    throw Failure{
        DAQmxErrorInvalidAttributeValue,
        fmt::format(
            "Requested value is not a supported value for this property.\nProperty: {}\nRequested "
            "Value: {}\nYou can select: 0 (no wait) or more seconds, or -1 (wait for ever)",
            what, timeout)};
  return static_cast<std::int64_t>(timeout * 1e9);
}

namespace {
/// How long one fetch of a read may wait for the engine: in wall time what is left of the read's
/// DAQmx timeout (at least 100 ms, one round trip for a timeout of 0), so a hung server costs the
/// read its own timeout; in virtual time the timeout is run time, not the server's wall time.
std::chrono::milliseconds fetch_timeout(std::int64_t deadline_ns) {
  if (deadline_ns == INT64_MAX || need_runtime().virtual_time()) return kDaqCallTimeout;
  const std::int64_t left_ms = (deadline_ns - mono_ns()) / 1'000'000;
  return std::chrono::milliseconds(std::clamp<std::int64_t>(left_ms, 100, kDaqCallTimeout.count()));
}
}  // namespace

/// Raw scans for a read of `n` samples per channel (−1 = auto), interleaved by scan.
std::vector<std::uint32_t> read_raw(Task& t, int32 n, double timeout, std::size_t& scans) {
  if (n < -1)
    throw Failure{
        DAQmxErrorInvalidAttributeValue,
        fmt::format(
            "Requested value is not a supported value for this property.\nProperty: "
            "numSampsPerChan\n"
            "Requested Value: {}\nYou can select: -1 (DAQmx_Val_Auto) or 0 and more\nTask Name: {}",
            n, t.name)};
  const std::optional<std::int64_t> wait = timeout_ns(timeout, "timeout");
  if (!t.running && !t.read_auto_start)  // DAQmx_Read_AutoStart set false
    throw Failure{DAQmxErrorCannotReadWhenAutoStartFalseAndTaskNotRunningOrCommitted,
                  fmt::format("Cannot read when auto start is false and the task is not running "
                              "or committed.\nTask Name: {}",
                              t.name)};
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
  const std::int64_t deadline = wait ? mono_ns() + *wait : INT64_MAX;
  // The window a read takes its scans from: those fetched and not yet read, win[0] being scan
  // `win_start`; a read that starts before the read position first puts back the scans it
  // needs of those returned (kept, as NI's buffer keeps them: t.returned ends at the read
  // position).
  std::vector<std::uint32_t> win;
  win.swap(t.unread);
  std::int64_t win_start = static_cast<std::int64_t>(t.scans_read);
  const auto returned_start = static_cast<std::int64_t>(t.scans_read - t.returned.size() / width);
  std::size_t prepended = 0;  // scans of t.returned put in front of the window
  auto keep_unread = [&] {    // a read that fails consumes nothing
    win.erase(win.begin(), win.begin() + static_cast<std::ptrdiff_t>(prepended * width));
    t.unread.swap(win);
  };
  auto fetch = [&](std::uint64_t count) {
    try {
      const auto values = fetch_scans(t, count, fetch_timeout(deadline));
      win.insert(win.end(), values.begin(), values.end());
    } catch (const Failure&) {
      keep_unread();
      throw;
    }
  };
  auto scans_in = [&] { return static_cast<std::int64_t>(win.size() / width); };
  // DAQmx_Read_RelativeTo / DAQmx_Read_Offset: the read starts `offset` scans from the first
  // scan, the read position or the most recent scan (none yet: the read waits for the first).
  std::int64_t from = static_cast<std::int64_t>(t.scans_read);
  if (t.read_relative_to != DAQmx_Val_CurrReadPos || t.read_offset != 0) {
    fetch(UINT32_MAX);  // everything acquired so far
    const std::int64_t total = win_start + scans_in();
    const std::int64_t base = t.read_relative_to == DAQmx_Val_FirstSample      ? 0
                              : t.read_relative_to == DAQmx_Val_MostRecentSamp ? total
                                                                               : from;
    from = base + t.read_offset;
    if (t.read_relative_to == DAQmx_Val_MostRecentSamp) from = std::max<std::int64_t>(from, 0);
    if (from < returned_start) {
      keep_unread();
      throw Failure{
          DAQmxErrorSamplesNoLongerAvailable,
          fmt::format("Attempted to read samples that are no longer available: the read would "
                      "start at scan {} (Read.RelativeTo {}, Read.Offset {}); the buffer holds "
                      "scans from {} on.\nTask Name: {}",
                      from, t.read_relative_to, t.read_offset, returned_start, t.name)};
    }
    if (from < win_start) {  // back into the scans returned before
      prepended = static_cast<std::size_t>(win_start - from);
      win.insert(win.begin(), t.returned.end() - static_cast<std::ptrdiff_t>(prepended * width),
                 t.returned.end());
      win_start = from;
    }
  }
  const auto skip = static_cast<std::uint64_t>(from - win_start);
  const bool all_available = n < 0 && (t.mode == DAQmx_Val_ContSamps || t.read_all_available);
  std::uint64_t want = 0;
  if (n >= 0)
    want = static_cast<std::uint64_t>(n);
  else if (t.mode == DAQmx_Val_FiniteSamps && !all_available &&
           static_cast<std::uint64_t>(from) < t.samples)
    want = t.samples - static_cast<std::uint64_t>(from);
  if (t.mode == DAQmx_Val_FiniteSamps && static_cast<std::uint64_t>(from) + want > t.samples) {
    keep_unread();
    throw Failure{DAQmxErrorSamplesWillNeverBeAvailable,
                  fmt::format("Requested samples will never be available: the finite task \"{}\" "
                              "acquires {} per channel, and the read wants {} from scan {} on.",
                              t.name, t.samples, want, from)};
  }
  for (;;) {
    if (all_available) {
      fetch(UINT32_MAX);
      want = static_cast<std::uint64_t>(
          std::max<std::int64_t>(0, scans_in() - static_cast<std::int64_t>(skip)));
      if (t.mode == DAQmx_Val_FiniteSamps)
        want = std::min<std::uint64_t>(want, t.samples - static_cast<std::uint64_t>(from));
      break;
    }
    if (static_cast<std::uint64_t>(scans_in()) >= skip + want) break;
    fetch(skip + want - static_cast<std::uint64_t>(scans_in()));
    if (static_cast<std::uint64_t>(scans_in()) >= skip + want) break;
    const std::int64_t now = mono_ns();
    if (now >= deadline) {
      const std::uint64_t have = std::min<std::uint64_t>(
          want, static_cast<std::uint64_t>(scans_in()) - std::min<std::uint64_t>(skip, scans_in()));
      keep_unread();  // still there for the next read
      throw Failure{
          DAQmxErrorSamplesNotYetAvailable,
          fmt::format(
              "Some or all of the samples requested have not yet been acquired (timeout {} s).\n"
              "Samples requested per channel: {}, acquired: {} (not read: they stay for the next "
              "read)\nTask Name: {}",
              timeout, want, have, t.name)};
    }
    // Sleep until the missing scans are due, in steps of at most 10 ms.
    const std::uint64_t missing = skip + want - static_cast<std::uint64_t>(scans_in());
    const double due_ns = static_cast<double>(missing) * 1e9 / t.rate;
    wait_until(
        std::min(deadline, now + std::clamp(static_cast<std::int64_t>(due_ns),
                                            std::int64_t{100'000}, std::int64_t{10'000'000})));
  }
  const std::size_t end = (skip + want) * width;
  std::vector<std::uint32_t> out(win.begin() + static_cast<std::ptrdiff_t>(skip * width),
                                 win.begin() + static_cast<std::ptrdiff_t>(end));
  // What the buffer keeps behind the new read position: the scans up to it, as many as the
  // board's buffer holds (at most 65536; trimmed when twice that, so a read costs what it
  // returns).
  t.returned.resize(t.returned.size() - prepended * width);
  t.returned.insert(t.returned.end(), win.begin(), win.begin() + static_cast<std::ptrdiff_t>(end));
  const std::size_t keep_scans = std::min<std::size_t>(
      65536, static_cast<std::size_t>(
                 t.mode == DAQmx_Val_FiniteSamps ? t.samples : std::max<uInt64>(t.samples, 1000)));
  if (t.returned.size() > 2 * keep_scans * width)
    t.returned.erase(t.returned.begin(),
                     t.returned.end() - static_cast<std::ptrdiff_t>(keep_scans * width));
  t.unread.assign(win.begin() + static_cast<std::ptrdiff_t>(end), win.end());
  scans = want;
  t.scans_read = static_cast<std::uint64_t>(from) + want;
  if (t.mode == DAQmx_Val_FiniteSamps && t.scans_read >= t.samples) {
    t.done = true;
    if (t.implicit) stop(t);
  }
  return out;
}

std::vector<std::uint32_t> fetch_scans(Task& t, std::uint64_t count,
                                       std::chrono::milliseconds timeout) {
  // An overrun (the board's buffer overwrote scans not yet read) stays until the task is
  // restarted: every read and buffer property after it reports it.
  if (!t.overrun.empty()) throw Failure{DAQmxErrorSamplesNoLongerAvailable, t.overrun};
  wire::DaqRequest q;
  q.op = wire::DaqOp::kFetch;
  q.board = t.channels.front().device;
  q.id = t.acquisition;
  q.count = count;
  try {
    return daq(q, timeout).values;
  } catch (const Failure& f) {
    if (f.code == DAQmxErrorSamplesNoLongerAvailable)
      t.overrun = f.message + "\n(the task must be stopped and started again)";
    throw;
  }
}

std::uint64_t acquired_scans(Task& t) {
  if (!t.overrun.empty()) throw Failure{DAQmxErrorSamplesNoLongerAvailable, t.overrun};
  wire::DaqRequest q;
  q.op = wire::DaqOp::kFetch;
  q.board = t.channels.front().device;
  q.id = t.acquisition;
  q.count = 0;
  try {
    return daq(q).acquired;
  } catch (const Failure& f) {
    if (f.code == DAQmxErrorSamplesNoLongerAvailable)
      t.overrun = f.message + "\n(the task must be stopped and started again)";
    throw;
  }
}

std::uint64_t fetch_available(Task& t) {
  if (!t.running || !t.timed || t.mode == DAQmx_Val_HWTimedSinglePoint || t.channels.empty())
    return 0;
  const auto values = fetch_scans(t, UINT32_MAX, kDaqCallTimeout);
  t.unread.insert(t.unread.end(), values.begin(), values.end());
  return t.unread.size() / t.channels.size();
}

void require_type(const Task& t, ChanType type, const char* what) {
  if (t.channels.empty())
    throw Failure{DAQmxErrorCanNotPerformOpWhenNoChansInTask,
                  fmt::format("Task \"{}\" contains no channels.", t.name)};
  if (t.channels.front().type != type)
    throw Failure{DAQmxErrorInvalidPhysChanType,
                  fmt::format("{} is not supported by the channels in task \"{}\"", what, t.name)};
}

double ai_volts(const Channel& c, std::uint32_t raw) {
  return static_cast<double>(static_cast<std::int32_t>(raw)) *
         pci6221::lsb(pci6221::kAiRangesV[c.range]);
}

std::string list_of(const std::string& device, const char* kind, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += fmt::format("{}{}/{}{}", i ? ", " : "", device, kind, i);
  return s;
}

std::string channel_names(const Task& t) {
  std::string s;
  for (const Channel& c : t.channels) s += (s.empty() ? "" : ", ") + c.name;
  return s;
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

}  // namespace hil::daqmx
