// SPDX-License-Identifier: MIT
// libnidaqmx.so.1 entry points: NI's generic, variadic attribute functions
// (DAQmxGet/Set/Reset…Attribute), through which NI's Python package reaches every property.
// One table names each attribute the emulated PCI-6221 answers: its id (NI's published value),
// group, type, getter, and setter where the emulation honours a new value. An attribute not in
// the table is one the board or the emulation does not have: NI's "not supported by the device
// or not applicable to the task" (−200452), naming it. Coverage: bridge/daqmx/README.md.
#include <cstdarg>

#include "bridge/daqmx/library.hpp"
#include "protocol/pci6221_facts.hpp"

using namespace hil::daqmx;
namespace pci6221 = hil::protocol::pci6221;

namespace {

enum class Kind {
  kInt32,
  kUInt32,
  kUInt64,
  kFloat64,
  kBool32,
  kString,
  kFloat64Array,
  kInt32Array
};
enum class Group {
  kSystem,
  kDevice,
  kPhysicalChan,
  kTask,
  kChannel,
  kTiming,
  kTrigger,
  kRead,
  kWrite,
  kExportedSignal,
};

const char* group_name(Group g) {
  switch (g) {
    case Group::kSystem:
      return "system";
    case Group::kDevice:
      return "device";
    case Group::kPhysicalChan:
      return "physical channel";
    case Group::kTask:
      return "task";
    case Group::kChannel:
      return "channel";
    case Group::kTiming:
      return "timing";
    case Group::kTrigger:
      return "trigger";
    case Group::kRead:
      return "read";
    case Group::kWrite:
      return "write";
    case Group::kExportedSignal:
      return "exported signal";
  }
  return "?";
}

/// One attribute's value, in the member its Kind names.
struct Value {
  std::int64_t i = 0;  ///< int32, uInt32, uInt64, bool32
  double f = 0;
  std::string s;
  std::vector<double> fa;
  std::vector<int32> ia;
};
Value of_int(std::int64_t v) {
  Value x;
  x.i = v;
  return x;
}
Value of_float(double v) {
  Value x;
  x.f = v;
  return x;
}
Value of_string(std::string v) {
  Value x;
  x.s = std::move(v);
  return x;
}

/// What a call names: the device (device and physical-channel attributes), the physical
/// channel, the task, and the one channel a channel attribute is read or set on.
struct Target {
  const hil::protocol::wire::BoardInfo* board = nullptr;
  std::string physical;  ///< "ai3", "port0", "ctr1" (physical-channel attributes)
  Task* task = nullptr;
  Channel* channel = nullptr;
};

/// Which channels a channel attribute applies to (std::nullopt: any).
using Applies = std::optional<ChanType>;

struct Attribute {
  int32 id;
  const char* name;
  Group group;
  Kind kind;
  Applies applies;
  Value (*get)(const Target&);
  void (*set)(Target&, const Value&);  ///< nullptr: read-only
};

Task& task(const Target& t) { return *t.task; }
Channel& chan(const Target& t) { return *t.channel; }

void not_running(const Target& t, const char* name) {
  if (t.task->running)
    throw Failure{DAQmxErrorCannotSetPropertyWhenTaskRunning,
                  fmt::format("Specified property cannot be set while the task is running.\n"
                              "Property: {}\nTask Name: {}",
                              name, t.task->name)};
}

[[noreturn]] void bad_value(const char* property, const std::string& value,
                            const std::string& choices) {
  throw Failure{DAQmxErrorInvalidAttributeValue,
                fmt::format("Requested value is not a supported value for this property.\n"
                            "Property: {}\nRequested Value: {}\nYou can select: {}",
                            property, value, choices)};
}

void one_of(const char* property, std::int64_t v,
            std::initializer_list<std::pair<int32, const char*>> ok) {
  std::string names;
  for (const auto& [value, name] : ok) {
    if (v == value) return;
    names += fmt::format("{}{} ({})", names.empty() ? "" : ", ", name, value);
  }
  bad_value(property, std::to_string(v), names);
}

/// The AI range that holds [min, max] (AI.Max / AI.Min), or −200077 listing the board's.
std::uint8_t ai_range(double min, double max, const char* property) {
  if (!(min < max))
    throw Failure{
        DAQmxErrorMinNotLessThanMax,
        fmt::format("Minimum is not less than maximum.\nMinimum: {}\nMaximum: {}", min, max)};
  const auto r = pci6221::ai_range_for(min, max);
  if (!r)
    bad_value(property, fmt::format("{} .. {} V", min, max),
              "within -10 .. 10 V (ranges ±10, ±5, ±1, ±0.2 V)");
  return *r;
}

void set_ai_limits(Channel& c, double min, double max, const char* property) {
  c.range = ai_range(min, max, property);
  c.min = min;
  c.max = max;
}

void set_ao_limits(Channel& c, double min, double max, const char* property) {
  if (!(min < max))
    throw Failure{
        DAQmxErrorMinNotLessThanMax,
        fmt::format("Minimum is not less than maximum.\nMinimum: {}\nMaximum: {}", min, max)};
  if (min < -pci6221::kAoRangeV || max > pci6221::kAoRangeV)
    bad_value(property, fmt::format("{} .. {} V", min, max), "within -10 .. 10 V");
  c.min = min;
  c.max = max;
}

void set_ai_terminal(Channel& c, std::int64_t v) {
  one_of("AI.TermCfg", v,
         {{DAQmx_Val_Cfg_Default, "DAQmx_Val_Cfg_Default"},
          {DAQmx_Val_RSE, "DAQmx_Val_RSE"},
          {DAQmx_Val_NRSE, "DAQmx_Val_NRSE"},
          {DAQmx_Val_Diff, "DAQmx_Val_Diff"}});
  if (v == DAQmx_Val_Diff && c.index >= 8)
    bad_value("AI.TermCfg", "DAQmx_Val_Diff",
              fmt::format("DAQmx_Val_RSE or DAQmx_Val_NRSE (ai{} is the negative input of the "
                          "differential pair ai{}/ai{})",
                          c.index, c.index - 8, c.index));
  c.terminal = v == DAQmx_Val_NRSE   ? AiTerminal::kNrse
               : v == DAQmx_Val_Diff ? AiTerminal::kDiff
                                     : AiTerminal::kRse;
  c.terminal_config = static_cast<int32>(v);
}

int32 ai_terminal_config(const Channel& c) {
  return c.terminal == AiTerminal::kNrse   ? DAQmx_Val_NRSE
         : c.terminal == AiTerminal::kDiff ? DAQmx_Val_Diff
                                           : DAQmx_Val_RSE;
}

/// The encoder terminal attributes: /DevN/PFIk.
Value get_term(const Target& t, int which) {
  return of_string(fmt::format("/{}/PFI{}", chan(t).device, chan(t).pfi[which]));
}

std::uint32_t raw_width(const Task& t) {  // bytes of one raw sample (DAQmx_Read_RawDataWidth)
  if (t.channels.empty()) return 0;
  switch (t.channels.front().type) {
    case ChanType::kAi:
    case ChanType::kAo:
      return 2;  // 16-bit converters
    default:
      return 4;  // 32-bit counters, port 0 as a 32-bit word
  }
}

/// The task's widest digital channel (lines): DAQmxRead/WriteDigitalLines' bytes per sample.
std::int64_t widest(const Task& t) {
  std::int64_t n = 0;
  for (const Channel& c : t.channels)
    if (c.type == ChanType::kDi || c.type == ChanType::kDo)
      n = std::max<std::int64_t>(n, c.line_count);
  if (n == 0)
    throw Failure{
        DAQmxErrorAttributeNotSupportedInTaskContext,
        fmt::format("The property applies to digital line channels; task \"{}\" has none.",
                    t.name)};
  return n;
}

/// The device's terminals a task can name (the PFI lines and the internal signals the library
/// accepts as a sample clock source).
std::string terminals(const std::string& device) {
  std::string s;
  for (int i = 0; i < pci6221::kPfiLines; ++i)
    s += fmt::format("{}/{}/PFI{}", i ? ", " : "", device, i);
  for (const char* signal : {"ai/SampleClock", "ai/StartTrigger", "ao/SampleClock", "ctr0Source",
                             "ctr0Gate", "ctr0InternalOutput", "ctr1Source", "ctr1Gate",
                             "ctr1InternalOutput", "20MHzTimebase", "100kHzTimebase"})
    s += fmt::format(", /{}/{}", device, signal);
  return s;
}

/// The physical channel's kind and index ("ai", 3) on the named board.
std::pair<std::string, int> physical_parts(const Target& t) {
  std::size_t i = t.physical.size();
  while (i > 0 && std::isdigit(static_cast<unsigned char>(t.physical[i - 1])) != 0) --i;
  const std::string kind = t.physical.substr(0, i);
  const int index = i < t.physical.size() ? std::stoi(t.physical.substr(i)) : -1;
  return {kind, index};
}

Value trigger_none(const Target&) { return of_int(DAQmx_Val_None); }
void trigger_set(Target&, const Value& v) {
  if (v.i != DAQmx_Val_None)
    bad_value("Trigger.Type", std::to_string(v.i),
              "DAQmx_Val_None (10230): the emulated board starts a task at DAQmxStartTask; "
              "triggers are not emulated");
}
Value export_none(const Target&) { return of_string(""); }
void export_set(Target&, const Value& v) {
  if (!v.s.empty())
    throw Failure{
        DAQmxErrorAttributeNotSupportedInTaskContext,
        fmt::format("Exporting signals to terminals is not emulated (requested: {}).", v.s)};
}

[[noreturn]] Value unbuffered_output(const Target& t) {
  throw Failure{DAQmxErrorGetPropertyNotOutputBufferedTask,
                fmt::format("The property applies to buffered output; task \"{}\" writes on demand "
                            "or single point (buffered output is not emulated).",
                            task(t).name)};
}

// clang-format off
const Attribute kAttributes[] = {
  // --- system ---
  {DAQmx_Sys_DevNames, "DAQmx_Sys_DevNames", Group::kSystem, Kind::kString, {},
   [](const Target&) {
     std::string s;
     for (const auto& b : boards()) s += (s.empty() ? "" : ", ") + b.name;
     return of_string(s);
   }, nullptr},
  {DAQmx_Sys_GlobalChans, "DAQmx_Sys_GlobalChans", Group::kSystem, Kind::kString, {},
   [](const Target&) { return of_string(""); }, nullptr},
  {DAQmx_Sys_Scales, "DAQmx_Sys_Scales", Group::kSystem, Kind::kString, {},
   [](const Target&) { return of_string(""); }, nullptr},
  {DAQmx_Sys_Tasks, "DAQmx_Sys_Tasks", Group::kSystem, Kind::kString, {},
   [](const Target&) { return of_string(""); }, nullptr},  // saved tasks (MAX): none
  // The emulated driver reports itself as NI-DAQmx 25.5.0 (docs/references/devices.md §3.6).
  {DAQmx_Sys_NIDAQMajorVersion, "DAQmx_Sys_NIDAQMajorVersion", Group::kSystem, Kind::kUInt32, {},
   [](const Target&) { return of_int(kNidaqMajor); }, nullptr},
  {DAQmx_Sys_NIDAQMinorVersion, "DAQmx_Sys_NIDAQMinorVersion", Group::kSystem, Kind::kUInt32, {},
   [](const Target&) { return of_int(kNidaqMinor); }, nullptr},
  {DAQmx_Sys_NIDAQUpdateVersion, "DAQmx_Sys_NIDAQUpdateVersion", Group::kSystem, Kind::kUInt32, {},
   [](const Target&) { return of_int(kNidaqUpdate); }, nullptr},

  // --- device: the PCI-6221 (docs/references/devices.md §3.1) ---
  {DAQmx_Dev_IsSimulated, "DAQmx_Dev_IsSimulated", Group::kDevice, Kind::kBool32, {},
   [](const Target&) { return of_int(0); }, nullptr},  // it answers as the real board
  {DAQmx_Dev_ProductCategory, "DAQmx_Dev_ProductCategory", Group::kDevice, Kind::kInt32, {},
   [](const Target&) { return of_int(DAQmx_Val_MSeriesDAQ); }, nullptr},
  {DAQmx_Dev_ProductType, "DAQmx_Dev_ProductType", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(t.board->product_type); }, nullptr},
  {DAQmx_Dev_ProductNum, "DAQmx_Dev_ProductNum", Group::kDevice, Kind::kUInt32, {},
   [](const Target&) { return of_int(pci6221::kPciDeviceId); }, nullptr},
  {DAQmx_Dev_SerialNum, "DAQmx_Dev_SerialNum", Group::kDevice, Kind::kUInt32, {},
   [](const Target& t) { return of_int(t.board->serial_number); }, nullptr},
  {DAQmx_Dev_BusType, "DAQmx_Dev_BusType", Group::kDevice, Kind::kInt32, {},
   [](const Target&) { return of_int(DAQmx_Val_PCI); }, nullptr},
  {DAQmx_Dev_AI_PhysicalChans, "DAQmx_Dev_AI_PhysicalChans", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(list_of(t.board->name, "ai", pci6221::kAiChannels)); }, nullptr},
  {DAQmx_Dev_AI_SupportedMeasTypes, "DAQmx_Dev_AI_SupportedMeasTypes", Group::kDevice, Kind::kInt32Array, {},
   [](const Target&) { Value v; v.ia = {DAQmx_Val_Voltage}; return v; }, nullptr},
  // 250 kS/s, one channel or the aggregate of several (one converter, multiplexed).
  {DAQmx_Dev_AI_MaxSingleChanRate, "DAQmx_Dev_AI_MaxSingleChanRate", Group::kDevice, Kind::kFloat64, {},
   [](const Target&) { return of_float(250e3); }, nullptr},
  {DAQmx_Dev_AI_MaxMultiChanRate, "DAQmx_Dev_AI_MaxMultiChanRate", Group::kDevice, Kind::kFloat64, {},
   [](const Target&) { return of_float(250e3); }, nullptr},
  {DAQmx_Dev_AI_MinRate, "DAQmx_Dev_AI_MinRate", Group::kDevice, Kind::kFloat64, {},
   [](const Target&) { return of_float(100e3 / 4294967296.0); }, nullptr},
  {DAQmx_Dev_AI_SimultaneousSamplingSupported, "DAQmx_Dev_AI_SimultaneousSamplingSupported",
   Group::kDevice, Kind::kBool32, {}, [](const Target&) { return of_int(0); }, nullptr},
  {DAQmx_Dev_AI_VoltageRngs, "DAQmx_Dev_AI_VoltageRngs", Group::kDevice, Kind::kFloat64Array, {},
   [](const Target&) {
     Value v;
     for (const double r : pci6221::kAiRangesV) {
       v.fa.push_back(-r);
       v.fa.push_back(r);
     }
     return v;
   }, nullptr},
  {DAQmx_Dev_AO_PhysicalChans, "DAQmx_Dev_AO_PhysicalChans", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(list_of(t.board->name, "ao", pci6221::kAoChannels)); }, nullptr},
  {DAQmx_Dev_AO_SupportedOutputTypes, "DAQmx_Dev_AO_SupportedOutputTypes", Group::kDevice, Kind::kInt32Array, {},
   [](const Target&) { Value v; v.ia = {DAQmx_Val_Voltage}; return v; }, nullptr},
  {DAQmx_Dev_AO_VoltageRngs, "DAQmx_Dev_AO_VoltageRngs", Group::kDevice, Kind::kFloat64Array, {},
   [](const Target&) { Value v; v.fa = {-pci6221::kAoRangeV, pci6221::kAoRangeV}; return v; }, nullptr},
  {DAQmx_Dev_DI_Lines, "DAQmx_Dev_DI_Lines", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(list_of(t.board->name, "port0/line", pci6221::kDioLines)); }, nullptr},
  {DAQmx_Dev_DO_Lines, "DAQmx_Dev_DO_Lines", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(list_of(t.board->name, "port0/line", pci6221::kDioLines)); }, nullptr},
  {DAQmx_Dev_DI_Ports, "DAQmx_Dev_DI_Ports", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(t.board->name + "/port0"); }, nullptr},
  {DAQmx_Dev_DO_Ports, "DAQmx_Dev_DO_Ports", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(t.board->name + "/port0"); }, nullptr},
  {DAQmx_Dev_CI_PhysicalChans, "DAQmx_Dev_CI_PhysicalChans", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(list_of(t.board->name, "ctr", pci6221::kCounters)); }, nullptr},
  {DAQmx_Dev_CI_SupportedMeasTypes, "DAQmx_Dev_CI_SupportedMeasTypes", Group::kDevice, Kind::kInt32Array, {},
   [](const Target&) {
     Value v;
     v.ia = {DAQmx_Val_CountEdges, DAQmx_Val_Position_AngEncoder, DAQmx_Val_Position_LinEncoder};
     return v;
   }, nullptr},
  {DAQmx_Dev_CI_MaxSize, "DAQmx_Dev_CI_MaxSize", Group::kDevice, Kind::kUInt32, {},
   [](const Target&) { return of_int(32); }, nullptr},  // 32-bit counters
  {DAQmx_Dev_CI_MaxTimebase, "DAQmx_Dev_CI_MaxTimebase", Group::kDevice, Kind::kFloat64, {},
   [](const Target&) { return of_float(80e6); }, nullptr},  // the 80 MHz timebase
  {DAQmx_Dev_CO_PhysicalChans, "DAQmx_Dev_CO_PhysicalChans", Group::kDevice, Kind::kString, {},
   [](const Target&) { return of_string(""); }, nullptr},  // counter output is not emulated
  {DAQmx_Dev_Terminals, "DAQmx_Dev_Terminals", Group::kDevice, Kind::kString, {},
   [](const Target& t) { return of_string(terminals(t.board->name)); }, nullptr},
  {DAQmx_Dev_AnlgTrigSupported, "DAQmx_Dev_AnlgTrigSupported", Group::kDevice, Kind::kBool32, {},
   [](const Target&) { return of_int(0); }, nullptr},
  {DAQmx_Dev_DigTrigSupported, "DAQmx_Dev_DigTrigSupported", Group::kDevice, Kind::kBool32, {},
   [](const Target&) { return of_int(0); }, nullptr},  // triggers are not emulated

  // --- physical channel ---
  {DAQmx_PhysicalChan_AI_SupportedMeasTypes, "DAQmx_PhysicalChan_AI_SupportedMeasTypes",
   Group::kPhysicalChan, Kind::kInt32Array, ChanType::kAi,
   [](const Target&) { Value v; v.ia = {DAQmx_Val_Voltage}; return v; }, nullptr},
  // ai0..ai7 are the positive inputs of the differential pairs; ai8..ai15 their negatives.
  {DAQmx_PhysicalChan_AI_TermCfgs, "DAQmx_PhysicalChan_AI_TermCfgs", Group::kPhysicalChan,
   Kind::kInt32, ChanType::kAi,
   [](const Target& t) {
     const int bits = DAQmx_Val_Bit_TermCfg_RSE | DAQmx_Val_Bit_TermCfg_NRSE;
     return of_int(physical_parts(t).second < 8 ? bits | DAQmx_Val_Bit_TermCfg_Diff : bits);
   }, nullptr},
  {DAQmx_PhysicalChan_AO_SupportedOutputTypes, "DAQmx_PhysicalChan_AO_SupportedOutputTypes",
   Group::kPhysicalChan, Kind::kInt32Array, ChanType::kAo,
   [](const Target&) { Value v; v.ia = {DAQmx_Val_Voltage}; return v; }, nullptr},
  {DAQmx_PhysicalChan_AO_TermCfgs, "DAQmx_PhysicalChan_AO_TermCfgs", Group::kPhysicalChan,
   Kind::kInt32, ChanType::kAo,
   [](const Target&) { return of_int(DAQmx_Val_Bit_TermCfg_RSE); }, nullptr},
  {DAQmx_PhysicalChan_DI_PortWidth, "DAQmx_PhysicalChan_DI_PortWidth", Group::kPhysicalChan,
   Kind::kUInt32, ChanType::kDi, [](const Target&) { return of_int(pci6221::kDioLines); }, nullptr},
  {DAQmx_PhysicalChan_DO_PortWidth, "DAQmx_PhysicalChan_DO_PortWidth", Group::kPhysicalChan,
   Kind::kUInt32, ChanType::kDo, [](const Target&) { return of_int(pci6221::kDioLines); }, nullptr},
  {DAQmx_PhysicalChan_CI_SupportedMeasTypes, "DAQmx_PhysicalChan_CI_SupportedMeasTypes",
   Group::kPhysicalChan, Kind::kInt32Array, ChanType::kCi,
   [](const Target&) {
     Value v;
     v.ia = {DAQmx_Val_CountEdges, DAQmx_Val_Position_AngEncoder, DAQmx_Val_Position_LinEncoder};
     return v;
   }, nullptr},

  // --- task ---
  {DAQmx_Task_Name, "DAQmx_Task_Name", Group::kTask, Kind::kString, {},
   [](const Target& t) { return of_string(task(t).name); }, nullptr},
  {DAQmx_Task_Channels, "DAQmx_Task_Channels", Group::kTask, Kind::kString, {},
   [](const Target& t) { return of_string(channel_names(task(t))); }, nullptr},
  {DAQmx_Task_NumChans, "DAQmx_Task_NumChans", Group::kTask, Kind::kUInt32, {},
   [](const Target& t) { return of_int(static_cast<std::int64_t>(task(t).channels.size())); }, nullptr},
  {DAQmx_Task_Devices, "DAQmx_Task_Devices", Group::kTask, Kind::kString, {},
   [](const Target& t) {
     return of_string(task(t).channels.empty() ? "" : task(t).channels.front().device);
   }, nullptr},
  {DAQmx_Task_NumDevices, "DAQmx_Task_NumDevices", Group::kTask, Kind::kUInt32, {},
   [](const Target& t) { return of_int(task(t).channels.empty() ? 0 : 1); }, nullptr},
  {DAQmx_Task_Complete, "DAQmx_Task_Complete", Group::kTask, Kind::kBool32, {},
   [](const Target& t) { return of_int(is_done(task(t)) ? 1 : 0); }, nullptr},

  // --- channel ---
  {DAQmx_ChanType, "DAQmx_ChanType", Group::kChannel, Kind::kInt32, {},
   [](const Target& t) {
     static constexpr int32 kTypes[] = {DAQmx_Val_AI, DAQmx_Val_AO, DAQmx_Val_CI, DAQmx_Val_DI,
                                        DAQmx_Val_DO};
     return of_int(kTypes[static_cast<int>(chan(t).type)]);
   }, nullptr},
  {DAQmx_PhysicalChanName, "DAQmx_PhysicalChanName", Group::kChannel, Kind::kString, {},
   [](const Target& t) { return of_string(chan(t).physical); }, nullptr},
  {DAQmx_ChanDescr, "DAQmx_ChanDescr", Group::kChannel, Kind::kString, {},
   [](const Target& t) { return of_string(chan(t).description); },
   [](Target& t, const Value& v) { chan(t).description = v.s; }},
  {DAQmx_ChanIsGlobal, "DAQmx_ChanIsGlobal", Group::kChannel, Kind::kBool32, {},
   [](const Target&) { return of_int(0); }, nullptr},
  {DAQmx_AI_MeasType, "DAQmx_AI_MeasType", Group::kChannel, Kind::kInt32, ChanType::kAi,
   [](const Target&) { return of_int(DAQmx_Val_Voltage); }, nullptr},
  {DAQmx_AI_Voltage_Units, "DAQmx_AI_Voltage_Units", Group::kChannel, Kind::kInt32, ChanType::kAi,
   [](const Target&) { return of_int(DAQmx_Val_Volts); },
   [](Target&, const Value& v) { one_of("AI.Voltage.Units", v.i, {{DAQmx_Val_Volts, "DAQmx_Val_Volts"}}); }},
  {DAQmx_AI_Max, "DAQmx_AI_Max", Group::kChannel, Kind::kFloat64, ChanType::kAi,
   [](const Target& t) { return of_float(chan(t).max); },
   [](Target& t, const Value& v) { set_ai_limits(chan(t), chan(t).min, v.f, "AI.Max"); }},
  {DAQmx_AI_Min, "DAQmx_AI_Min", Group::kChannel, Kind::kFloat64, ChanType::kAi,
   [](const Target& t) { return of_float(chan(t).min); },
   [](Target& t, const Value& v) { set_ai_limits(chan(t), v.f, chan(t).max, "AI.Min"); }},
  {DAQmx_AI_Rng_High, "DAQmx_AI_Rng_High", Group::kChannel, Kind::kFloat64, ChanType::kAi,
   [](const Target& t) { return of_float(pci6221::kAiRangesV[chan(t).range]); },
   [](Target& t, const Value& v) { chan(t).range = ai_range(-v.f, v.f, "AI.Rng.High"); }},
  {DAQmx_AI_Rng_Low, "DAQmx_AI_Rng_Low", Group::kChannel, Kind::kFloat64, ChanType::kAi,
   [](const Target& t) { return of_float(-pci6221::kAiRangesV[chan(t).range]); },
   [](Target& t, const Value& v) { chan(t).range = ai_range(v.f, -v.f, "AI.Rng.Low"); }},
  {DAQmx_AI_TermCfg, "DAQmx_AI_TermCfg", Group::kChannel, Kind::kInt32, ChanType::kAi,
   [](const Target& t) { return of_int(ai_terminal_config(chan(t))); },
   [](Target& t, const Value& v) { set_ai_terminal(chan(t), v.i); }},
  {DAQmx_AI_Resolution, "DAQmx_AI_Resolution", Group::kChannel, Kind::kFloat64, ChanType::kAi,
   [](const Target&) { return of_float(16); }, nullptr},
  {DAQmx_AI_ResolutionUnits, "DAQmx_AI_ResolutionUnits", Group::kChannel, Kind::kInt32, ChanType::kAi,
   [](const Target&) { return of_int(DAQmx_Val_Bits); }, nullptr},
  {DAQmx_AO_OutputType, "DAQmx_AO_OutputType", Group::kChannel, Kind::kInt32, ChanType::kAo,
   [](const Target&) { return of_int(DAQmx_Val_Voltage); }, nullptr},
  {DAQmx_AO_Voltage_Units, "DAQmx_AO_Voltage_Units", Group::kChannel, Kind::kInt32, ChanType::kAo,
   [](const Target&) { return of_int(DAQmx_Val_Volts); },
   [](Target&, const Value& v) { one_of("AO.Voltage.Units", v.i, {{DAQmx_Val_Volts, "DAQmx_Val_Volts"}}); }},
  {DAQmx_AO_Max, "DAQmx_AO_Max", Group::kChannel, Kind::kFloat64, ChanType::kAo,
   [](const Target& t) { return of_float(chan(t).max); },
   [](Target& t, const Value& v) { set_ao_limits(chan(t), chan(t).min, v.f, "AO.Max"); }},
  {DAQmx_AO_Min, "DAQmx_AO_Min", Group::kChannel, Kind::kFloat64, ChanType::kAo,
   [](const Target& t) { return of_float(chan(t).min); },
   [](Target& t, const Value& v) { set_ao_limits(chan(t), v.f, chan(t).max, "AO.Min"); }},
  {DAQmx_AO_TermCfg, "DAQmx_AO_TermCfg", Group::kChannel, Kind::kInt32, ChanType::kAo,
   [](const Target&) { return of_int(DAQmx_Val_RSE); },
   [](Target&, const Value& v) { one_of("AO.TermCfg", v.i, {{DAQmx_Val_RSE, "DAQmx_Val_RSE"}}); }},
  {DAQmx_AO_DAC_Rng_High, "DAQmx_AO_DAC_Rng_High", Group::kChannel, Kind::kFloat64, ChanType::kAo,
   [](const Target&) { return of_float(pci6221::kAoRangeV); }, nullptr},
  {DAQmx_AO_DAC_Rng_Low, "DAQmx_AO_DAC_Rng_Low", Group::kChannel, Kind::kFloat64, ChanType::kAo,
   [](const Target&) { return of_float(-pci6221::kAoRangeV); }, nullptr},
  {DAQmx_AO_Resolution, "DAQmx_AO_Resolution", Group::kChannel, Kind::kFloat64, ChanType::kAo,
   [](const Target&) { return of_float(16); }, nullptr},
  {DAQmx_CI_MeasType, "DAQmx_CI_MeasType", Group::kChannel, Kind::kInt32, ChanType::kCi,
   [](const Target& t) {
     return of_int(chan(t).ci == CiKind::kEdges     ? DAQmx_Val_CountEdges
                   : chan(t).ci == CiKind::kAngular ? DAQmx_Val_Position_AngEncoder
                                                    : DAQmx_Val_Position_LinEncoder);
   }, nullptr},
  {DAQmx_CI_Encoder_DecodingType, "DAQmx_CI_Encoder_DecodingType", Group::kChannel, Kind::kInt32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).decoding); },
   [](Target& t, const Value& v) {
     one_of("CI.Encoder.DecodingType", v.i,
            {{DAQmx_Val_X1, "DAQmx_Val_X1"}, {DAQmx_Val_X2, "DAQmx_Val_X2"},
             {DAQmx_Val_X4, "DAQmx_Val_X4"}, {DAQmx_Val_TwoPulseCounting, "DAQmx_Val_TwoPulseCounting"}});
     chan(t).decoding = static_cast<int32>(v.i);
   }},
  {DAQmx_CI_Encoder_AInputTerm, "DAQmx_CI_Encoder_AInputTerm", Group::kChannel, Kind::kString, ChanType::kCi,
   [](const Target& t) { return get_term(t, 0); },
   [](Target& t, const Value& v) { chan(t).pfi[0] = parse_pfi(v.s.c_str(), chan(t).device); }},
  {DAQmx_CI_Encoder_BInputTerm, "DAQmx_CI_Encoder_BInputTerm", Group::kChannel, Kind::kString, ChanType::kCi,
   [](const Target& t) { return get_term(t, 1); },
   [](Target& t, const Value& v) { chan(t).pfi[1] = parse_pfi(v.s.c_str(), chan(t).device); }},
  {DAQmx_CI_Encoder_ZInputTerm, "DAQmx_CI_Encoder_ZInputTerm", Group::kChannel, Kind::kString, ChanType::kCi,
   [](const Target& t) { return get_term(t, 2); },
   [](Target& t, const Value& v) { chan(t).pfi[2] = parse_pfi(v.s.c_str(), chan(t).device); }},
  {DAQmx_CI_Encoder_ZIndexEnable, "DAQmx_CI_Encoder_ZIndexEnable", Group::kChannel, Kind::kBool32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).z_enable ? 1 : 0); },
   [](Target& t, const Value& v) { chan(t).z_enable = v.i != 0; }},
  {DAQmx_CI_Encoder_ZIndexVal, "DAQmx_CI_Encoder_ZIndexVal", Group::kChannel, Kind::kFloat64, ChanType::kCi,
   [](const Target& t) { return of_float(chan(t).z_value); },
   [](Target& t, const Value& v) { chan(t).z_value = v.f; }},
  {DAQmx_CI_Encoder_ZIndexPhase, "DAQmx_CI_Encoder_ZIndexPhase", Group::kChannel, Kind::kInt32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).z_phase); },
   [](Target& t, const Value& v) {
     one_of("CI.Encoder.ZIndexPhase", v.i,
            {{DAQmx_Val_AHighBHigh, "DAQmx_Val_AHighBHigh"}, {DAQmx_Val_AHighBLow, "DAQmx_Val_AHighBLow"},
             {DAQmx_Val_ALowBHigh, "DAQmx_Val_ALowBHigh"}, {DAQmx_Val_ALowBLow, "DAQmx_Val_ALowBLow"}});
     chan(t).z_phase = static_cast<int32>(v.i);
   }},
  {DAQmx_CI_AngEncoder_Units, "DAQmx_CI_AngEncoder_Units", Group::kChannel, Kind::kInt32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).units); },
   [](Target& t, const Value& v) {
     one_of("CI.AngEncoder.Units", v.i,
            {{DAQmx_Val_Degrees, "DAQmx_Val_Degrees"}, {DAQmx_Val_Radians, "DAQmx_Val_Radians"},
             {DAQmx_Val_Ticks, "DAQmx_Val_Ticks"}});
     chan(t).units = static_cast<int32>(v.i);
   }},
  {DAQmx_CI_AngEncoder_PulsesPerRev, "DAQmx_CI_AngEncoder_PulsesPerRev", Group::kChannel, Kind::kUInt32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).pulses_per_rev); },
   [](Target& t, const Value& v) {
     if (v.i < 1) bad_value("CI.AngEncoder.PulsesPerRev", std::to_string(v.i), "1 or more");
     chan(t).pulses_per_rev = static_cast<uInt32>(v.i);
   }},
  {DAQmx_CI_AngEncoder_InitialAngle, "DAQmx_CI_AngEncoder_InitialAngle", Group::kChannel, Kind::kFloat64, ChanType::kCi,
   [](const Target& t) { return of_float(chan(t).initial); },
   [](Target& t, const Value& v) { chan(t).initial = v.f; }},
  {DAQmx_CI_LinEncoder_Units, "DAQmx_CI_LinEncoder_Units", Group::kChannel, Kind::kInt32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).units); },
   [](Target& t, const Value& v) {
     one_of("CI.LinEncoder.Units", v.i,
            {{DAQmx_Val_Meters, "DAQmx_Val_Meters"}, {DAQmx_Val_Inches, "DAQmx_Val_Inches"},
             {DAQmx_Val_Ticks, "DAQmx_Val_Ticks"}});
     chan(t).units = static_cast<int32>(v.i);
   }},
  {DAQmx_CI_LinEncoder_DistPerPulse, "DAQmx_CI_LinEncoder_DistPerPulse", Group::kChannel, Kind::kFloat64, ChanType::kCi,
   [](const Target& t) { return of_float(chan(t).dist_per_pulse); },
   [](Target& t, const Value& v) {
     if (!(v.f > 0)) bad_value("CI.LinEncoder.DistPerPulse", fmt::format("{}", v.f), "more than 0");
     chan(t).dist_per_pulse = v.f;
   }},
  {DAQmx_CI_LinEncoder_InitialPos, "DAQmx_CI_LinEncoder_InitialPos", Group::kChannel, Kind::kFloat64, ChanType::kCi,
   [](const Target& t) { return of_float(chan(t).initial); },
   [](Target& t, const Value& v) { chan(t).initial = v.f; }},
  {DAQmx_CI_CountEdges_ActiveEdge, "DAQmx_CI_CountEdges_ActiveEdge", Group::kChannel, Kind::kInt32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).edge); },
   [](Target& t, const Value& v) {
     one_of("CI.CountEdges.ActiveEdge", v.i,
            {{DAQmx_Val_Rising, "DAQmx_Val_Rising"}, {DAQmx_Val_Falling, "DAQmx_Val_Falling"}});
     chan(t).edge = static_cast<int32>(v.i);
   }},
  {DAQmx_CI_CountEdges_Dir, "DAQmx_CI_CountEdges_Dir", Group::kChannel, Kind::kInt32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).direction); },
   [](Target& t, const Value& v) {
     one_of("CI.CountEdges.Dir", v.i,
            {{DAQmx_Val_CountUp, "DAQmx_Val_CountUp"}, {DAQmx_Val_CountDown, "DAQmx_Val_CountDown"},
             {DAQmx_Val_ExtControlled, "DAQmx_Val_ExtControlled"}});
     chan(t).direction = static_cast<int32>(v.i);
   }},
  {DAQmx_CI_CountEdges_InitialCnt, "DAQmx_CI_CountEdges_InitialCnt", Group::kChannel, Kind::kUInt32, ChanType::kCi,
   [](const Target& t) { return of_int(chan(t).initial_count); },
   [](Target& t, const Value& v) { chan(t).initial_count = static_cast<uInt32>(v.i); }},
  {DAQmx_DI_NumLines, "DAQmx_DI_NumLines", Group::kChannel, Kind::kUInt32, ChanType::kDi,
   [](const Target& t) { return of_int(chan(t).line_count); }, nullptr},
  {DAQmx_DO_NumLines, "DAQmx_DO_NumLines", Group::kChannel, Kind::kUInt32, ChanType::kDo,
   [](const Target& t) { return of_int(chan(t).line_count); }, nullptr},

  // --- timing: what DAQmxCfgSampClkTiming sets, one property at a time (its checks) ---
  {DAQmx_SampTimingType, "DAQmx_SampTimingType", Group::kTiming, Kind::kInt32, {},
   [](const Target& t) { return of_int(task(t).timed ? DAQmx_Val_SampClk : DAQmx_Val_OnDemand); },
   [](Target& t, const Value& v) {
     one_of("SampTimingType", v.i,
            {{DAQmx_Val_OnDemand, "DAQmx_Val_OnDemand"}, {DAQmx_Val_SampClk, "DAQmx_Val_SampClk"}});
     Task& k = task(t);
     if (v.i == DAQmx_Val_OnDemand) {
       k.timed = false;
     } else if (!k.timed) {
       if (k.rate <= 0)
         bad_value("SampTimingType", "DAQmx_Val_SampClk",
                   "DAQmx_Val_SampClk once DAQmx_SampClk_Rate is set (this task has no rate yet)");
       set_sample_clock(k, k.source, k.rate, k.edge, k.mode, k.samples, false);
     }
   }},
  {DAQmx_SampQuant_SampMode, "DAQmx_SampQuant_SampMode", Group::kTiming, Kind::kInt32, {},
   [](const Target& t) {
     if (!task(t).timed)
       throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                     fmt::format("Task \"{}\" is on demand (no sample clock).", task(t).name)};
     return of_int(task(t).mode);
   },
   [](Target& t, const Value& v) {
     Task& k = task(t);
     set_sample_clock(k, k.source, k.rate, k.edge, static_cast<int32>(v.i), k.samples, false);
   }},
  {DAQmx_SampQuant_SampPerChan, "DAQmx_SampQuant_SampPerChan", Group::kTiming, Kind::kUInt64, {},
   [](const Target& t) { return of_int(static_cast<std::int64_t>(task(t).samples)); },
   [](Target& t, const Value& v) {
     Task& k = task(t);
     set_sample_clock(k, k.source, k.rate, k.edge, k.mode, static_cast<uInt64>(v.i), false);
   }},
  {DAQmx_SampClk_Rate, "DAQmx_SampClk_Rate", Group::kTiming, Kind::kFloat64, {},
   [](const Target& t) { return of_float(task(t).rate); },
   [](Target& t, const Value& v) {
     Task& k = task(t);
     if (!(v.f > 0))
       bad_value("SampClk.Rate", fmt::format("{}", v.f), "100 kHz / 2^32 to 250000 S/s");
     set_sample_clock(k, k.source, v.f, k.edge, k.mode, k.samples, false);
   }},
  {DAQmx_SampClk_MaxRate, "DAQmx_SampClk_MaxRate", Group::kTiming, Kind::kFloat64, {},
   [](const Target& t) {
     const Task& k = task(t);
     const bool ai = !k.channels.empty() && k.channels.front().type == ChanType::kAi;
     return of_float(ai ? 250e3 / static_cast<double>(k.channels.size()) : 250e3);
   }, nullptr},
  {DAQmx_SampClk_Src, "DAQmx_SampClk_Src", Group::kTiming, Kind::kString, {},
   [](const Target& t) { return of_string(task(t).source); },
   [](Target& t, const Value& v) {
     Task& k = task(t);
     set_sample_clock(k, v.s, k.rate, k.edge, k.mode, k.samples, false);
   }},
  {DAQmx_SampClk_ActiveEdge, "DAQmx_SampClk_ActiveEdge", Group::kTiming, Kind::kInt32, {},
   [](const Target& t) { return of_int(task(t).edge); },
   [](Target& t, const Value& v) {
     Task& k = task(t);
     set_sample_clock(k, k.source, k.rate, static_cast<int32>(v.i), k.mode, k.samples, false);
   }},

  // --- triggers: none (a task starts at DAQmxStartTask) ---
  {DAQmx_StartTrig_Type, "DAQmx_StartTrig_Type", Group::kTrigger, Kind::kInt32, {}, trigger_none, trigger_set},
  {DAQmx_RefTrig_Type, "DAQmx_RefTrig_Type", Group::kTrigger, Kind::kInt32, {}, trigger_none, trigger_set},
  {DAQmx_PauseTrig_Type, "DAQmx_PauseTrig_Type", Group::kTrigger, Kind::kInt32, {}, trigger_none, trigger_set},
  {DAQmx_ArmStartTrig_Type, "DAQmx_ArmStartTrig_Type", Group::kTrigger, Kind::kInt32, {}, trigger_none, trigger_set},

  // --- read ---
  {DAQmx_Read_RelativeTo, "DAQmx_Read_RelativeTo", Group::kRead, Kind::kInt32, {},
   [](const Target& t) { return of_int(task(t).read_relative_to); },
   [](Target& t, const Value& v) {
     one_of("Read.RelativeTo", v.i,
            {{DAQmx_Val_CurrReadPos, "DAQmx_Val_CurrReadPos"}, {DAQmx_Val_FirstSample, "DAQmx_Val_FirstSample"},
             {DAQmx_Val_MostRecentSamp, "DAQmx_Val_MostRecentSamp"}});
     task(t).read_relative_to = static_cast<int32>(v.i);
   }},
  {DAQmx_Read_Offset, "DAQmx_Read_Offset", Group::kRead, Kind::kInt32, {},
   [](const Target& t) { return of_int(task(t).read_offset); },
   [](Target& t, const Value& v) { task(t).read_offset = static_cast<int32>(v.i); }},
  {DAQmx_Read_ReadAllAvailSamp, "DAQmx_Read_ReadAllAvailSamp", Group::kRead, Kind::kBool32, {},
   [](const Target& t) { return of_int(task(t).read_all_available ? 1 : 0); },
   [](Target& t, const Value& v) { task(t).read_all_available = v.i != 0; }},
  {DAQmx_Read_AutoStart, "DAQmx_Read_AutoStart", Group::kRead, Kind::kBool32, {},
   [](const Target& t) { return of_int(task(t).read_auto_start ? 1 : 0); },
   [](Target& t, const Value& v) { task(t).read_auto_start = v.i != 0; }},
  {DAQmx_Read_OverWrite, "DAQmx_Read_OverWrite", Group::kRead, Kind::kInt32, {},
   [](const Target&) { return of_int(DAQmx_Val_DoNotOverwriteUnreadSamps); },
   [](Target&, const Value& v) {
     one_of("Read.OverWrite", v.i, {{DAQmx_Val_DoNotOverwriteUnreadSamps, "DAQmx_Val_DoNotOverwriteUnreadSamps"}});
   }},
  {DAQmx_Read_CurrReadPos, "DAQmx_Read_CurrReadPos", Group::kRead, Kind::kUInt64, {},
   [](const Target& t) { return of_int(static_cast<std::int64_t>(task(t).scans_read)); }, nullptr},
  {DAQmx_Read_AvailSampPerChan, "DAQmx_Read_AvailSampPerChan", Group::kRead, Kind::kUInt32, {},
   [](const Target& t) { return of_int(static_cast<std::int64_t>(fetch_available(task(t)))); }, nullptr},
  {DAQmx_Read_TotalSampPerChanAcquired, "DAQmx_Read_TotalSampPerChanAcquired", Group::kRead, Kind::kUInt64, {},
   [](const Target& t) {
     const std::uint64_t held = fetch_available(task(t));
     return of_int(static_cast<std::int64_t>(task(t).scans_read + held));
   }, nullptr},
  // Every channel is read (a subset of the task's channels is not emulated).
  {DAQmx_Read_ChannelsToRead, "DAQmx_Read_ChannelsToRead", Group::kRead, Kind::kString, {},
   [](const Target& t) { return of_string(channel_names(task(t))); },
   [](Target& t, const Value& v) {
     const std::string all = channel_names(task(t));
     if (!v.s.empty() && v.s != all)
       throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                     fmt::format("Reading a subset of the task's channels (\"{}\") is not emulated: "
                                 "set \"\" or all of them (\"{}\").",
                                 v.s, all)};
   }},
  {DAQmx_Read_DigitalLines_NumBooleansPerChan, "DAQmx_Read_DigitalLines_NumBooleansPerChan",
   Group::kRead, Kind::kUInt32, {}, [](const Target& t) { return of_int(widest(task(t))); }, nullptr},
  {DAQmx_Read_NumChans, "DAQmx_Read_NumChans", Group::kRead, Kind::kUInt32, {},
   [](const Target& t) { return of_int(static_cast<std::int64_t>(task(t).channels.size())); }, nullptr},
  // How a waiting read spends the CPU: kept, no effect (the emulator's clock decides).
  {DAQmx_Read_WaitMode, "DAQmx_Read_WaitMode", Group::kRead, Kind::kInt32, {},
   [](const Target& t) { return of_int(task(t).read_wait_mode); },
   [](Target& t, const Value& v) {
     one_of("Read.WaitMode", v.i,
            {{DAQmx_Val_WaitForInterrupt, "DAQmx_Val_WaitForInterrupt"}, {DAQmx_Val_Poll, "DAQmx_Val_Poll"},
             {DAQmx_Val_Yield, "DAQmx_Val_Yield"}, {DAQmx_Val_Sleep, "DAQmx_Val_Sleep"}});
     task(t).read_wait_mode = static_cast<int32>(v.i);
   }},
  {DAQmx_Read_SleepTime, "DAQmx_Read_SleepTime", Group::kRead, Kind::kFloat64, {},
   [](const Target& t) { return of_float(task(t).read_sleep_time); },
   [](Target& t, const Value& v) {
     if (!(v.f >= 0)) bad_value("Read.SleepTime", fmt::format("{}", v.f), "0 s or more");
     task(t).read_sleep_time = v.f;
   }},
  {DAQmx_Read_RawDataWidth, "DAQmx_Read_RawDataWidth", Group::kRead, Kind::kUInt32, {},
   [](const Target& t) { return of_int(raw_width(task(t))); }, nullptr},

  // --- write: on-demand and single-point output (no buffer) ---
  {DAQmx_Write_NumChans, "DAQmx_Write_NumChans", Group::kWrite, Kind::kUInt32, {},
   [](const Target& t) { return of_int(static_cast<std::int64_t>(task(t).channels.size())); }, nullptr},
  {DAQmx_Write_RegenMode, "DAQmx_Write_RegenMode", Group::kWrite, Kind::kInt32, {},
   [](const Target&) { return of_int(DAQmx_Val_AllowRegen); },
   [](Target&, const Value& v) { one_of("Write.RegenMode", v.i, {{DAQmx_Val_AllowRegen, "DAQmx_Val_AllowRegen"}}); }},
  {DAQmx_Write_DigitalLines_NumBooleansPerChan, "DAQmx_Write_DigitalLines_NumBooleansPerChan",
   Group::kWrite, Kind::kUInt32, {}, [](const Target& t) { return of_int(widest(task(t))); }, nullptr},
  {DAQmx_Write_RawDataWidth, "DAQmx_Write_RawDataWidth", Group::kWrite, Kind::kUInt32, {},
   [](const Target& t) { return of_int(raw_width(task(t))); }, nullptr},
  {DAQmx_Write_CurrWritePos, "DAQmx_Write_CurrWritePos", Group::kWrite, Kind::kUInt64, {}, unbuffered_output, nullptr},
  {DAQmx_Write_SpaceAvail, "DAQmx_Write_SpaceAvail", Group::kWrite, Kind::kUInt32, {}, unbuffered_output, nullptr},
  {DAQmx_Write_TotalSampPerChanGenerated, "DAQmx_Write_TotalSampPerChanGenerated", Group::kWrite, Kind::kUInt64, {},
   unbuffered_output, nullptr},

  // --- exported signals: none ---
  {DAQmx_Exported_SampClk_OutputTerm, "DAQmx_Exported_SampClk_OutputTerm", Group::kExportedSignal, Kind::kString, {},
   export_none, export_set},
  {DAQmx_Exported_StartTrig_OutputTerm, "DAQmx_Exported_StartTrig_OutputTerm", Group::kExportedSignal, Kind::kString, {},
   export_none, export_set},
  {DAQmx_Exported_CtrOutEvent_OutputTerm, "DAQmx_Exported_CtrOutEvent_OutputTerm", Group::kExportedSignal, Kind::kString, {},
   export_none, export_set},
};
// clang-format on

}  // namespace

namespace {

const Attribute* find(int32 id) {
  for (const Attribute& a : kAttributes)
    if (a.id == id) return &a;
  return nullptr;
}

/// The attribute `id` of group `g`, or NI's "not supported by the device or not applicable"
/// naming what it is.
const Attribute& lookup(int32 id, Group g) {
  const Attribute* a = find(id);
  if (a != nullptr && a->group == g) return *a;
  throw Failure{
      DAQmxErrorAttributeNotSupportedInTaskContext,
      a != nullptr
          ? fmt::format("Specified property is not supported by the device or is not applicable "
                        "to the task.\nProperty: {} (0x{:X}) is a {} attribute, asked for as a {} "
                        "one",
                        a->name, static_cast<std::uint32_t>(id), group_name(a->group),
                        group_name(g))
          : fmt::format("Specified property is not supported by the device or is not applicable "
                        "to the task.\nProperty: 0x{:X} ({} attribute) is not one the emulated "
                        "PCI-6221 has (bridge/daqmx/README.md lists those it has)",
                        static_cast<std::uint32_t>(id), group_name(g))};
}

template <typename T>
int32 put_array(const std::vector<T>& xs, void* value, uInt32 size, const char* name) {
  if (size == 0) return static_cast<int32>(xs.size());  // the number of elements needed
  if (value == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "value is NULL"};
  if (size < xs.size())
    throw Failure{DAQmxErrorWriteBufferTooSmall,
                  fmt::format("Buffer is too small for {}: {} elements given, {} needed.", name,
                              size, xs.size())};
  std::copy(xs.begin(), xs.end(), static_cast<T*>(value));
  return 0;
}

/// Writes `v` to the caller's `value`; a string or an array takes its size from `ap`.
int32 put(const Attribute& a, const Value& v, void* value, va_list ap) {
  switch (a.kind) {
    case Kind::kString:
      return put_string(v.s, static_cast<char*>(value), va_arg(ap, uInt32));
    case Kind::kFloat64Array:
      return put_array(v.fa, value, va_arg(ap, uInt32), a.name);
    case Kind::kInt32Array:
      return put_array(v.ia, value, va_arg(ap, uInt32), a.name);
    default:
      break;
  }
  if (value == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "value is NULL"};
  switch (a.kind) {
    case Kind::kInt32:
      *static_cast<int32*>(value) = static_cast<int32>(v.i);
      break;
    case Kind::kUInt32:
    case Kind::kBool32:
      *static_cast<uInt32*>(value) = static_cast<uInt32>(v.i);
      break;
    case Kind::kUInt64:
      *static_cast<uInt64*>(value) = static_cast<uInt64>(v.i);
      break;
    default:
      *static_cast<float64*>(value) = v.f;
      break;
  }
  return 0;
}

/// The value a setter was given, read from `ap` as the attribute's type.
Value take(const Attribute& a, va_list ap) {
  Value v;
  switch (a.kind) {
    case Kind::kInt32:
      v.i = va_arg(ap, int32);
      break;
    case Kind::kUInt32:
    case Kind::kBool32:
      v.i = va_arg(ap, uInt32);
      break;
    case Kind::kUInt64:
      v.i = static_cast<std::int64_t>(va_arg(ap, uInt64));
      break;
    case Kind::kFloat64:
      v.f = va_arg(ap, float64);
      break;
    case Kind::kString: {
      const char* s = va_arg(ap, const char*);
      if (s == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "value is NULL"};
      v.s = s;
      break;
    }
    default:  // no array attribute is settable
      break;
  }
  return v;
}

bool same(const Attribute& a, const Value& x, const Value& y) {
  switch (a.kind) {
    case Kind::kFloat64:
      return x.f == y.f;
    case Kind::kString:
      return x.s == y.s;
    case Kind::kFloat64Array:
      return x.fa == y.fa;
    case Kind::kInt32Array:
      return x.ia == y.ia;
    default:
      return x.i == y.i;
  }
}

const char* type_name(ChanType t) {
  static constexpr const char* kNames[] = {"AI", "AO", "CI", "DI", "DO"};
  return kNames[static_cast<int>(t)];
}

[[noreturn]] void read_only(const Attribute& a, bool reset) {
  throw Failure{reset ? DAQmxErrorAttrCannotBeReset : DAQmxErrorAttrCannotBeSet,
                fmt::format("Specified property cannot be {}: {} is read-only.",
                            reset ? "reset" : "set", a.name)};
}

/// Read properties may change while the task runs (where the next read starts); the others
/// may not.
void settable_now(const Attribute& a, const Target& t) {
  if (a.group != Group::kRead) not_running(t, a.name);
}

/// The channels a channel attribute call names: those listed, or every channel of the task
/// for "" (NI's convention).
std::vector<Channel*> channels_named(Task& t, const char* names) {
  std::vector<Channel*> out;
  if (names == nullptr || *names == '\0') {
    for (Channel& c : t.channels) out.push_back(&c);
    if (out.empty())
      throw Failure{DAQmxErrorCanNotPerformOpWhenNoChansInTask,
                    fmt::format("Task \"{}\" contains no channels.", t.name)};
    return out;
  }
  for (const std::string& n : split_list(names)) {
    // A name NI's package builds for several channels: "Dev1/ai0:3", "volt0:1".
    const auto colon = n.rfind(':');
    const bool whole = std::any_of(t.channels.begin(), t.channels.end(), [&](const Channel& c) {
      return c.name == n || c.physical == n;
    });
    if (!whole && colon != std::string::npos) {
      std::size_t digits = colon;
      while (digits > 0 && std::isdigit(static_cast<unsigned char>(n[digits - 1])) != 0) --digits;
      const std::string prefix = n.substr(0, digits), first = n.substr(digits, colon - digits),
                        last = n.substr(colon + 1);
      const bool numeric = !first.empty() && !last.empty() && first.size() <= 6 &&
                           last.size() <= 6 && std::all_of(last.begin(), last.end(), [](char ch) {
                             return std::isdigit(static_cast<unsigned char>(ch)) != 0;
                           });
      if (numeric) {
        const int a = std::stoi(first), b = std::stoi(last);
        for (int i = a;; i += a <= b ? 1 : -1) {
          out.push_back(&channel_of(t, fmt::format("{}{}", prefix, i).c_str()));
          if (i == b) break;
        }
        continue;
      }
    }
    out.push_back(&channel_of(t, n.c_str()));
  }
  if (out.empty())
    throw Failure{DAQmxErrorInvalidChannel,
                  fmt::format("Specified channel cannot be found in the task: \"{}\" names no "
                              "channel (\"\" names them all).\nTask Name: {}",
                              names, t.name)};
  return out;
}

/// A counter attribute's measurement: encoders (angular or linear), one kind, or edge counting.
bool ci_applies(int32 id, CiKind k) {
  switch (id) {
    case DAQmx_CI_AngEncoder_Units:
    case DAQmx_CI_AngEncoder_PulsesPerRev:
    case DAQmx_CI_AngEncoder_InitialAngle:
      return k == CiKind::kAngular;
    case DAQmx_CI_LinEncoder_Units:
    case DAQmx_CI_LinEncoder_DistPerPulse:
    case DAQmx_CI_LinEncoder_InitialPos:
      return k == CiKind::kLinear;
    case DAQmx_CI_Encoder_DecodingType:
    case DAQmx_CI_Encoder_AInputTerm:
    case DAQmx_CI_Encoder_BInputTerm:
    case DAQmx_CI_Encoder_ZInputTerm:
    case DAQmx_CI_Encoder_ZIndexEnable:
    case DAQmx_CI_Encoder_ZIndexVal:
    case DAQmx_CI_Encoder_ZIndexPhase:
      return k != CiKind::kEdges;
    case DAQmx_CI_CountEdges_ActiveEdge:
    case DAQmx_CI_CountEdges_Dir:
    case DAQmx_CI_CountEdges_InitialCnt:
      return k == CiKind::kEdges;
    default:
      return true;
  }
}

const char* ci_kind_name(CiKind k) {
  return k == CiKind::kAngular  ? "an angular encoder"
         : k == CiKind::kLinear ? "a linear encoder"
                                : "an edge-counting";
}

void check_applies(const Attribute& a, const Channel& c) {
  if (c.type == ChanType::kCi && a.applies == ChanType::kCi && !ci_applies(a.id, c.ci))
    throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                  fmt::format("Specified property is not supported by the device or is not "
                              "applicable to the task.\nProperty: {} does not apply to channel {} "
                              "({} channel)",
                              a.name, c.name, ci_kind_name(c.ci))};
  if (a.applies && c.type != *a.applies)
    throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                  fmt::format("Specified property is not supported by the device or is not "
                              "applicable to the task.\nProperty: {} applies to {} channels; "
                              "channel {} is {}",
                              a.name, type_name(*a.applies), c.name, type_name(c.type))};
}

/// A task-level setter on task `t`: refused while it runs.
void set_on_task(const Attribute& a, Task& t, const Value& v) {
  if (a.set == nullptr) read_only(a, false);
  Target target;
  target.task = &t;
  settable_now(a, target);
  a.set(target, v);
}

/// A task-level reset: the value of a task as DAQmxCreateTask makes it.
void reset_on_task(const Attribute& a, Task& t) {
  if (a.set == nullptr) read_only(a, true);
  Target target;
  target.task = &t;
  settable_now(a, target);
  if (a.group == Group::kTiming) {  // back to on-demand timing's values, not checked as a clock
    const Task fresh;
    switch (a.id) {
      case DAQmx_SampTimingType:
        t.timed = false;
        return;
      case DAQmx_SampQuant_SampMode:
        t.mode = fresh.mode;
        return;
      case DAQmx_SampQuant_SampPerChan:
        t.samples = fresh.samples;
        return;
      case DAQmx_SampClk_Rate:
        t.rate = fresh.rate;
        return;
      case DAQmx_SampClk_Src:
        t.source = fresh.source;
        return;
      default:
        t.edge = fresh.edge;
        return;
    }
  }
  Task fresh;
  Target from;
  from.task = &fresh;
  a.set(target, a.get(from));
}

Value get_on_task(const Attribute& a, Task& t) {
  Target target;
  target.task = &t;
  return a.get(target);
}

/// The task named by `deviceNames` of a DAQmx…TimingAttributeEx call: "" or the task's device.
void check_timing_devices(const Task& t, const char* devices) {
  if (devices == nullptr || *devices == '\0') return;
  for (const std::string& d : split_list(devices))
    if (t.channels.empty() || d != t.channels.front().device)
      throw Failure{DAQmxErrorInvalidDeviceID,
                    fmt::format("Device identifier is invalid: {} is not a device of task \"{}\".",
                                d, t.name)};
}

}  // namespace

HIL_EXPORT int32 DAQmxGetSystemInfoAttribute(int32 attribute, void* value, ...) {
  va_list ap;
  va_start(ap, value);
  const int32 status = guarded("DAQmxGetSystemInfoAttribute", [&] {
    const Attribute& a = lookup(attribute, Group::kSystem);
    return put(a, a.get(Target{}), value, ap);
  });
  va_end(ap);
  return status;
}

HIL_EXPORT int32 DAQmxGetDeviceAttribute(const char deviceName[], int32 attribute, void* value,
                                         ...) {
  va_list ap;
  va_start(ap, value);
  const int32 status = guarded("DAQmxGetDeviceAttribute", [&] {
    if (deviceName == nullptr) throw Failure{DAQmxErrorNULLPtrForC_Api, "deviceName is NULL"};
    Target t;
    t.board = &board(deviceName);
    const Attribute& a = lookup(attribute, Group::kDevice);
    return put(a, a.get(t), value, ap);
  });
  va_end(ap);
  return status;
}

HIL_EXPORT int32 DAQmxGetPhysicalChanAttribute(const char physicalChannel[], int32 attribute,
                                               void* value, ...) {
  va_list ap;
  va_start(ap, value);
  const int32 status = guarded("DAQmxGetPhysicalChanAttribute", [&] {
    if (physicalChannel == nullptr)
      throw Failure{DAQmxErrorNULLPtrForC_Api, "physicalChannel is NULL"};
    const std::string name = physicalChannel[0] == '/' ? physicalChannel + 1 : physicalChannel;
    const auto slash = name.find('/');
    Target t;
    t.board = &board(name.substr(0, slash));
    t.physical = slash == std::string::npos ? "" : name.substr(slash + 1);
    const auto [kind, index] = physical_parts(t);
    const int count = kind == "ai"     ? pci6221::kAiChannels
                      : kind == "ao"   ? pci6221::kAoChannels
                      : kind == "ctr"  ? pci6221::kCounters
                      : kind == "port" ? 1
                                       : 0;
    if (index < 0 || index >= count)
      throw Failure{DAQmxErrorPhysicalChanDoesNotExist,
                    fmt::format("Physical channel specified does not exist on this device.\n"
                                "Physical Channel Name: {}\nDevice: {} (PCI-6221: ai0..ai15, "
                                "ao0..ao1, ctr0..ctr1, port0)",
                                physicalChannel, t.board->name)};
    const Attribute& a = lookup(attribute, Group::kPhysicalChan);
    const ChanType type = kind == "ai"                 ? ChanType::kAi
                          : kind == "ao"               ? ChanType::kAo
                          : kind == "ctr"              ? ChanType::kCi
                          : a.applies == ChanType::kDo ? ChanType::kDo
                                                       : ChanType::kDi;
    if (a.applies && *a.applies != type)
      throw Failure{DAQmxErrorAttributeNotSupportedInTaskContext,
                    fmt::format("Specified property is not supported by the device or is not "
                                "applicable to the task.\nProperty: {} applies to {} channels, "
                                "not to {}",
                                a.name, type_name(*a.applies), physicalChannel)};
    return put(a, a.get(t), value, ap);
  });
  va_end(ap);
  return status;
}

HIL_EXPORT int32 DAQmxGetTaskAttribute(TaskHandle h, int32 attribute, void* value, ...) {
  va_list ap;
  va_start(ap, value);
  const int32 status = guarded("DAQmxGetTaskAttribute", [&] {
    Task& t = task_of(h);
    const Attribute& a = lookup(attribute, Group::kTask);
    return put(a, get_on_task(a, t), value, ap);
  });
  va_end(ap);
  return status;
}

HIL_EXPORT int32 DAQmxGetChanAttribute(TaskHandle h, const char channel[], int32 attribute,
                                       void* value, ...) {
  va_list ap;
  va_start(ap, value);
  const int32 status = guarded("DAQmxGetChanAttribute", [&] {
    Task& t = task_of(h);
    const Attribute& a = lookup(attribute, Group::kChannel);
    std::optional<Value> got;
    for (Channel* c : channels_named(t, channel)) {
      check_applies(a, *c);
      Target target;
      target.task = &t;
      target.channel = c;
      Value v = a.get(target);
      if (got && !same(a, *got, v))
        throw Failure{DAQmxErrorAttributeInconsistentAcrossChannelsOnDevice,
                      fmt::format("{} differs between the channels named (\"{}\"): ask for one "
                                  "channel at a time.\nTask Name: {}",
                                  a.name, channel, t.name)};
      got = std::move(v);
    }
    return put(a, *got, value, ap);
  });
  va_end(ap);
  return status;
}

HIL_EXPORT int32 DAQmxSetChanAttribute(TaskHandle h, const char channel[], int32 attribute, ...) {
  va_list ap;
  va_start(ap, attribute);
  const int32 status = guarded("DAQmxSetChanAttribute", [&] {
    Task& t = task_of(h);
    const Attribute& a = lookup(attribute, Group::kChannel);
    if (a.set == nullptr) read_only(a, false);
    const Value v = take(a, ap);
    Target target;
    target.task = &t;
    not_running(target, a.name);
    // All or none: the channels are changed as copies, kept once every one took the value.
    const std::vector<Channel*> named = channels_named(t, channel);
    std::vector<Channel> changed;
    for (Channel* c : named) {
      check_applies(a, *c);
      changed.push_back(*c);
      target.channel = &changed.back();
      a.set(target, v);
    }
    for (std::size_t i = 0; i < named.size(); ++i) *named[i] = std::move(changed[i]);
    return 0;
  });
  va_end(ap);
  return status;
}

HIL_EXPORT int32 DAQmxResetChanAttribute(TaskHandle h, const char channel[], int32 attribute) {
  return guarded("DAQmxResetChanAttribute", [&] {
    Task& t = task_of(h);
    const Attribute& a = lookup(attribute, Group::kChannel);
    if (a.set == nullptr) read_only(a, true);
    Target target;
    target.task = &t;
    not_running(target, a.name);
    for (Channel* c : channels_named(t, channel)) {
      check_applies(a, *c);
      // Back to the value the channel was created with.
      auto created = std::find_if(t.created.begin(), t.created.end(),
                                  [&](const Channel& k) { return k.name == c->name; });
      if (created == t.created.end()) continue;
      Target from = target;
      from.channel = &*created;
      target.channel = c;
      a.set(target, a.get(from));
    }
    return 0;
  });
}

namespace {
/// The task-level groups' entry points share one shape.
/// Read attributes belong to input tasks, write attributes to output tasks.
const Attribute& task_attribute(int32 attribute, Group g, const Task& t) {
  const Attribute& a = lookup(attribute, g);
  if (t.channels.empty() || (g != Group::kRead && g != Group::kWrite)) return a;
  const ChanType type = t.channels.front().type;
  const bool output = type == ChanType::kAo || type == ChanType::kDo;
  if (g == Group::kRead && output)
    throw Failure{
        DAQmxErrorPropertyNotSupportedNotInputTask,
        fmt::format("{} applies to input tasks; task \"{}\" is an output task.", a.name, t.name)};
  if (g == Group::kWrite && !output)
    throw Failure{
        DAQmxErrorPropertyNotSupportedNotOutputTask,
        fmt::format("{} applies to output tasks; task \"{}\" is an input task.", a.name, t.name)};
  return a;
}

int32 get_task_level(const char* fn, Group g, TaskHandle h, const char* devices, int32 attribute,
                     void* value, va_list ap) {
  return guarded(fn, [&] {
    Task& t = task_of(h);
    check_timing_devices(t, devices);
    const Attribute& a = task_attribute(attribute, g, t);
    return put(a, get_on_task(a, t), value, ap);
  });
}
int32 set_task_level(const char* fn, Group g, TaskHandle h, const char* devices, int32 attribute,
                     va_list ap) {
  return guarded(fn, [&] {
    Task& t = task_of(h);
    check_timing_devices(t, devices);
    const Attribute& a = task_attribute(attribute, g, t);
    set_on_task(a, t, take(a, ap));
    return 0;
  });
}
int32 reset_task_level(const char* fn, Group g, TaskHandle h, const char* devices,
                       int32 attribute) {
  return guarded(fn, [&] {
    Task& t = task_of(h);
    check_timing_devices(t, devices);
    reset_on_task(task_attribute(attribute, g, t), t);
    return 0;
  });
}
}  // namespace

// The entry points of the task-level groups: timing (and its Ex form, for one device),
// trigger, read, write, exported signal.
#define HIL_TASK_LEVEL(Name, Group_)                                                            \
  HIL_EXPORT int32 DAQmxGet##Name##Attribute(TaskHandle h, int32 attribute, void* value, ...) { \
    va_list ap;                                                                                 \
    va_start(ap, value);                                                                        \
    const int32 status =                                                                        \
        get_task_level("DAQmxGet" #Name "Attribute", Group_, h, nullptr, attribute, value, ap); \
    va_end(ap);                                                                                 \
    return status;                                                                              \
  }                                                                                             \
  HIL_EXPORT int32 DAQmxSet##Name##Attribute(TaskHandle h, int32 attribute, ...) {              \
    va_list ap;                                                                                 \
    va_start(ap, attribute);                                                                    \
    const int32 status =                                                                        \
        set_task_level("DAQmxSet" #Name "Attribute", Group_, h, nullptr, attribute, ap);        \
    va_end(ap);                                                                                 \
    return status;                                                                              \
  }                                                                                             \
  HIL_EXPORT int32 DAQmxReset##Name##Attribute(TaskHandle h, int32 attribute) {                 \
    return reset_task_level("DAQmxReset" #Name "Attribute", Group_, h, nullptr, attribute);     \
  }
HIL_TASK_LEVEL(Timing, Group::kTiming)
HIL_TASK_LEVEL(Trig, Group::kTrigger)
HIL_TASK_LEVEL(Read, Group::kRead)
HIL_TASK_LEVEL(Write, Group::kWrite)
HIL_TASK_LEVEL(ExportedSignal, Group::kExportedSignal)
#undef HIL_TASK_LEVEL

HIL_EXPORT int32 DAQmxGetTimingAttributeEx(TaskHandle h, const char deviceNames[], int32 attribute,
                                           void* value, ...) {
  va_list ap;
  va_start(ap, value);
  const int32 status = get_task_level("DAQmxGetTimingAttributeEx", Group::kTiming, h, deviceNames,
                                      attribute, value, ap);
  va_end(ap);
  return status;
}
HIL_EXPORT int32 DAQmxSetTimingAttributeEx(TaskHandle h, const char deviceNames[], int32 attribute,
                                           ...) {
  va_list ap;
  va_start(ap, attribute);
  const int32 status =
      set_task_level("DAQmxSetTimingAttributeEx", Group::kTiming, h, deviceNames, attribute, ap);
  va_end(ap);
  return status;
}
HIL_EXPORT int32 DAQmxResetTimingAttributeEx(TaskHandle h, const char deviceNames[],
                                             int32 attribute) {
  return reset_task_level("DAQmxResetTimingAttributeEx", Group::kTiming, h, deviceNames, attribute);
}

// Custom scales: none exist (DAQmx_Sys_Scales is empty), so every name is one that does not.
namespace {
[[noreturn]] void no_scale(const char* name) {
  throw Failure{DAQmxErrorCustomScaleDoesNotExist,
                fmt::format("Custom scale specified does not exist.\nScale Name: {}\n(custom "
                            "scales are not emulated)",
                            name == nullptr ? "" : name)};
}
[[noreturn]] void not_watchdog(TaskHandle h) {
  const Task& t = task_of(h);
  throw Failure{DAQmxErrorActionNotSupportedTaskNotWatchdog,
                fmt::format("The action is not supported: task \"{}\" is not a watchdog timer "
                            "task (watchdog timers are not emulated).",
                            t.name)};
}
}  // namespace

HIL_EXPORT int32 DAQmxGetScaleAttribute(const char scaleName[], int32, void*, ...) {
  return guarded("DAQmxGetScaleAttribute", [&]() -> int32 { no_scale(scaleName); });
}
HIL_EXPORT int32 DAQmxSetScaleAttribute(const char scaleName[], int32, ...) {
  return guarded("DAQmxSetScaleAttribute", [&]() -> int32 { no_scale(scaleName); });
}
HIL_EXPORT int32 DAQmxGetWatchdogAttribute(TaskHandle h, const char[], int32, void*, ...) {
  return guarded("DAQmxGetWatchdogAttribute", [&]() -> int32 { not_watchdog(h); });
}
HIL_EXPORT int32 DAQmxSetWatchdogAttribute(TaskHandle h, const char[], int32, ...) {
  return guarded("DAQmxSetWatchdogAttribute", [&]() -> int32 { not_watchdog(h); });
}
HIL_EXPORT int32 DAQmxResetWatchdogAttribute(TaskHandle h, const char[], int32) {
  return guarded("DAQmxResetWatchdogAttribute", [&]() -> int32 { not_watchdog(h); });
}
