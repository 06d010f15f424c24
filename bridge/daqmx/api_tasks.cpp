// SPDX-License-Identifier: MIT
// libnidaqmx.so.1 entry points: task life cycle, channels, timing, reads and writes.
#include <algorithm>
#include <cmath>

#include "bridge/daqmx/library.hpp"
#include "protocol/pci6221_facts.hpp"

using namespace hil::daqmx;
namespace pci6221 = hil::protocol::pci6221;

HIL_EXPORT int32 DAQmxCreateTask(const char taskName[], TaskHandle* taskHandle) {
  return guarded("DAQmxCreateTask", [&] {
    TaskHandle& h = out(taskHandle, "taskHandle");
    Library& l = lib();
    std::string name = taskName == nullptr ? "" : taskName;
    if (name.empty()) name = fmt::format("_unnamedTask<{}>", l.next_handle - 0x1000);
    for (const auto& [k, t] : l.tasks)
      if (t.name == name)
        throw Failure{
            DAQmxErrorDuplicateTask,
            fmt::format("Task with the specified name already exists.\nTask Name: {}", name)};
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
      case DAQmx_Val_Task_Start:
        start(t, false);
        return 0;
      case DAQmx_Val_Task_Stop:
      case DAQmx_Val_Task_Abort:
      case DAQmx_Val_Task_Unreserve:
        stop(t);
        return 0;
      case DAQmx_Val_Task_Verify:
      case DAQmx_Val_Task_Commit:
      case DAQmx_Val_Task_Reserve:
        verify(t);  // what DAQmxStartTask would refuse
        return 0;
      default:
        throw Failure{DAQmxErrorInvalidAttributeValue,
                      fmt::format("DAQmxTaskControl: unknown action {}", action)};
    }
  });
}

bool hil::daqmx::is_done(Task& t) {
  if (t.running && t.timed && t.mode == DAQmx_Val_FiniteSamps && !t.done) {
    const double elapsed = static_cast<double>(mono_ns() - t.t0) * 1e-9;
    if (elapsed * t.rate >= static_cast<double>(t.samples)) t.done = true;
  }
  return !t.running || t.done;
}

HIL_EXPORT int32 DAQmxIsTaskDone(TaskHandle h, bool32* isTaskDone) {
  return guarded("DAQmxIsTaskDone", [&] {
    Task& t = task_of(h);
    bool32& d = out(isTaskDone, "isTaskDone");
    d = is_done(t) ? 1 : 0;
    return 0;
  });
}

HIL_EXPORT int32 DAQmxWaitUntilTaskDone(TaskHandle h, float64 timeToWait) {
  return guarded("DAQmxWaitUntilTaskDone", [&] {
    Task& t = task_of(h);
    const std::optional<std::int64_t> wait = timeout_ns(timeToWait, "timeToWait");
    if (!t.running || !t.timed || t.mode != DAQmx_Val_FiniteSamps) return 0;
    const std::int64_t end =
        t.t0 + static_cast<std::int64_t>(std::ceil(static_cast<double>(t.samples) / t.rate * 1e9));
    if (wait && mono_ns() + *wait < end) {
      wait_until(mono_ns() + *wait);
      throw Failure{DAQmxErrorOperationTimedOut,
                    fmt::format("Wait Until Done did not indicate that the task was done within "
                                "the specified timeout.\nTask Name: {}",
                                t.name)};
    }
    wait_until(end);
    t.done = true;
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCreateAIVoltageChan(TaskHandle h, const char physicalChannel[],
                                          const char nameToAssignToChannel[], int32 terminalConfig,
                                          float64 minVal, float64 maxVal, int32 units,
                                          const char[]) {
  return guarded("DAQmxCreateAIVoltageChan", [&] {
    Task& t = task_of(h);
    if (units != DAQmx_Val_Volts)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("units {}: only DAQmx_Val_Volts is emulated", units)};
    if (!(minVal < maxVal))
      throw Failure{
          DAQmxErrorMinNotLessThanMax,
          fmt::format("Minimum is not less than maximum.\nMinimum: {}\nMaximum: {}\nChannel: {}",
                      minVal, maxVal, physicalChannel ? physicalChannel : "")};
    AiTerminal terminal = AiTerminal::kRse;
    switch (terminalConfig) {
      case DAQmx_Val_Cfg_Default:
      case DAQmx_Val_RSE:
        terminal = AiTerminal::kRse;
        break;
      case DAQmx_Val_NRSE:
        terminal = AiTerminal::kNrse;
        break;
      case DAQmx_Val_Diff:
        terminal = AiTerminal::kDiff;
        break;
      default:
        throw Failure{
            DAQmxErrorInvalidAttributeValue,
            fmt::format(
                "terminal configuration {} is not supported by the PCI-6221 (RSE, NRSE, Diff)",
                terminalConfig)};
    }
    const auto phys = parse_physical(physicalChannel, "ai", terminal == AiTerminal::kDiff ? 8 : 16);
    const auto range = pci6221::ai_range_for(minVal, maxVal);
    if (!range)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("Requested value is not a supported value for this "
                                "property.\nProperty: AI.Max/AI.Min\n"
                                "Requested Value: {} .. {} V\nYou can select: -10 .. 10 V, -5 .. 5 "
                                "V, -1 .. 1 V, -0.2 .. 0.2 V\n"
                                "Channel Name: {}",
                                minVal, maxVal, physicalChannel)};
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
      c.range = *range;
      c.min = minVal;
      c.max = maxVal;
      add_channel(t, c);
    }
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCreateAOVoltageChan(TaskHandle h, const char physicalChannel[],
                                          const char nameToAssignToChannel[], float64 minVal,
                                          float64 maxVal, int32 units, const char[]) {
  return guarded("DAQmxCreateAOVoltageChan", [&] {
    Task& t = task_of(h);
    if (units != DAQmx_Val_Volts)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("units {}: only DAQmx_Val_Volts is emulated", units)};
    if (!(minVal < maxVal))
      throw Failure{DAQmxErrorMinNotLessThanMax,
                    fmt::format("Minimum is not less than maximum.\nMinimum: {}\nMaximum: {}",
                                minVal, maxVal)};
    const auto phys = parse_physical(physicalChannel, "ao", 2);
    if (minVal < -10.0 - 1e-12 || maxVal > 10.0 + 1e-12)
      throw Failure{
          DAQmxErrorInvalidAttributeValue,
          fmt::format("Requested value is not a supported value for this property.\nProperty: "
                      "AO.Max/AO.Min\n"
                      "Requested Value: {} .. {} V\nYou can select: -10 .. 10 V\nChannel Name: {}",
                      minVal, maxVal, physicalChannel)};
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
  if (phys.size() != 1)
    throw Failure{DAQmxErrorInvalidAttributeValue, "a counter channel names one counter"};
  Channel c;
  c.type = ChanType::kCi;
  c.device = phys[0].device;
  c.index = static_cast<std::uint8_t>(phys[0].index);
  c.physical = fmt::format("{}/ctr{}", c.device, c.index);
  c.name = channel_name(name, c.physical, 0, 1);
  const auto& pfi = pci6221::kDefaultCounterPfi.at(c.index);
  std::copy(pfi.begin(), pfi.end(), c.pfi);
  return c;
}
/// The settings angular and linear encoder channels share, checked and stored.
void set_encoder(Channel& c, CiKind kind, int32 decoding, bool32 z_enable, double z_value,
                 int32 z_phase, int32 units, double initial) {
  if (decoding != DAQmx_Val_X1 && decoding != DAQmx_Val_X2 && decoding != DAQmx_Val_X4 &&
      decoding != DAQmx_Val_TwoPulseCounting)
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("decoding type {} is not X1, X2, X4 or two-pulse\nChannel Name: {}",
                              decoding, c.physical)};
  if (z_phase < DAQmx_Val_AHighBHigh || z_phase > DAQmx_Val_ALowBLow)
    throw Failure{
        DAQmxErrorInvalidAttributeValue,
        fmt::format("Z index phase {} is not one of AHighBHigh .. ALowBLow\nChannel Name: {}",
                    z_phase, c.physical)};
  const bool angular = kind == CiKind::kAngular;
  const bool units_ok = units == DAQmx_Val_Ticks ||
                        (angular ? (units == DAQmx_Val_Degrees || units == DAQmx_Val_Radians)
                                 : (units == DAQmx_Val_Meters || units == DAQmx_Val_Inches));
  if (!units_ok)
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("units {} are not {}, or Ticks\nChannel Name: {}", units,
                              angular ? "Degrees, Radians" : "Meters, Inches", c.physical)};
  c.ci = kind;
  c.decoding = decoding;
  c.z_enable = z_enable != 0;
  c.z_value = z_value;
  c.z_phase = z_phase;
  c.units = units;
  c.initial = initial;
}
}  // namespace

HIL_EXPORT int32 DAQmxCreateCIAngEncoderChan(TaskHandle h, const char counter[],
                                             const char nameToAssignToChannel[], int32 decodingType,
                                             bool32 ZidxEnable, float64 ZidxVal, int32 ZidxPhase,
                                             int32 units, uInt32 pulsesPerRev, float64 initialAngle,
                                             const char[]) {
  return guarded("DAQmxCreateCIAngEncoderChan", [&] {
    Task& t = task_of(h);
    Channel c = counter_channel(counter, nameToAssignToChannel);
    set_encoder(c, CiKind::kAngular, decodingType, ZidxEnable, ZidxVal, ZidxPhase, units,
                initialAngle);
    if (pulsesPerRev == 0)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("pulsesPerRev must be > 0\nChannel Name: {}", c.physical)};
    c.pulses_per_rev = pulsesPerRev;
    add_channel(t, c);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCreateCILinEncoderChan(TaskHandle h, const char counter[],
                                             const char nameToAssignToChannel[], int32 decodingType,
                                             bool32 ZidxEnable, float64 ZidxVal, int32 ZidxPhase,
                                             int32 units, float64 distPerPulse, float64 initialPos,
                                             const char[]) {
  return guarded("DAQmxCreateCILinEncoderChan", [&] {
    Task& t = task_of(h);
    Channel c = counter_channel(counter, nameToAssignToChannel);
    set_encoder(c, CiKind::kLinear, decodingType, ZidxEnable, ZidxVal, ZidxPhase, units,
                initialPos);
    if (!(distPerPulse > 0))
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("distPerPulse must be > 0\nChannel Name: {}", c.physical)};
    c.dist_per_pulse = distPerPulse;
    add_channel(t, c);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxCreateCICountEdgesChan(TaskHandle h, const char counter[],
                                             const char nameToAssignToChannel[], int32 edge,
                                             uInt32 initialCount, int32 countDirection) {
  return guarded("DAQmxCreateCICountEdgesChan", [&] {
    Task& t = task_of(h);
    Channel c = counter_channel(counter, nameToAssignToChannel);
    if (edge != DAQmx_Val_Rising && edge != DAQmx_Val_Falling)
      throw Failure{
          DAQmxErrorInvalidAttributeValue,
          fmt::format("edge {} is not Rising or Falling\nChannel Name: {}", edge, c.physical)};
    if (countDirection != DAQmx_Val_CountUp && countDirection != DAQmx_Val_CountDown &&
        countDirection != DAQmx_Val_ExtControlled)
      throw Failure{
          DAQmxErrorInvalidAttributeValue,
          fmt::format(
              "count direction {} is not CountUp, CountDown or ExtControlled\nChannel Name: {}",
              countDirection, c.physical)};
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
int32 create_digital(TaskHandle h, const char lines[], const char name[], ChanType type,
                     int32 grouping) {
  Task& t = task_of(h);
  if (lines == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "lines is NULL"};
  if (grouping != DAQmx_Val_ChanPerLine && grouping != DAQmx_Val_ChanForAllLines)
    throw Failure{DAQmxErrorInvalidAttributeValue,
                  fmt::format("Requested value is not a supported value for this property.\n"
                              "Property: lineGrouping\nRequested Value: {}\nYou can select: "
                              "DAQmx_Val_ChanPerLine (0), DAQmx_Val_ChanForAllLines (1)",
                              grouping)};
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
      throw Failure{DAQmxErrorInvalidSyntaxForPhysicalChannelRange,
                    fmt::format("lines \"{}\" must be one contiguous range", text)};
    c.line_lo = static_cast<std::uint8_t>(lo);
    c.line_count = static_cast<std::uint8_t>(hi - lo + 1);
  }
  if (grouping == DAQmx_Val_ChanForAllLines) {
    c.name = channel_name(name, c.physical, 0, 1);
    add_channel(t, c);
    return 0;
  }
  // A channel per line: DevN/port0/lineK, named as NI names a list's channels.
  const std::size_t n = c.line_count;
  const std::uint8_t lo = c.line_lo;
  for (std::size_t i = 0; i < n; ++i) {
    Channel one = c;
    one.line_lo = static_cast<std::uint8_t>(lo + i);
    one.line_count = 1;
    one.physical = fmt::format("{}/port0/line{}", device, lo + i);
    one.name = channel_name(name, one.physical, i, n);
    add_channel(t, one);
  }
  return 0;
}
}  // namespace

HIL_EXPORT int32 DAQmxCreateDIChan(TaskHandle h, const char lines[],
                                   const char nameToAssignToLines[], int32 lineGrouping) {
  return guarded("DAQmxCreateDIChan", [&] {
    return create_digital(h, lines, nameToAssignToLines, ChanType::kDi, lineGrouping);
  });
}
HIL_EXPORT int32 DAQmxCreateDOChan(TaskHandle h, const char lines[],
                                   const char nameToAssignToLines[], int32 lineGrouping) {
  return guarded("DAQmxCreateDOChan", [&] {
    return create_digital(h, lines, nameToAssignToLines, ChanType::kDo, lineGrouping);
  });
}

HIL_EXPORT int32 DAQmxCfgSampClkTiming(TaskHandle h, const char source[], float64 rate,
                                       int32 activeEdge, int32 sampleMode,
                                       uInt64 sampsPerChanToAcquire) {
  return guarded("DAQmxCfgSampClkTiming", [&] {
    set_sample_clock(task_of(h), source == nullptr ? "" : source, rate, activeEdge, sampleMode,
                     sampsPerChanToAcquire);
    return 0;
  });
}

void hil::daqmx::set_sample_clock(Task& t, const std::string& source, double rate, int32 activeEdge,
                                  int32 sampleMode, uInt64 sampsPerChanToAcquire, bool whole) {
  {
    if (t.running)
      throw Failure{DAQmxErrorCannotSetPropertyWhenTaskRunning,
                    fmt::format("Task \"{}\" is running.", t.name)};
    if (sampleMode != DAQmx_Val_FiniteSamps && sampleMode != DAQmx_Val_ContSamps &&
        sampleMode != DAQmx_Val_HWTimedSinglePoint)
      throw Failure{
          DAQmxErrorInvalidAttributeValue,
          fmt::format("sample mode {} is not FiniteSamps, ContSamps or HWTimedSinglePoint",
                      sampleMode)};
    if (activeEdge != DAQmx_Val_Rising && activeEdge != DAQmx_Val_Falling)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    fmt::format("active edge {} is not Rising or Falling", activeEdge)};
    // From the slowest clock the board makes (its 100 kHz timebase divided by the 32-bit
    // counter's largest count, 2^32: 2.33e-5 S/s) to its 250 kS/s AI aggregate.
    constexpr double kMinRate = 100e3 / 4294967296.0;
    if ((whole || rate != 0) && (!(rate >= kMinRate) || rate > 250'000))
      throw Failure{
          DAQmxErrorInvalidAttributeValue,
          fmt::format("Requested value is not a supported value for this property.\nProperty: "
                      "SampClk.Rate\nRequested Value: {}\nYou can select: {:.7g} to 250000 S/s "
                      "(PCI-6221: 100 kHz / 2^32 to the AI aggregate)\nTask Name: {}",
                      rate, kMinRate, t.name)};
    if (whole && sampleMode == DAQmx_Val_FiniteSamps && sampsPerChanToAcquire == 0)
      throw Failure{DAQmxErrorInvalidAttributeValue,
                    "a finite acquisition needs sampsPerChanToAcquire > 0"};
    t.timed = true;
    t.mode = sampleMode;
    t.rate = rate;
    t.edge = activeEdge;
    t.source = source;
    t.samples = sampsPerChanToAcquire;
  }
}

HIL_EXPORT int32 DAQmxCfgImplicitTiming(TaskHandle h, int32 sampleMode,
                                        uInt64 sampsPerChanToAcquire) {
  return guarded("DAQmxCfgImplicitTiming", [&] {
    Task& t = task_of(h);
    (void)sampleMode;
    (void)sampsPerChanToAcquire;
    throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                  fmt::format("Implicit timing (counter output / buffered period measurement) is "
                              "not emulated.\nTask Name: {}",
                              t.name)};
    return 0;
  });
}

HIL_EXPORT int32 DAQmxWaitForNextSampleClock(TaskHandle h, float64 timeout, bool32* isLate) {
  return guarded("DAQmxWaitForNextSampleClock", [&] {
    Task& t = task_of(h);
    bool32& late = out(isLate, "isLate");
    const std::optional<std::int64_t> wait = timeout_ns(timeout, "timeout");
    if (!t.timed || t.mode != DAQmx_Val_HWTimedSinglePoint)
      throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                    fmt::format("DAQmxWaitForNextSampleClock needs hardware-timed single-point "
                                "timing.\nTask Name: {}",
                                t.name)};
    start(t, true);
    const double period = 1e9 / t.rate;
    const std::int64_t t0 = t.t0, now = mono_ns();
    const auto current =
        static_cast<std::int64_t>(std::floor(static_cast<double>(now - t0) / period));
    if (current > t.last_edge) {
      // The next edge passed before this call: the loop missed one or more clocks.
      late = 1;
      t.last_edge = current;
      return 0;
    }
    const std::int64_t edge =
        t0 + static_cast<std::int64_t>(std::llround(static_cast<double>(t.last_edge + 1) * period));
    if (wait && edge - now > *wait) {
      wait_until(now + *wait);
      throw Failure{
          DAQmxErrorOperationTimedOut,
          fmt::format("Wait for the next sample clock timed out after {} s.\nTask Name: {}",
                      timeout, t.name)};
    }
    wait_until(edge);
    t.last_edge += 1;
    late = 0;
    return 0;
  });
}

namespace {
/// The array reads: `n` samples per channel of a task of `type`, converted by `convert`, grouped
/// by channel or by scan.
template <typename T, typename Convert>
int32 read_array(const char* fn, TaskHandle h, ChanType type, int32 n, float64 timeout,
                 bool by_channel, T* array, uInt32 size, int32* read, Convert convert) {
  return guarded(fn, [&] {
    Task& t = task_of(h);
    require_type(t, type, fn);
    if (read != nullptr) *read = 0;
    std::size_t scans = 0;
    const auto raw = read_raw(t, n, timeout, scans);
    deliver(t, raw, scans, by_channel, array, size, read, convert);
    return 0;
  });
}
}  // namespace

HIL_EXPORT int32 DAQmxReadAnalogF64(TaskHandle h, int32 numSampsPerChan, float64 timeout,
                                    bool32 fillMode, float64 readArray[], uInt32 arraySizeInSamps,
                                    int32* sampsPerChanRead, bool32*) {
  return read_array("DAQmxReadAnalogF64", h, ChanType::kAi, numSampsPerChan, timeout,
                    fillMode == DAQmx_Val_GroupByChannel, readArray, arraySizeInSamps,
                    sampsPerChanRead,
                    [](const Channel& c, std::uint32_t v) { return ai_volts(c, v); });
}

// The unscaled forms: the converter's codes as the board delivers them (16-bit two's complement
// on the PCI-6221's AI; the raw form interleaves scans, 2 bytes an AI sample, 4 a counter's).
HIL_EXPORT int32 DAQmxReadBinaryI16(TaskHandle h, int32 numSampsPerChan, float64 timeout,
                                    bool32 fillMode, int16 readArray[], uInt32 arraySizeInSamps,
                                    int32* sampsPerChanRead, bool32*) {
  return read_array("DAQmxReadBinaryI16", h, ChanType::kAi, numSampsPerChan, timeout,
                    fillMode == DAQmx_Val_GroupByChannel, readArray, arraySizeInSamps,
                    sampsPerChanRead,
                    [](const Channel&, std::uint32_t v) { return static_cast<int16>(v); });
}

HIL_EXPORT int32 DAQmxReadBinaryI32(TaskHandle h, int32 numSampsPerChan, float64 timeout,
                                    bool32 fillMode, int32 readArray[], uInt32 arraySizeInSamps,
                                    int32* sampsPerChanRead, bool32*) {
  return read_array("DAQmxReadBinaryI32", h, ChanType::kAi, numSampsPerChan, timeout,
                    fillMode == DAQmx_Val_GroupByChannel, readArray, arraySizeInSamps,
                    sampsPerChanRead,
                    [](const Channel&, std::uint32_t v) { return static_cast<int32>(v); });
}

HIL_EXPORT int32 DAQmxReadRaw(TaskHandle h, int32 numSampsPerChan, float64 timeout, void* readArray,
                              uInt32 arraySizeInBytes, int32* sampsRead, int32* numBytesPerSamp,
                              bool32*) {
  return guarded("DAQmxReadRaw", [&] {
    Task& t = task_of(h);
    if (t.channels.empty() ||
        (t.channels.front().type != ChanType::kAi && t.channels.front().type != ChanType::kCi))
      require_type(t, ChanType::kAi, "DAQmxReadRaw");
    const bool ai = t.channels.front().type == ChanType::kAi;
    const uInt32 width = ai ? 2 : 4;
    if (sampsRead != nullptr) *sampsRead = 0;
    if (numBytesPerSamp != nullptr) *numBytesPerSamp = static_cast<int32>(width);
    std::size_t scans = 0;
    const auto raw = read_raw(t, numSampsPerChan, timeout, scans);
    if (readArray == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "readArray is NULL"};
    if (static_cast<std::size_t>(arraySizeInBytes) < raw.size() * width)
      throw Failure{DAQmxErrorReadBufferTooSmall,
                    fmt::format("Buffer is too small to fit read data: {} bytes for {} scans of "
                                "{} channel(s) of {} bytes.",
                                arraySizeInBytes, scans, t.channels.size(), width)};
    auto* out_bytes = static_cast<std::uint8_t*>(readArray);
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (ai) {
        const auto v = static_cast<int16>(raw[i]);
        std::memcpy(out_bytes + i * width, &v, width);
      } else {
        std::memcpy(out_bytes + i * width, &raw[i], width);
      }
    }
    if (sampsRead != nullptr) *sampsRead = static_cast<int32>(scans);
    return 0;
  });
}

namespace {
/// One value from a single-channel task of `type` (the scalar reads), converted to channel units.
template <typename T, typename Convert>
void read_scalar(TaskHandle h, ChanType type, const char* what, float64 timeout, T* value,
                 Convert convert) {
  Task& t = task_of(h);
  require_type(t, type, what);
  T& v = out(value, "value");
  if (t.channels.size() != 1)
    throw Failure{DAQmxErrorOneChanReadForMultiChanTask,
                  fmt::format("Task \"{}\" has {} channels.", t.name, t.channels.size())};
  std::size_t scans = 0;
  v = static_cast<T>(convert(t.channels[0], read_raw(t, 1, timeout, scans).at(0)));
}
}  // namespace

HIL_EXPORT int32 DAQmxReadAnalogScalarF64(TaskHandle h, float64 timeout, float64* value, bool32*) {
  return guarded("DAQmxReadAnalogScalarF64", [&] {
    read_scalar(h, ChanType::kAi, "DAQmxReadAnalogScalarF64", timeout, value, ai_volts);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadCounterF64(TaskHandle h, int32 numSampsPerChan, float64 timeout,
                                     float64 readArray[], uInt32 arraySizeInSamps,
                                     int32* sampsPerChanRead, bool32*) {
  return read_array("DAQmxReadCounterF64", h, ChanType::kCi, numSampsPerChan, timeout, true,
                    readArray, arraySizeInSamps, sampsPerChanRead, scale_counter);
}

HIL_EXPORT int32 DAQmxReadCounterF64Ex(TaskHandle h, int32 numSampsPerChan, float64 timeout,
                                       bool32 fillMode, float64 readArray[],
                                       uInt32 arraySizeInSamps, int32* sampsPerChanRead, bool32*) {
  return read_array("DAQmxReadCounterF64Ex", h, ChanType::kCi, numSampsPerChan, timeout,
                    fillMode == DAQmx_Val_GroupByChannel, readArray, arraySizeInSamps,
                    sampsPerChanRead, scale_counter);
}

HIL_EXPORT int32 DAQmxReadCounterScalarF64(TaskHandle h, float64 timeout, float64* value, bool32*) {
  return guarded("DAQmxReadCounterScalarF64", [&] {
    read_scalar(h, ChanType::kCi, "DAQmxReadCounterScalarF64", timeout, value, scale_counter);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadCounterU32(TaskHandle h, int32 numSampsPerChan, float64 timeout,
                                     uInt32 readArray[], uInt32 arraySizeInSamps,
                                     int32* sampsPerChanRead, bool32*) {
  return read_array("DAQmxReadCounterU32", h, ChanType::kCi, numSampsPerChan, timeout, true,
                    readArray, arraySizeInSamps, sampsPerChanRead,
                    [](const Channel&, std::uint32_t v) { return v; });
}

HIL_EXPORT int32 DAQmxReadCounterScalarU32(TaskHandle h, float64 timeout, uInt32* value, bool32*) {
  return guarded("DAQmxReadCounterScalarU32", [&] {
    read_scalar(h, ChanType::kCi, "DAQmxReadCounterScalarU32", timeout, value,
                [](const Channel&, std::uint32_t raw) { return raw; });
    return 0;
  });
}

namespace {
/// A channel's lines in their bit positions of the port (NI's integer format: line k is bit k).
std::uint32_t line_mask(const Channel& c) { return ((1u << c.line_count) - 1u) << c.line_lo; }
std::uint32_t digital_value(const Channel& c, std::uint32_t port) { return port & line_mask(c); }
}  // namespace

HIL_EXPORT int32 DAQmxReadDigitalU32(TaskHandle h, int32 numSampsPerChan, float64 timeout,
                                     bool32 fillMode, uInt32 readArray[], uInt32 arraySizeInSamps,
                                     int32* sampsPerChanRead, bool32*) {
  return guarded("DAQmxReadDigitalU32", [&] {
    Task& t = task_of(h);
    if (t.channels.empty() ||
        (t.channels[0].type != ChanType::kDi && t.channels[0].type != ChanType::kDo))
      throw Failure{DAQmxErrorInvalidPhysChanType,
                    fmt::format("Task \"{}\" has no digital channels.", t.name)};
    std::size_t scans = 0;
    const auto raw = read_raw(t, numSampsPerChan, timeout, scans);
    deliver(t, raw, scans, fillMode == DAQmx_Val_GroupByChannel, readArray, arraySizeInSamps,
            sampsPerChanRead, digital_value);
    return 0;
  });
}

HIL_EXPORT int32 DAQmxReadDigitalScalarU32(TaskHandle h, float64 timeout, uInt32* value,
                                           bool32* reserved) {
  int32 read = 0;
  uInt32 v = 0;
  const int32 st =
      DAQmxReadDigitalU32(h, 1, timeout, DAQmx_Val_GroupByChannel, &v, 1, &read, reserved);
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

HIL_EXPORT int32 DAQmxWriteAnalogF64(TaskHandle h, int32 numSampsPerChan, bool32 autoStart, float64,
                                     bool32 dataLayout, const float64 writeArray[],
                                     int32* sampsPerChanWritten, bool32*) {
  return guarded("DAQmxWriteAnalogF64", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kAo, "DAQmxWriteAnalogF64");
    if (writeArray == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "writeArray is NULL"};
    if (numSampsPerChan < 1)
      throw Failure{DAQmxErrorInvalidAttributeValue, "numSampsPerChan must be >= 1"};
    if (sampsPerChanWritten != nullptr) *sampsPerChanWritten = 0;
    const std::size_t width = t.channels.size(), n = static_cast<std::size_t>(numSampsPerChan);
    // On-demand and single-point tasks update the outputs once per sample, in order.
    for (std::size_t s = 0; s < n; ++s) {
      std::vector<wire::DaqChannelSpec> specs;
      for (std::size_t c = 0; c < width; ++c) {
        const double v =
            writeArray[dataLayout == DAQmx_Val_GroupByChannel ? c * n + s : s * width + c];
        const Channel& ch = t.channels[c];
        if (!(v >= ch.min - 1e-9 && v <= ch.max + 1e-9))
          throw Failure{DAQmxErrorInvalidAttributeValue,
                        fmt::format("Requested value is outside the channel's range.\nValue: "
                                    "{}\nRange: {} .. {} V\nChannel Name: {}",
                                    v, ch.min, ch.max, ch.name)};
        wire::DaqChannelSpec sp = spec_of(ch);
        sp.value = static_cast<std::uint32_t>(pci6221::code_for(v, pci6221::kAoRangeV));
        specs.push_back(sp);
      }
      write_outputs(t, specs, autoStart != 0);
      if (sampsPerChanWritten != nullptr) *sampsPerChanWritten = static_cast<int32>(s + 1);
    }
    return 0;
  });
}

HIL_EXPORT int32 DAQmxWriteAnalogScalarF64(TaskHandle h, bool32 autoStart, float64 timeout,
                                           float64 value, bool32* reserved) {
  {
    std::lock_guard lock(lib().mutex);
    const auto it = lib().tasks.find(reinterpret_cast<std::uintptr_t>(h));
    if (it != lib().tasks.end() && it->second.channels.size() > 1) {
      g_extended = fmt::format("A single-channel write was called on task \"{}\" with {} channels.",
                               it->second.name, it->second.channels.size());
      return DAQmxErrorWriteNumChansMismatch;
    }
  }
  return DAQmxWriteAnalogF64(h, 1, autoStart, timeout, DAQmx_Val_GroupByChannel, &value, nullptr,
                             reserved);
}

HIL_EXPORT int32 DAQmxWriteDigitalU32(TaskHandle h, int32 numSampsPerChan, bool32 autoStart,
                                      float64, bool32 dataLayout, const uInt32 writeArray[],
                                      int32* sampsPerChanWritten, bool32*) {
  return guarded("DAQmxWriteDigitalU32", [&] {
    Task& t = task_of(h);
    require_type(t, ChanType::kDo, "DAQmxWriteDigitalU32");
    if (writeArray == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "writeArray is NULL"};
    if (numSampsPerChan < 1)
      throw Failure{DAQmxErrorInvalidAttributeValue, "numSampsPerChan must be >= 1"};
    const std::size_t width = t.channels.size(), n = static_cast<std::size_t>(numSampsPerChan);
    for (std::size_t s = 0; s < n; ++s) {
      std::uint32_t port = 0;
      for (std::size_t c = 0; c < width; ++c) {
        const std::uint32_t v =
            writeArray[dataLayout == DAQmx_Val_GroupByChannel ? c * n + s : s * width + c];
        port |= v & line_mask(t.channels[c]);
      }
      write_outputs(t, {{.kind = ChannelKind::kDio, .value = port}}, autoStart != 0);
      if (sampsPerChanWritten != nullptr) *sampsPerChanWritten = static_cast<int32>(s + 1);
    }
    return 0;
  });
}

HIL_EXPORT int32 DAQmxWriteDigitalScalarU32(TaskHandle h, bool32 autoStart, float64 timeout,
                                            uInt32 value, bool32* reserved) {
  return DAQmxWriteDigitalU32(h, 1, autoStart, timeout, DAQmx_Val_GroupByChannel, &value, nullptr,
                              reserved);
}

// The line forms: one byte per line (0 or 1), each channel's sample taking as many bytes as the
// task's widest channel has lines (numBytesPerSamp); laid out by channel or by scan like the
// U32 forms, which they call.
namespace {
/// The task's channel count, widest channel (lines) and each channel's first line, for a
/// digital task; its status.
int32 line_shape(TaskHandle h, const char* fn, std::size_t& width, std::size_t& lines,
                 std::vector<std::uint8_t>& first_line) {
  return guarded(fn, [&] {
    const Task& t = task_of(h);
    if (t.channels.empty() ||
        (t.channels[0].type != ChanType::kDi && t.channels[0].type != ChanType::kDo))
      throw Failure{DAQmxErrorInvalidPhysChanType,
                    fmt::format("Task \"{}\" has no digital channels.", t.name)};
    width = t.channels.size();
    lines = 0;
    first_line.clear();
    for (const Channel& c : t.channels) {
      lines = std::max<std::size_t>(lines, c.line_count);
      first_line.push_back(c.line_lo);
    }
    return 0;
  });
}
}  // namespace

HIL_EXPORT int32 DAQmxReadDigitalLines(TaskHandle h, int32 numSampsPerChan, float64 timeout,
                                       bool32 fillMode, uInt8 readArray[], uInt32 arraySizeInBytes,
                                       int32* sampsPerChanRead, int32* numBytesPerSamp,
                                       bool32* reserved) {
  std::size_t width = 0, lines = 0;
  std::vector<std::uint8_t> lo;
  if (const int32 st = line_shape(h, "DAQmxReadDigitalLines", width, lines, lo); st < 0) return st;
  {
    if (numBytesPerSamp != nullptr) *numBytesPerSamp = static_cast<int32>(lines);
    // As many samples as the byte array holds (the U32 read refuses more than that).
    std::vector<uInt32> words(std::max<std::size_t>(1, arraySizeInBytes / lines));
    int32 read = 0;
    const int32 st = DAQmxReadDigitalU32(h, numSampsPerChan, timeout, fillMode, words.data(),
                                         static_cast<uInt32>(words.size()), &read, reserved);
    if (sampsPerChanRead != nullptr) *sampsPerChanRead = st < 0 ? 0 : read;
    if (st < 0) return st;
    if (readArray == nullptr && read > 0) return DAQmxErrorNULLPtrForC_Api;
    const auto n = static_cast<std::size_t>(read);
    for (std::size_t i = 0; i < n * width; ++i) {
      const std::size_t c = fillMode == DAQmx_Val_GroupByChannel ? i / n : i % width;
      for (std::size_t l = 0; l < lines; ++l)
        readArray[i * lines + l] = (words[i] >> (lo[c] + l)) & 1u;
    }
    return st;
  }
}

HIL_EXPORT int32 DAQmxWriteDigitalLines(TaskHandle h, int32 numSampsPerChan, bool32 autoStart,
                                        float64 timeout, bool32 dataLayout,
                                        const uInt8 writeArray[], int32* sampsPerChanWritten,
                                        bool32* reserved) {
  std::size_t width = 0, lines = 0;
  std::vector<std::uint8_t> lo;
  if (const int32 st = line_shape(h, "DAQmxWriteDigitalLines", width, lines, lo); st < 0) return st;
  {
    if (writeArray == nullptr || numSampsPerChan < 1) {  // DAQmxWriteDigitalU32's errors
      const uInt32 none = 0;
      return DAQmxWriteDigitalU32(h, numSampsPerChan, autoStart, timeout, dataLayout,
                                  writeArray == nullptr ? nullptr : &none, sampsPerChanWritten,
                                  reserved);
    }
    const std::size_t n = static_cast<std::size_t>(numSampsPerChan);
    std::vector<uInt32> words(n * width, 0);
    for (std::size_t i = 0; i < words.size(); ++i) {
      const std::size_t c = dataLayout == DAQmx_Val_GroupByChannel ? i / n : i % width;
      for (std::size_t l = 0; l < lines; ++l)
        words[i] |= static_cast<uInt32>(writeArray[i * lines + l] != 0) << (lo[c] + l);
    }
    return DAQmxWriteDigitalU32(h, numSampsPerChan, autoStart, timeout, dataLayout, words.data(),
                                sampsPerChanWritten, reserved);
  }
}
